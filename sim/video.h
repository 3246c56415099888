#pragma once
/// A video of a trial from an observer camera: the simulated world shaded, at `fps` frames
/// per second of simulated time, and the last frame held for a second with the outcome.
/// Perceived trials start with the look: the arm's viewing moves with their TCP path, the
/// eye-in-hand camera's frustum at every frame it took and an inset of the newest frame's
/// depth; then the harvest with its TCP path, the planner's stem estimate and the target.
/// The built-in observer is aimed on the first step: from behind the robot framing the look
/// target and viewing poses while looking, then at the harvest's motion (AimObserver).
/// `.mp4` (mp4v) or `.avi` (MJPG) through OpenCV's VideoWriter; a path ending in `/` is a
/// folder of numbered PNG frames. Beside it, a sidecar CSV (F.stages.csv, or stages.csv in
/// the folder) gives each frame's index, simulated time and stage ("look: to view 2",
/// "harvest", "outcome", ...).
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/depth_frame.h"
#include "core/scenario.h"
#include "core/scene.h"
#include "sim/world.h"

namespace cropsim::sim {

class TrialVideo {
 public:
  /// Throws InputError naming the file if it cannot be written.
  TrialVideo(const std::string& file, const CameraConfig& camera, double fps);
  ~TrialVideo();
  /// The sidecar's path for a video file (or folder) `file`.
  static std::string StagesFile(const std::string& file);
  /// The caption's first line.
  void SetTitle(const std::string& title);
  /// What the frames from now on show (the caption and the sidecar's stage column).
  void SetStage(const std::string& stage);
  /// The look: where the camera looks, and points to keep in view (the viewing poses'
  /// cameras): with no target known yet the observer frames them from behind and above the
  /// robot (its own line of sight).
  void SetLookTarget(const Eigen::Vector3d& p_W_looked_at,
                     const std::vector<Eigen::Vector3d>& p_W_keep_in_view = {});
  /// A frame the eye-in-hand camera took: its frustum is drawn from now on (to the median
  /// depth it saw), its RGB and depth in insets while looking.
  void AddCameraFrame(const DepthFrame& frame, const std::string& label);
  /// The harvest: its target and the planner's stem estimate; the TCP path restarts.
  void SetOverlay(const FruitRef& target, const std::optional<Eigen::Vector3d>& p_W_stem_estimate,
                  const std::string& title);
  /// Call after every physics step; renders a frame when one is due (after a jump in time,
  /// e.g. a hold stepped without watching, the frame repeats for each period it spanned).
  void OnStep(const World& world);
  /// Writes the last frame, with the outcome (e.g. "harvested") and its reason, held for a
  /// second (fps frames); closes the files; returns the number of frames. Only the first call
  /// writes.
  int Finish(const World& world, const std::string& outcome, const std::string& reason);
  bool finished() const;

 private:
  /// One frame written `repeats` times; `alert` ≠ 0 (the outcome's: 1 success, −1 failure).
  void Frame(const World& world, const std::string& outcome, int alert, int repeats);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cropsim::sim
