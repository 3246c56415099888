#include "planning/ik.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "core/error.h"

namespace cropsim::planning {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Jacobian = Eigen::Matrix<double, 6, Eigen::Dynamic>;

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

struct Workspace {
  explicit Workspace(const RobotModel& model)
      : data(model),
        trial(model),
        J_free(6, model.dof()),
        J_a(6, model.dof()),
        J_b(6, model.dof()),
        dq(model.dof()),
        q_trial(model.dof()),
        gradient(model.dof()),
        projected(model.dof()),
        free(model.dof()) {
    const size_t caps = model.capsules.size();
    a_B.resize(caps);
    b_B.resize(caps);
    center_B.resize(caps);
    half_length_m.resize(caps);
    for (size_t c = 0; c < caps; ++c)
      half_length_m[c] = 0.5 * (model.capsules[c].b_F - model.capsules[c].a_F).norm();
  }
  RobotData data;   // at the current iterate
  RobotData trial;  // at the trial step
  Jacobian J_free;  // J with the columns of blocked joints zeroed
  Jacobian J_a, J_b;
  Eigen::VectorXd dq, q_trial, gradient, projected;
  Eigen::Array<bool, Eigen::Dynamic, 1> free;
  std::vector<SelfDistance> distances;  // pairs closer than the cost margin
  // Each capsule's axis end points and mid-point in B, and its half axis length [m].
  std::vector<Eigen::Vector3d> a_B, b_B, center_B;
  std::vector<double> half_length_m;
};

Vector6d TaskError(const Eigen::Isometry3d& X_BT_d, const Eigen::Isometry3d& X_BT) {
  Vector6d e;
  e.head<3>() = X_BT_d.translation() - X_BT.translation();
  e.tail<3>() = RotationError(X_BT_d.linear(), X_BT.linear());
  return e;
}

void ClampToLimits(const RobotModel& model, Eigen::VectorXd* q) {
  for (int i = 0; i < model.dof(); ++i)
    (*q)[i] = std::clamp((*q)[i], model.joints[i].lower, model.joints[i].upper);
}

bool WithinTolerance(const Vector6d& e, const IkOptions& o) {
  return e.head<3>().norm() <= o.tolerance_position_m &&
         e.tail<3>().norm() <= o.tolerance_orientation_rad;
}

double SmallestSingularValue(const Jacobian& J) {
  const Matrix6d JJt = J * J.transpose();
  Eigen::SelfAdjointEigenSolver<Matrix6d> eigen(JJt, Eigen::EigenvaluesOnly);
  return std::sqrt(std::max(eigen.eigenvalues()[0], 0.0));
}

// The surface distances of the capsule pairs closer than cutoff_m into ws->distances, after
// ForwardKinematics into ws->data; returns the smallest distance over all pairs, the same value
// as SelfCollisionDistance (if exact_min, else only over the pairs closer than the cutoff). A cheap
// lower bound rules pairs out: the distance from the shorter capsule's axis mid-point to the longer
// one's axis, less the shorter half-length and both radii. A pair whose bound exceeds both the
// cutoff and the smallest distance so far is skipped.
double CloseSelfDistances(const RobotModel& model, double cutoff_m, bool exact_min, Workspace* ws) {
  // Guards the bound against rounding: a skipped pair is farther than this for sure.
  constexpr double kBoundSlack = 1e-9;  // [m]
  for (size_t c = 0; c < model.capsules.size(); ++c) {
    const CapsuleModel& cap = model.capsules[c];
    const Eigen::Isometry3d& X_BF = ws->data.X_BF[cap.frame];
    ws->a_B[c] = X_BF * cap.a_F;
    ws->b_B[c] = X_BF * cap.b_F;
    ws->center_B[c] = 0.5 * (ws->a_B[c] + ws->b_B[c]);
  }
  ws->distances.clear();
  double best = std::numeric_limits<double>::infinity();
  for (size_t p = 0; p < model.collision_pairs.size(); ++p) {
    const auto [a, b] = model.collision_pairs[p];
    const double radii = model.capsules[a].radius_m + model.capsules[b].radius_m;
    // First the bounding spheres (centre the axis mid-point, radius half-length + radius).
    // A pair is skipped when its bound is at least `skip_at`; compared squared here.
    const double skip_at = exact_min ? std::max(cutoff_m, best) : cutoff_m;
    const double reach =
        skip_at + ws->half_length_m[a] + ws->half_length_m[b] + radii + kBoundSlack;
    if (reach >= 0 && (ws->center_B[a] - ws->center_B[b]).squaredNorm() >= reach * reach) continue;
    const auto [shorter, longer] =
        ws->half_length_m[a] <= ws->half_length_m[b] ? std::pair(a, b) : std::pair(b, a);
    const double bound =
        PointSegmentDistance(ws->center_B[shorter], ws->a_B[longer], ws->b_B[longer], nullptr) -
        ws->half_length_m[shorter] - radii - kBoundSlack;
    if (bound >= skip_at) continue;
    SelfDistance sd;
    sd.pair = static_cast<int>(p);
    sd.distance_m =
        SegmentSegmentDistance(ws->a_B[a], ws->b_B[a], ws->a_B[b], ws->b_B[b], &sd.p_BA, &sd.p_BB) -
        model.capsules[a].radius_m - model.capsules[b].radius_m;
    best = std::min(best, sd.distance_m);
    if (sd.distance_m < cutoff_m) ws->distances.push_back(sd);
  }
  return best;
}

// H and ∂H/∂q after ForwardKinematics into ws->data; *min_distance_m (may be null) receives
// the smallest capsule distance when the self-collision term is evaluated.
double CostAfterFk(const RobotModel& model, const IkOptions& o, const Eigen::VectorXd& q,
                   Workspace* ws, Eigen::VectorXd* gradient, double* min_distance_m = nullptr) {
  const int n = model.dof();
  if (gradient) gradient->setZero(n);
  double H = 0;
  if (o.weight_joint_limits > 0) {
    const double w = o.weight_joint_limits / n;
    for (int i = 0; i < n; ++i) {
      const auto& j = model.joints[i];
      if (!std::isfinite(j.lower) || !std::isfinite(j.upper) || j.upper <= j.lower) continue;
      const double half = 0.5 * (j.upper - j.lower);
      const double u = (q[i] - 0.5 * (j.upper + j.lower)) / half;
      H += w * u * u;
      if (gradient) (*gradient)[i] += w * 2 * u / half;
    }
  }
  if (o.weight_self_collision > 0 && !model.collision_pairs.empty()) {
    const double m = o.self_collision_margin_m;
    const double d_min = CloseSelfDistances(model, m, min_distance_m != nullptr, ws);
    if (min_distance_m) *min_distance_m = d_min;
    for (const SelfDistance& sd : ws->distances) {
      const double s = (m - sd.distance_m) / m;
      H += o.weight_self_collision * s * s;
      if (!gradient) continue;
      // ∂d/∂q = n̂ᵀ (J_A − J_B) with n̂ the unit vector between the closest axis points:
      // moving either closest point along n̂ changes the surface distance one-to-one.
      Eigen::Vector3d n_B = sd.p_BA - sd.p_BB;
      const double len = n_B.norm();
      if (len < 1e-12) continue;  // axes intersect: no defined direction
      n_B /= len;
      const auto& pair = model.collision_pairs[sd.pair];
      PointJacobian(model, ws->data, model.capsules[pair.first].frame, sd.p_BA, &ws->J_a);
      PointJacobian(model, ws->data, model.capsules[pair.second].frame, sd.p_BB, &ws->J_b);
      const double dH_dd = -2 * o.weight_self_collision * s / m;
      gradient->noalias() += dH_dd * ws->J_a.topRows<3>().transpose() * n_B;
      gradient->noalias() -= dH_dd * ws->J_b.topRows<3>().transpose() * n_B;
    }
  }
  if (o.weight_obstacles > 0 && !o.obstacles.empty()) {
    const double m = o.obstacle_margin_m;
    for (const CapsuleModel& cap : model.capsules) {
      if (cap.frame == 0) continue;  // the base does not move
      const Eigen::Isometry3d& X_BF = ws->data.X_BF[cap.frame];
      const Eigen::Vector3d a = X_BF * cap.a_F, b = X_BF * cap.b_F;
      for (const CapsuleObstacle& ob : o.obstacles) {
        Eigen::Vector3d p_BL, p_BO;
        const double d =
            SegmentSegmentDistance(a, b, ob.a_B, ob.b_B, &p_BL, &p_BO) - cap.radius_m - ob.radius_m;
        if (d >= m) continue;
        const double s = (m - d) / m;
        H += o.weight_obstacles * s * s;
        if (!gradient) continue;
        Eigen::Vector3d n_B = p_BL - p_BO;  // ∂d/∂q = n̂ᵀ J_L: the obstacle does not move
        const double len = n_B.norm();
        if (len < 1e-12) continue;
        n_B /= len;
        PointJacobian(model, ws->data, cap.frame, p_BL, &ws->J_a);
        gradient->noalias() +=
            (-2 * o.weight_obstacles * s / m) * ws->J_a.topRows<3>().transpose() * n_B;
      }
    }
  }
  return H;
}

void RequireFinite(const Eigen::VectorXd& q, const char* what) {
  for (int i = 0; i < q.size(); ++i)
    if (!std::isfinite(q[i]))
      throw InputError(std::string(what) + " entry " + std::to_string(i + 1) + " is " +
                       std::to_string(q[i]) + "; expected a finite number");
}

void RequireSize(const RobotModel& model, const Eigen::VectorXd& q, const char* what) {
  if (q.size() != model.dof())
    throw InputError(std::string(what) + " has " + std::to_string(q.size()) +
                     " entries; the chain '" + model.base_link + "' -> '" + model.tip_link +
                     "' of " + model.source + " has " + std::to_string(model.dof()) + " joints");
}

void RequireValid(const IkOptions& o) {
  std::string why;
  if (!o.IsValid(&why)) throw InputError("invalid IK options: " + why);
}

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
  ForwardKinematicsAndJacobian(model, *q, &ws->data);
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
    ForwardKinematicsAndJacobian(model, ws->q_trial, &ws->trial);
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
    ForwardKinematicsAndJacobian(model, *q, &ws->data);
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

bool IkOptions::IsValid(std::string* why) const {
  auto fail = [&](const std::string& text) {
    if (why) *why = text;
    return false;
  };
  auto positive = [](double v) { return std::isfinite(v) && v > 0; };
  auto non_negative = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!non_negative(damping_max))
    return fail("damping_max must be >= 0, got " + std::to_string(damping_max));
  if (!positive(singular_threshold))
    return fail("singular_threshold must be > 0, got " + std::to_string(singular_threshold));
  if (!non_negative(gain_position) || !non_negative(gain_orientation))
    return fail("gain_position and gain_orientation must be >= 0 [1/s]");
  if (!non_negative(null_space_gain))
    return fail("null_space_gain must be >= 0, got " + std::to_string(null_space_gain));
  if (!non_negative(weight_joint_limits) || !non_negative(weight_self_collision) ||
      !non_negative(weight_obstacles))
    return fail("weight_joint_limits, weight_self_collision and weight_obstacles must be >= 0");
  if (!positive(obstacle_margin_m))
    return fail("obstacle_margin_m must be > 0 [m], got " + std::to_string(obstacle_margin_m));
  for (const CapsuleObstacle& ob : obstacles)
    if (!ob.a_B.allFinite() || !ob.b_B.allFinite() || !non_negative(ob.radius_m))
      return fail("an obstacle capsule has a non-finite end point or a negative radius");
  if (!positive(self_collision_margin_m))
    return fail("self_collision_margin_m must be > 0 [m], got " +
                std::to_string(self_collision_margin_m));
  if (!positive(tolerance_position_m) || !positive(tolerance_orientation_rad))
    return fail("tolerance_position_m and tolerance_orientation_rad must be > 0");
  if (max_iterations < 1)
    return fail("max_iterations must be >= 1, got " + std::to_string(max_iterations));
  if (max_restarts < 0)
    return fail("max_restarts must be >= 0, got " + std::to_string(max_restarts));
  return true;
}

