#pragma once
/// Execution and harvest evaluation (parameters.md "Harvest outcome"): the arm's servos track
/// the planned joint trajectory in the Bullet world, the grasp is checked at the end of the
/// approach, the gripper closes, the peduncle is cut and the fruit is carried back along the
/// approach path to the drop point (the start pose). Expected failures are Outcome values.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "core/trajectory.h"
#include "sim/world.h"

namespace cropsim::sim {

enum class Outcome {
  kHarvested,
  kStemCollision,
  kGraspMissed,
  kUnreachable,
  kPlannerFailed,
  kFruitKnockedOff,
  kSimulationDiverged,
};
/// snake_case names used in records: "harvested", "stem_collision", ...
const char* OutcomeName(Outcome outcome);

struct ExecutionOptions {
  double grasp_position_m = 0.010;  // TCP to the fruit centre at the end of the approach
  double grasp_angle_rad = 0.2618;  // approach axis to the planned one (15°)
  double stem_force_N = 5;          // arm on the target stem: damage above this force
  double stem_impulse_Ns = 0.05;    // or above this accumulated impulse
  double hold_distance_m = 0.03;    // fruit centre to TCP at the drop point: still held
  double grasp_hold_s = 0.2;        // gripper closing and cutting
  double arrive_s = 0.1;            // servo settling at the end of the approach
  int record_every = 0;             // keep every k-th executed configuration (0: none)
};

struct ExecutionResult {
  Outcome outcome = Outcome::kHarvested;
  std::string reason;
  double tracking_error_max_m = 0;  // executed vs planned TCP position, over the approach
  double tracking_error_rms_m = 0;
  double grasp_position_error_m = -1;  // at the end of the approach (−1: not reached)
  double grasp_angle_error_rad = -1;
  double cycle_time_s = 0;     // simulated time from the start of the motion to its end
  double approach_wall_s = 0;  // wall time of the approach and of grasp + carry
  double carry_wall_s = 0;
  int steps = 0;               // physics steps of the motion
  int fruits_knocked_off = 0;  // peduncles broken (not cut), target included
  ContactSummary contacts{};
  std::vector<Eigen::VectorXd> q_executed;  // every record_every-th step
  std::vector<Eigen::Vector3d> p_W_tcp;     // TCP positions, every step
};

/// Joint targets of `trajectory` at time t (linear interpolation; held at the end).
void SampleTrajectory(const JointTrajectory& trajectory, double t, Eigen::VectorXd* q,
                      Eigen::VectorXd* qdot);

/// Holds the arm at q while the plants settle for `seconds`; false if the world diverged.
bool Settle(World& world, const Eigen::VectorXd& q, double seconds);

/// Runs approach, grasp, cut and carry. `world` must have its target set.
ExecutionResult ExecuteHarvest(World& world, const RobotModel& robot,
                               const JointTrajectory& approach, const FruitRef& target,
                               const ExecutionOptions& options = {});

/// Tracks a trajectory only (no grasp): tracking error and contacts; stops on divergence.
ExecutionResult ExecuteTrajectory(World& world, const RobotModel& robot,
                                  const JointTrajectory& trajectory,
                                  const ExecutionOptions& options = {});

}  // namespace cropsim::sim
