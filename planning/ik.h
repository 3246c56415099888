#pragma once
/// Redundant inverse kinematics (algorithms.md §5): Liégeois / Nakamura resolved-rate
/// control with task-space feedback and a null-space gradient of a secondary cost H(q)
/// (joint-limit avoidance + capsule self-collision avoidance):
///
///   q̇ = J# (ẇ_d + K e) − k (I − J# J) ∂H/∂qᵀ
///
/// J# is a damped pseudo-inverse whose damping grows only near singularities. Pose IK is the
/// same iteration on a fixed target, with restarts from random seeds.
#include <Eigen/Core>
#include <functional>
#include <string>
#include <vector>

#include "core/geometry.h"
#include "core/robot_model.h"
#include "core/trajectory.h"

namespace cropsim::planning {

struct IkOptions {
  // Damped pseudo-inverse: λ² = λ_max² (1 − (σ_min/ε)²) when σ_min < ε, else 0.
  double damping_max = 0.05;        // λ_max [-]
  double singular_threshold = 0.02; // ε, on the smallest singular value of J [-]
  double gain_position = 20.0;      // K for the position error [1/s]
  double gain_orientation = 20.0;   // K for the orientation error [1/s]
  double null_space_gain = 1.0;     // k [-]
  double weight_joint_limits = 1.0; // weight of the Liégeois joint-limit cost in H [-]
  double weight_self_collision = 1.0;  // weight of the self-collision cost in H [-]
  double self_collision_margin_m = 0.05;  // capsule distance below which the cost acts [m]
  // Pose IK.
  double tolerance_position_m = 1e-6;
  double tolerance_orientation_rad = 1e-5;
  int max_iterations = 100;          // per attempt
  int max_restarts = 20;             // random seeds tried after the given one
  uint64_t seed = 1;                 // for the random restarts
  bool IsValid(std::string* why) const;
};

enum class IkStatus { kConverged, kJointLimits, kSingular, kMaxIterations };
const char* IkStatusName(IkStatus status);

struct IkResult {
  IkStatus status = IkStatus::kMaxIterations;
  Eigen::VectorXd q;                 // best configuration found (within limits)
  double position_error_m = 0;       // residual at q
  double orientation_error_rad = 0;
  int iterations = 0;                // over all attempts
  int attempts = 0;                  // 1 + restarts used
  double min_self_distance_m = 0;    // at q
};

/// Solves for X_BT_target from q_seed, then from random in-limit seeds.
IkResult SolvePoseIk(const RobotModel& model, const Eigen::Isometry3d& X_BT_target,
                     const Eigen::VectorXd& q_seed, const IkOptions& options = {});

/// The secondary cost H(q) and its gradient ∂H/∂q (both after ForwardKinematics of q in data).
double SecondaryCost(const RobotModel& model, const IkOptions& options, const Eigen::VectorXd& q,
                     RobotData* data, Eigen::VectorXd* gradient);

/// A desired TCP motion: pose w_d(t) and its twist ẇ_d(t) = (v; ω) in the base frame.
using TcpReference = std::function<void(double t, Eigen::Isometry3d* X_BT, Vector6d* twist)>;

struct TrajectoryIkSample {
  double position_error_m = 0;
  double orientation_error_rad = 0;
  bool joint_limit_violated = false;
  bool self_collision = false;       // min capsule distance ≤ 0
  double min_self_distance_m = 0;
};

struct TrajectoryIkResult {
  JointTrajectory trajectory;
  std::vector<TrajectoryIkSample> samples;  // one per trajectory sample
  double max_position_error_m = 0;
  double max_orientation_error_rad = 0;
  bool any_joint_limit_violated = false;
  bool any_self_collision = false;
  double min_self_distance_m = 0;
};

/// Integrates the resolved-rate law at a fixed step dt_s from q0 over [0, duration_s].
TrajectoryIkResult TrackTcpReference(const RobotModel& model, const Eigen::VectorXd& q0,
                                     const TcpReference& reference, double duration_s,
                                     double dt_s, const IkOptions& options = {});

}  // namespace cropsim::planning