const char* IkStatusName(IkStatus status) {
  switch (status) {
    case IkStatus::kConverged:
      return "converged";
    case IkStatus::kJointLimits:
      return "joint limits";
    case IkStatus::kSingular:
      return "singular";
    case IkStatus::kMaxIterations:
      return "max iterations";
    case IkStatus::kSelfCollision:
      return "self-collision";
    case IkStatus::kUnreachable:
      return "unreachable";
  }
  return "?";
}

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

double SecondaryCost(const RobotModel& model, const IkOptions& options, const Eigen::VectorXd& q,
                     RobotData* data, Eigen::VectorXd* gradient) {
  RequireSize(model, q, "q");
  Workspace ws(model);
  ForwardKinematics(model, q, &ws.data);
  const double H = CostAfterFk(model, options, q, &ws, gradient);
  *data = ws.data;
  return H;
}

namespace {

// J Jᵀ as a sum of n rank-one updates: with a dynamic inner dimension Eigen would take its
// general (blocked) matrix product, whose set-up costs more than the 6×6 result.
Matrix6d GramMatrix(const Jacobian& J) {
  Matrix6d A = Matrix6d::Zero();
  for (int i = 0; i < J.cols(); ++i) A.noalias() += J.col(i) * J.col(i).transpose();
  return A;
}

// A = L D Lᵀ (L unit lower, no pivoting) of a 6×6 matrix's lower triangle, by hand: fixed
// size, unrolled by the compiler, no square roots, and 1/D kept for the solves. False if A is
// not (numerically) positive definite.
struct Ldlt6 {
  Matrix6d L;      // strictly below the diagonal (unit diagonal implied)
  Vector6d inv_D;  // 1 / D(i)
  Vector6d D;
  bool Factor(const Matrix6d& A) {
    for (int c = 0; c < 6; ++c) {
      double d = A(c, c);
      for (int k = 0; k < c; ++k) d -= L(c, k) * L(c, k) * D[k];
      if (!(d > 0)) return false;
      D[c] = d;
      inv_D[c] = 1 / d;
      for (int r = c + 1; r < 6; ++r) {
        double v = A(r, c);
        for (int k = 0; k < c; ++k) v -= L(r, k) * L(c, k) * D[k];
        L(r, c) = v * inv_D[c];
      }
    }
    return true;
  }
  // trace(A⁻¹) = Σ_j |row j of L⁻¹|² / D(j), L⁻¹ by forward substitution.
  double TraceOfInverse() const {
    Matrix6d L_inv = Matrix6d::Identity();
    for (int i = 1; i < 6; ++i)
      for (int c = 0; c < i; ++c) {
        double sum = 0;
        for (int k = c; k < i; ++k) sum += L(i, k) * L_inv(k, c);
        L_inv(i, c) = -sum;
      }
    return L_inv.rowwise().squaredNorm().dot(inv_D);
  }
  // A⁻¹ B by forward substitution, scaling and back substitution.
  Eigen::Matrix<double, 6, 2> Solve(const Eigen::Matrix<double, 6, 2>& B) const {
    Eigen::Matrix<double, 6, 2> X = B;
    for (int i = 1; i < 6; ++i)
      for (int k = 0; k < i; ++k) X.row(i) -= L(i, k) * X.row(k);
    for (int i = 0; i < 6; ++i) X.row(i) *= inv_D[i];
    for (int i = 4; i >= 0; --i)
      for (int k = i + 1; k < 6; ++k) X.row(i) -= L(k, i) * X.row(k);
    return X;
  }
};

// The last reference evaluation: RK4 asks twice for t + dt/2 and a step's end is the next
// step's start, so half the calls repeat a time (the reference is a function of t only).
class ReferenceCache {
 public:
  explicit ReferenceCache(const TcpReference& reference) : reference_(reference) {}
  // The twist at t; *X_BT receives the pose.
  const Vector6d& At(double t, Eigen::Isometry3d* X_BT) {
    if (!(t == t_)) {
      X_BT_.setIdentity();
      twist_.setZero();
      reference_(t, &X_BT_, &twist_);
      t_ = t;
    }
    *X_BT = X_BT_;
    return twist_;
  }

