#pragma once
/// A picture of a trial (like the seed paper's Figures 7 and 8): the plants with stems, leaves
/// and fruits, the arm at several configurations along the motion and the TCP path, in a top
/// view (x, y) and a side view (x, z), and a perspective view from a camera. Drawn with
/// OpenCV from projected primitives; with a world, the plants as they are simulated now.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include "core/robot_model.h"
#include "core/scenario.h"
#include "core/scene.h"

namespace cropsim::sim {

class World;

struct SnapshotInput {
  const SceneSpec* scene = nullptr;
  const RobotModel* robot = nullptr;
  /// The simulated world: plants are drawn where it has them now (not where they were
  /// generated); null: from the scene.
  const World* world = nullptr;
  std::vector<Eigen::VectorXd> arm_configurations;  // drawn light (first) to dark (last)
  /// A third panel: the world rendered from this camera (needs `world`), with the TCP path
  /// and the stem estimate drawn in.
  std::optional<CameraConfig> perspective;
  std::vector<Eigen::Vector3d> p_W_tcp_path;  // executed TCP path
  FruitRef target;
  std::optional<Eigen::Vector3d> p_W_stem_estimate;  // stem centre the planner was given
  std::string title;
};

/// Writes the PNG; throws InputError if the file cannot be written.
void WriteSnapshot(const SnapshotInput& input, const std::string& png_file);

}  // namespace cropsim::sim
