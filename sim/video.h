#pragma once
/// A video of a trial from an observer camera: the simulated world shaded, with the TCP path
/// so far, the planner's stem estimate and the target drawn in, at `fps` frames per second
/// of simulated time, and the last frame held for a second with the outcome. The built-in
/// observer is aimed at the motion (AimObserver) on the first step. `.mp4` (mp4v) or `.avi` (MJPG)
/// through OpenCV's VideoWriter; a path ending in `/` is a folder of numbered PNG frames.
#include <Eigen/Core>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/scenario.h"
#include "core/scene.h"
#include "sim/world.h"

namespace cropsim::sim {

class TrialVideo {
 public:
  /// Throws InputError naming the file if it cannot be written.
  TrialVideo(const std::string& file, const CameraConfig& camera, double fps);
  ~TrialVideo();
  void SetOverlay(const FruitRef& target, const std::optional<Eigen::Vector3d>& p_W_stem_estimate,
                  const std::string& title);
  /// Call after every physics step; renders a frame when one is due.
  void OnStep(const World& world);
  /// Writes the last frame, with the outcome (e.g. "harvested") and its reason, held for a
  /// second (fps frames); closes the file; returns the number of frames.
  int Finish(const World& world, const std::string& outcome, const std::string& reason);

 private:
  /// One frame; `alert` ≠ 0 (the outcome's: 1 success, −1 failure) holds it for a second.
  void Frame(const World& world, const std::string& outcome, int alert);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cropsim::sim