 private:
  const TcpReference& reference_;
  double t_ = std::numeric_limits<double>::quiet_NaN();
  Eigen::Isometry3d X_BT_;
  Vector6d twist_;
};

// The resolved-rate law at one state.
struct Rate {
  Vector6d error;                      // task error e at q
  Eigen::Isometry3d X_BT_d;            // the reference pose at t
  double min_self_distance_m = 0;      // at q
  bool has_min_self_distance = false;  // the cost evaluation gave it
};

// q̇ = Jᵀ y_task − k (g − Jᵀ y_g) with y = A⁻¹ rhs, A = J Jᵀ + λ² I: the damped resolved-rate
// law for the right-hand sides rhs = (ẇ_d + K e, J g); (I − J#J) g without the n×n projector.
void SolveRate(const Jacobian& J, const Eigen::Matrix<double, 6, 2>& rhs, const IkOptions& o,
               bool null_space, const Eigen::VectorXd& gradient, Eigen::VectorXd* qdot) {
  Matrix6d A = GramMatrix(J);
  Ldlt6 factors;
  const bool positive = factors.Factor(A);
  // Damping only near singularities (Nakamura): λ² grows from 0 at σ_min = ε to λ_max² at 0.
  // σ_min² = λ_min(J Jᵀ) ≥ 1 / trace((J Jᵀ)⁻¹), so when that bound clears ε² (the common
  // case) no damping applies and the eigen-decomposition is not needed.
  const double eps2 = o.singular_threshold * o.singular_threshold;
  const bool clear = positive && factors.TraceOfInverse() * eps2 <= 1;
  if (!clear) {
    const double sigma_min = std::sqrt(std::max(
        Eigen::SelfAdjointEigenSolver<Matrix6d>(A, Eigen::EigenvaluesOnly).eigenvalues()[0], 0.0));
    if (sigma_min < o.singular_threshold) {
      const double r = sigma_min / o.singular_threshold;
      A.diagonal().array() += o.damping_max * o.damping_max * (1 - r * r);
    }
  }
  Eigen::Matrix<double, 6, 2> y;
  if (clear) {
    y = factors.Solve(rhs);
  } else {
    // Semi-definite when undamped at a singularity: LDLT's pivoting copes.
    y = A.ldlt().solve(rhs);
  }
  for (int i = 0; i < J.cols(); ++i) {
    const Eigen::Matrix<double, 1, 2> Jty = J.col(i).transpose() * y;
    (*qdot)[i] = Jty[0];
    if (null_space) (*qdot)[i] -= o.null_space_gain * (gradient[i] - Jty[1]);
  }
}

// The resolved-rate law q̇ = J# (ẇ_d + K e) − k (I − J# J) ∂H/∂qᵀ at (t, q), with J# = Jᵀ A⁻¹,
// A = J Jᵀ + λ² I; leaves FK of q in ws->data. At a step's start (the sample) ∂H/∂q is
// evaluated into ws->gradient together with the exact smallest capsule distance; the later
// RK4 stages hold that gradient (zero-order hold over one step) but project it with their own
// J, so the null-space motion stays in the null space and the task keeps RK4's accuracy.
// The gradient is only a descent direction: holding it for dt changes the self-motion by
// O(dt) and saves three self-collision evaluations per step.
Rate JointRate(const RobotModel& model, ReferenceCache* reference, double t,
               const Eigen::VectorXd& q, const IkOptions& o, bool step_start, double horizon_s,
               Workspace* ws, Eigen::VectorXd* qdot) {
  const int n = model.dof();
  ForwardKinematicsAndJacobian(model, q, &ws->data);
  Rate rate;
  const Vector6d& twist = reference->At(t, &rate.X_BT_d);
  rate.error = TaskError(rate.X_BT_d, ws->data.X_BT);
  // Right-hand sides: the task rate ẇ_d + K e and J ∂H/∂qᵀ (zero without a null-space term).
  Eigen::Matrix<double, 6, 2> rhs = Eigen::Matrix<double, 6, 2>::Zero();
  rhs.col(0) = twist;
  rhs.col(0).head<3>() += o.gain_position * rate.error.head<3>();
  rhs.col(0).tail<3>() += o.gain_orientation * rate.error.tail<3>();
  const Jacobian& J = ws->data.J;
  const bool null_space =
      o.null_space_gain > 0 && (o.weight_joint_limits > 0 || o.weight_self_collision > 0 ||
                                (o.weight_obstacles > 0 && !o.obstacles.empty()));
  if (null_space) {
    if (step_start) {
      rate.min_self_distance_m = std::numeric_limits<double>::infinity();
      CostAfterFk(model, o, q, ws, &ws->gradient, &rate.min_self_distance_m);
      rate.has_min_self_distance = o.weight_self_collision > 0;
    }
    for (int i = 0; i < n; ++i) rhs.col(1) += ws->gradient[i] * J.col(i);
  }

  SolveRate(J, rhs, o, null_space, ws->gradient, qdot);
  if (!o.saturate_joint_limits || !(horizon_s > 0)) return rate;
  // Joint-limit saturation (a simple form of Flacco, De Luca & Khatib 2012, "Motion control of
  // redundant robots under joint constraints: saturation in the null space"): a joint whose rate
  // would carry it past a limit within one step is held on the limit, its column leaves J and the
  // other joints take over the task (the redundant arm usually can). Without it the
  // integration runs the joint through its limit whenever the task's drift outpaces the
  // null-space gradient, and a path the arm can follow is reported unreachable.
  auto bound = [&](int i, double rate_i) {
    const auto& j = model.joints[i];
    if (!std::isfinite(j.lower) || !std::isfinite(j.upper)) return rate_i;
    return std::clamp(rate_i, std::min(0.0, (j.lower - q[i]) / horizon_s),
                      std::max(0.0, (j.upper - q[i]) / horizon_s));
  };
  bool any = false;
  for (int i = 0; i < n && !any; ++i) any = bound(i, (*qdot)[i]) != (*qdot)[i];
  if (!any) return rate;
  ws->J_free = J;
  ws->free.setConstant(true);
  ws->dq.setZero(n);  // the held joints' rates
  Eigen::VectorXd& g_free = ws->projected;
  g_free = null_space ? ws->gradient : Eigen::VectorXd::Zero(n);
  for (int pass = 0; pass < n; ++pass) {
    bool changed = false;
    for (int i = 0; i < n; ++i) {
      if (!ws->free[i]) continue;
      const double b = bound(i, (*qdot)[i]);
      if (b == (*qdot)[i]) continue;
      ws->free[i] = false;
      ws->dq[i] = b;
      ws->J_free.col(i).setZero();
      g_free[i] = 0;
      changed = true;
    }
    if (!changed) break;
    Eigen::Matrix<double, 6, 2> rhs_free = Eigen::Matrix<double, 6, 2>::Zero();
    rhs_free.col(0) = rhs.col(0) - J * ws->dq;
    if (null_space)
      for (int i = 0; i < n; ++i) rhs_free.col(1) += g_free[i] * ws->J_free.col(i);
    SolveRate(ws->J_free, rhs_free, o, null_space, g_free, qdot);
    for (int i = 0; i < n; ++i)
      if (!ws->free[i]) (*qdot)[i] = ws->dq[i];
  }
  return rate;
}

}  // namespace

