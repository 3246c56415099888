#pragma once
/// Looking (stem_estimate.mode perceived): the arm carries the eye-in-hand camera to the
/// scenario's viewing poses around the plant nearest the robot, in Bullet like any other
/// motion (it can brush leaves; its time counts in the cycle), holds still, and takes a
/// frame at each; then returns to its start configuration, where the harvest plan begins.
#include <Eigen/Geometry>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/depth_frame.h"
#include "core/robot_model.h"
#include "core/scenario.h"
#include "core/scene.h"
#include "sim/world.h"

namespace cropsim::planning {
struct IkOptions;
}

namespace cropsim::trial {

struct LookResult {
  std::vector<DepthFrame> frames;
  int views_planned = 0;
  int views_reached = 0;
  double motion_s = 0;  // simulated time of the viewing moves and holds [s]
  Eigen::Vector3d p_W_first_camera = Eigen::Vector3d::Zero();  // the frontal view's camera
  Eigen::Vector3d p_W_looked_at = Eigen::Vector3d::Zero();
  bool diverged = false;
  /// The viewing moves are harvest motions like any other: a stem pushed beyond the damage
  /// threshold or a fruit torn off stops the look with this outcome ("" = none).
  std::string failure;
  std::string reason;                // why the look failed or no frame was taken, if so
  sim::ContactSummary contacts{};    // arm contacts during the viewing moves and holds
  std::vector<std::string> skipped;  // the views the arm could not reach, and why
  std::vector<double> moves_s;       // duration of each viewing move, the return last [s]
  nlohmann::json ToJson() const;     // for the record's `look` block
};

/// The camera poses X_WC of the scenario's viewing poses, looking at p_W_target from the
/// robot's side (frontal first, then pairs from below, left and right).
std::vector<Eigen::Isometry3d> ViewingPoses(const LookConfig& look,
                                            const Eigen::Vector3d& p_W_target,
                                            const Eigen::Vector3d& p_W_robot);

/// Where to look: the plant nearest the robot (its base position, as a row map gives it),
/// at look.height_m or the middle of the crop's fruit zone.
Eigen::Vector3d LookTarget(const Scenario& scenario, const SceneSpec& scene);

/// Watching the look (the trial video); neither may change the world. `on_step` after every
/// physics step of a move and after each hold or settle (those step the world in one call),
/// with what the arm is doing ("look: to view 2"); `on_frame` with each frame as it is taken.
struct LookWatch {
  std::function<void(const sim::World&, const std::string& phase)> on_step;
  std::function<void(const DepthFrame& frame, int view)> on_frame;
};

/// Moves to each viewing pose, takes a frame there with the scenario's camera and returns to
/// q0. Views the arm cannot reach are skipped (counted); a divergence stops the look.
LookResult Look(const Scenario& scenario, const SceneSpec& scene, const RobotModel& robot,
                const planning::IkOptions& ik, const Eigen::VectorXd& q0, sim::World* world,
                const LookWatch& watch = {});

}  // namespace cropsim::trial
