#pragma once
/// A video of a trial from an observer camera: the simulated world shaded, with the TCP path
/// so far, the planner's stem estimate and the target drawn in, at `fps` frames per second
/// of simulated time. `.mp4` (mp4v) or `.avi` (MJPG) through OpenCV's VideoWriter; a path
/// ending in `/` is a folder of numbered PNG frames.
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
  /// Writes the last frame and closes the file; returns the number of frames.
  int Finish(const World& world, const std::string& caption);

 private:
  void Frame(const World& world, const std::string& caption);
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cropsim::sim
