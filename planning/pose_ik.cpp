// Pose IK: Levenberg–Marquardt descent with an active set on the joint limits, a null-space
// self-collision repair, and random restarts (ik.h SolvePoseIk).
#include <numbers>
#include <sstream>

#include "core/error.h"
#include "planning/ik_internal.h"

namespace cropsim::planning {

using namespace internal;

namespace {

// Levenberg–Marquardt damping of pose IK, after Sugihara (2011), "Solvability-unconcerned
// inverse kinematics by the Levenberg–Marquardt method": λ = μ (E + w̄) with E = ½|e|², so
// steps are cautious far from the target and Gauss–Newton-like close to it. μ grows on a
// rejected step and shrinks back to 1 on accepted ones.
constexpr double kLmBias = 1e-4;         // w̄ [m² or rad²]
constexpr double kLmMuMax = 1e8;         // give up on an attempt beyond this μ
constexpr int kStallWindow = 8;          // iterations over which progress is measured
constexpr double kStallDecrease = 1e-3;  // minimum relative decrease of E over the window
constexpr double kAtLimit = 1e-12;       // a joint this close to a limit is "at" it [m or rad]
// Self-collision repair of a converged pose: null-space steps of kRepairStep (largest joint
// change [rad or m]) until the capsules clear kRepairClearance × the cost margin.
constexpr int kRepairSteps = 15;
constexpr double kRepairStep = 0.2;
constexpr double kRepairClearance = 0.2;

struct Attempt {
  IkStatus status = IkStatus::kMaxIterations;
  double cost = std::numeric_limits<double>::infinity();  // E = ½|e|²
  Vector6d error = Vector6d::Zero();
  int iterations = 0;
};

// One LM descent from *q (clamped into the limits) towards X_BT_d.
Attempt Descend(const RobotModel& model, const Eigen::Isometry3d& X_BT_d, const IkOptions& o,
                Workspace* ws, Eigen::VectorXd* q) {
  const int n = model.dof();
  ClampToLimits(model, q);
  ws->chain.FkAndJacobian(*q, &ws->data);
  Attempt a;
  a.error = TaskError(X_BT_d, ws->data.X_BT);
  a.cost = 0.5 * a.error.squaredNorm();
  double mu = 1;
  double window_cost = a.cost;
  int window_start = 0;
  bool blocked = false;
  for (; a.iterations < o.max_iterations; ++a.iterations) {
    if (WithinTolerance(a.error, o)) {
      a.status = IkStatus::kConverged;
      return a;
    }
    const double lambda = mu * (a.cost + kLmBias);
    // Active set: a joint held at a limit whose step points outwards is frozen and the step
    // re-solved without it, so the other joints make up for it.
    ws->free.setConstant(true);
    ws->J_free = ws->data.J;
    blocked = false;
    for (int pass = 0; pass <= n; ++pass) {
      Matrix6d A = ws->J_free * ws->J_free.transpose();
      A.diagonal().array() += lambda;
      const Vector6d y = A.ldlt().solve(a.error);
      ws->dq.noalias() = ws->J_free.transpose() * y;
      bool changed = false;
      for (int i = 0; i < n; ++i) {
        if (!ws->free[i]) continue;
        const auto& j = model.joints[i];
        if (((*q)[i] <= j.lower + kAtLimit && ws->dq[i] < 0) ||
            ((*q)[i] >= j.upper - kAtLimit && ws->dq[i] > 0)) {
          ws->free[i] = false;
          ws->J_free.col(i).setZero();
          ws->dq[i] = 0;
          changed = blocked = true;
        }
      }
      if (!changed) break;
    }
    ws->q_trial = *q + ws->dq;
    ClampToLimits(model, &ws->q_trial);
    ws->chain.FkAndJacobian(ws->q_trial, &ws->trial);
    const Vector6d e_trial = TaskError(X_BT_d, ws->trial.X_BT);
    const double cost_trial = 0.5 * e_trial.squaredNorm();
    if (cost_trial < a.cost) {
      q->swap(ws->q_trial);
      std::swap(ws->data, ws->trial);
      a.error = e_trial;
      a.cost = cost_trial;
      mu = std::max(1.0, 0.1 * mu);
    } else {
      mu *= 10;
      if (mu > kLmMuMax) break;
    }
    if (a.iterations - window_start >= kStallWindow) {
      if (window_cost - a.cost < kStallDecrease * window_cost) break;
      window_cost = a.cost;
      window_start = a.iterations;
    }
  }
  if (WithinTolerance(a.error, o)) {
    a.status = IkStatus::kConverged;
  } else if (a.iterations >= o.max_iterations) {
    a.status = IkStatus::kMaxIterations;
  } else if (blocked) {
    a.status = IkStatus::kJointLimits;
  } else {
    a.status = SmallestSingularValue(ws->data.J) < o.singular_threshold ? IkStatus::kSingular
                                                                        : IkStatus::kMaxIterations;
  }
  return a;
}

// From a converged but self-colliding q, moves in the null space of the task down the
// self-collision cost (the pose held by a Newton correction), then re-converges. Returns the
// final attempt; cheaper than a restart and it keeps the solution near the seed.
Attempt RepairSelfCollision(const RobotModel& model, const Eigen::Isometry3d& X_BT_d,
                            const IkOptions& o, Workspace* ws, Eigen::VectorXd* q,
                            double* distance) {
  IkOptions collision_only = o;
  collision_only.weight_joint_limits = 0;
  collision_only.weight_self_collision = 1;
  int steps = 0;
  for (; steps < kRepairSteps; ++steps) {
    ws->chain.FkAndJacobian(*q, &ws->data);
    if (CostAfterFk(model, collision_only, *q, ws, &ws->gradient) == 0) break;
    *distance = SelfCollisionDistance(model, ws->data);
    if (*distance > kRepairClearance * o.self_collision_margin_m) break;
    const Jacobian& J = ws->data.J;
    Matrix6d A = J * J.transpose();
    A.diagonal().array() += kLmBias;
    const Eigen::LDLT<Matrix6d> ldlt(A);
    const Vector6d Jg = J * ws->gradient;
    ws->projected = ws->gradient;
    ws->projected.noalias() -= J.transpose() * ldlt.solve(Jg);
    const double largest = ws->projected.cwiseAbs().maxCoeff();
    if (!(largest > 0)) break;
    ws->dq.noalias() = J.transpose() * ldlt.solve(TaskError(X_BT_d, ws->data.X_BT));
    ws->dq -= (kRepairStep / largest) * ws->projected;
    *q += ws->dq;
    ClampToLimits(model, q);
  }
  Attempt a = Descend(model, X_BT_d, o, ws, q);
  a.iterations += steps;
  *distance = SelfCollisionDistance(model, ws->data);
  return a;
}

void DrawConfiguration(const RobotModel& model, Rng* rng, Eigen::VectorXd* q) {
  q->resize(model.dof());
  for (int i = 0; i < model.dof(); ++i) {
    const auto& j = model.joints[i];
    (*q)[i] = j.type == JointType::kContinuous ? rng->Uniform(-std::numbers::pi, std::numbers::pi)
                                               : rng->Uniform(j.lower, j.upper);
  }
}

}  // namespace

Eigen::VectorXd RandomConfiguration(const RobotModel& model, Rng* rng) {
  Eigen::VectorXd q;
  DrawConfiguration(model, rng, &q);
  return q;
}

IkResult SolvePoseIk(const RobotModel& model, const Eigen::Isometry3d& X_BT_target,
                     const Eigen::VectorXd& q_seed, const IkOptions& options) {
  RequireValid(options);
  RequireSize(model, q_seed, "the IK seed");
  RequireFinite(q_seed, "the IK seed");
  if (!X_BT_target.matrix().allFinite()) {
    std::ostringstream s;
    s << "the IK target pose is not finite:\n" << X_BT_target.matrix();
    throw InputError(s.str());
  }
  Workspace ws(model);
  Rng rng(options.seed);
  IkResult best;
  // The clamped seed stands until an attempt does better (for a target so far that every cost
  // overflows, it is the answer).
  best.q = q_seed;
  ClampToLimits(model, &best.q);
  ForwardKinematics(model, best.q, &ws.data);
  best.position_error_m = (X_BT_target.translation() - ws.data.X_BT.translation()).stableNorm();
  best.orientation_error_rad = RotationError(X_BT_target.linear(), ws.data.X_BT.linear()).norm();
  double best_cost = std::numeric_limits<double>::infinity();
  const double reach = ReachBound(model);
  const double distance_m = X_BT_target.translation().stableNorm();  // no overflow at 1e200
  // Beyond 1000 reaches the residual is the distance itself: no attempt can tell more.
  const int restarts = distance_m > 1000 * reach ? -1 : options.max_restarts;
  Eigen::VectorXd q = q_seed;
  for (int attempt = 0; attempt <= restarts; ++attempt) {
    if (attempt > 0) DrawConfiguration(model, &rng, &q);
    Attempt a = Descend(model, X_BT_target, options, &ws, &q);
    IkStatus status = a.status;
    double distance = std::numeric_limits<double>::infinity();
    if (status == IkStatus::kConverged) {
      distance = SelfCollisionDistance(model, ws.data);
      if (options.reject_self_collision && distance <= 0) {
        const int before = a.iterations;
        a = RepairSelfCollision(model, X_BT_target, options, &ws, &q, &distance);
        a.iterations += before;
        status = a.status;
        if (status == IkStatus::kConverged && distance <= 0) status = IkStatus::kSelfCollision;
      }
    }
    best.iterations += a.iterations;
    best.attempts = attempt + 1;
    // Rank: converged, then a colliding solution, then the smallest residual.
    const double rank_cost = status == IkStatus::kConverged       ? -2
                             : status == IkStatus::kSelfCollision ? -1
                                                                  : a.cost;
    if (rank_cost < best_cost) {
      best_cost = rank_cost;
      best.status = status;
      best.q = q;
      best.position_error_m = a.error.head<3>().norm();
      best.orientation_error_rad = a.error.tail<3>().norm();
      best.min_self_distance_m = distance;
    }
    if (status == IkStatus::kConverged) break;
  }
  if (best.status != IkStatus::kConverged && best.status != IkStatus::kSelfCollision) {
    ForwardKinematics(model, best.q, &ws.data);
    best.min_self_distance_m = SelfCollisionDistance(model, ws.data);
    if (distance_m > reach) {
      best.status = IkStatus::kUnreachable;
      best.beyond_reach_m = distance_m - reach;
    }
  }
  return best;
}

double ReachBound(const RobotModel& model) {
  double r = model.X_NT.translation().norm();
  for (const JointModel& j : model.joints) {
    r += j.X_PJ.translation().norm();
    if (j.type == JointType::kPrismatic) r += std::max(std::abs(j.lower), std::abs(j.upper));
  }
  return r;
}

}  // namespace cropsim::planning