TrajectoryIkResult TrackTcpReference(const RobotModel& model, const Eigen::VectorXd& q0,
                                     const TcpReference& reference, double duration_s, double dt_s,
                                     const IkOptions& options) {
  RequireValid(options);
  RequireSize(model, q0, "the initial configuration q0");
  RequireFinite(q0, "the initial configuration q0");
  if (!(std::isfinite(dt_s) && dt_s > 0))
    throw InputError("trajectory IK step dt_s = " + std::to_string(dt_s) + "; expected > 0 s");
  if (!(std::isfinite(duration_s) && duration_s >= 0))
    throw InputError("trajectory IK duration_s = " + std::to_string(duration_s) +
                     "; expected a finite value >= 0 s");
  const double gain = std::max(options.gain_position, options.gain_orientation);
  if (gain * dt_s >= 1)
    throw InputError("trajectory IK gain " + std::to_string(gain) + " 1/s times step " +
                     std::to_string(dt_s) + " s is >= 1; the error feedback would oscillate");
  if (!reference) throw InputError("trajectory IK: no TCP reference given");

  const int n = model.dof();
  const int steps = static_cast<int>(std::ceil(duration_s / dt_s - 1e-9));
  Workspace ws(model);
  TrajectoryIkResult result;
  result.min_self_distance_m = std::numeric_limits<double>::infinity();
  JointTrajectory& traj = result.trajectory;
  traj.dt_s = dt_s;
  traj.t_s.reserve(steps + 1);
  traj.q.reserve(steps + 1);
  traj.qdot.reserve(steps + 1);
  traj.w_d.reserve(steps + 1);
  result.samples.reserve(steps + 1);
  // The reference is evaluated at min(t, duration_s).
  auto at = [duration_s](double t) { return std::min(t, duration_s); };
  ReferenceCache cache(reference);
  Eigen::VectorXd q = q0, k1(n), k2(n), k3(n), k4(n), q_mid(n);
  for (int k = 0; k <= steps; ++k) {
    const double t = k * dt_s;
    const Rate rate = JointRate(model, &cache, at(t), q, options, true, dt_s, &ws, &k1);
    TrajectoryIkSample s;
    s.position_error_m = rate.error.head<3>().norm();
    s.orientation_error_rad = rate.error.tail<3>().norm();
    s.joint_limit_violated = !model.WithinLimits(q);
    s.min_self_distance_m =
        rate.has_min_self_distance
            ? rate.min_self_distance_m
            : CloseSelfDistances(model, -std::numeric_limits<double>::infinity(), true, &ws);
    s.self_collision = s.min_self_distance_m <= 0;
    traj.t_s.push_back(t);
    traj.q.push_back(q);
    traj.qdot.push_back(k1);
    traj.w_d.push_back(WFromPose(rate.X_BT_d));
    result.samples.push_back(s);
    result.max_position_error_m = std::max(result.max_position_error_m, s.position_error_m);
    result.max_orientation_error_rad =
        std::max(result.max_orientation_error_rad, s.orientation_error_rad);
    result.any_joint_limit_violated |= s.joint_limit_violated;
    result.any_self_collision |= s.self_collision;
    result.min_self_distance_m = std::min(result.min_self_distance_m, s.min_self_distance_m);
    if (k == steps) break;
    if (options.integrator == IkIntegrator::kEuler) {
      q += dt_s * k1;
      if (options.saturate_joint_limits) ClampToLimits(model, &q);
      continue;
    }
    q_mid = q + 0.5 * dt_s * k1;
    JointRate(model, &cache, at(t + 0.5 * dt_s), q_mid, options, false, dt_s, &ws, &k2);
    q_mid = q + 0.5 * dt_s * k2;
    JointRate(model, &cache, at(t + 0.5 * dt_s), q_mid, options, false, dt_s, &ws, &k3);
    q_mid = q + dt_s * k3;
    JointRate(model, &cache, at(t + dt_s), q_mid, options, false, dt_s, &ws, &k4);
    q += dt_s / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    // Each stage keeps its own state within the limits; their blend may overshoot by O(dt²).
    if (options.saturate_joint_limits) ClampToLimits(model, &q);
  }
  return result;
}

}  // namespace cropsim::planning
