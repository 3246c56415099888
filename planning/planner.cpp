#include "planning/planner.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/error.h"

namespace cropsim::planning {

const char* PlannerKindName(PlannerKind kind) {
  switch (kind) {
    case PlannerKind::kStraight:
      return "straight";
    case PlannerKind::kHeuristic:
      return "heuristic";
    case PlannerKind::kNavigationFunction:
      return "navfn";
  }
  return "?";
}

PlannerKind PlannerKindFromName(const std::string& name) {
  for (PlannerKind k :
       {PlannerKind::kStraight, PlannerKind::kHeuristic, PlannerKind::kNavigationFunction})
    if (name == PlannerKindName(k)) return k;
  throw InputError("unknown planner '" + name + "'; expected one of: straight, heuristic, navfn");
}

const char* PlannerStatusName(PlannerStatus status) {
  switch (status) {
    case PlannerStatus::kInvalidInput:
      return "invalid_input";
    case PlannerStatus::kSuccess:
      return "success";
    case PlannerStatus::kNotConverged:
      return "not_converged";
    case PlannerStatus::kLocalMinimum:
      return "local_minimum";
  }
  return "?";
}

PlanarProblem MakePlanarProblem(const PlanningScene& scene) {
  PlanarProblem p;
  const double z = scene.fruit.p_BC.z();
  p.start = scene.w_start.head<2>();
  p.goal = scene.fruit.p_BC.head<2>();
  p.stem = {scene.StemCenter().head<2>(), scene.stem.radius_m};
  for (const auto& s : scene.other_stems)
    p.obstacles.push_back({s.AxisPointAtHeight(z).head<2>(), s.radius_m});
  for (const auto& f : scene.other_fruits) {
    const double dz = f.p_BC.z() - z;
    if (std::abs(dz) < f.radius_m)
      p.obstacles.push_back({f.p_BC.head<2>(), std::sqrt(f.radius_m * f.radius_m - dz * dz)});
  }
  const PlanarBounds b = scene.EffectiveBounds();
  p.bounds = {b.center, b.radius_m};
  return p;
}

namespace {

std::string P2(const Eigen::Vector2d& v) {
  std::ostringstream out;
  out << "(" << v.x() << ", " << v.y() << ")";
  return out.str();
}

// Checks common to all planners: empty, or what is wrong, naming the value.
std::string CheckProblem(const PlanarProblem& p, const char* planner) {
  const std::string who = std::string(planner) + " planner: ";
  if (!p.start.allFinite() || !p.goal.allFinite() || !p.stem.center.allFinite() ||
      !std::isfinite(p.stem.radius_m))
    return who + "start " + P2(p.start) + ", goal " + P2(p.goal) + " or stem " + P2(p.stem.center) +
           " is not finite (NaN or inf)";
  if ((p.goal - p.start).norm() < 1e-6) return who + "start and goal coincide at " + P2(p.goal);
  std::ostringstream out;
  const double goal_d = (p.goal - p.stem.center).norm();
  if (goal_d <= p.stem.radius_m) {
    out << who << "the goal " << P2(p.goal) << " is inside the stem (centre " << P2(p.stem.center)
        << ", radius " << p.stem.radius_m << " m): distance " << goal_d << " m";
    return out.str();
  }
  const double start_d = (p.start - p.stem.center).norm();
  if (start_d <= p.stem.radius_m) {
    out << who << "the start " << P2(p.start) << " is inside the stem (centre " << P2(p.stem.center)
        << ", radius " << p.stem.radius_m << " m)";
    return out.str();
  }
  for (size_t i = 0; i < p.obstacles.size(); ++i) {
    const auto& o = p.obstacles[i];
    if ((p.start - o.center).norm() <= o.radius_m) {
      out << who << "the start " << P2(p.start) << " is inside obstacle " << i << " (centre "
          << P2(o.center) << ", radius " << o.radius_m << " m)";
      return out.str();
    }
  }
  return "";
}

void ThrowIfInvalid(const WorkspacePlanner& planner, const PlanarProblem& problem) {
  const std::string why = planner.Validate(problem);
  if (!why.empty()) throw InputError(why);
}

class StraightLinePlanner final : public WorkspacePlanner {
 public:
  PlannerKind kind() const override { return PlannerKind::kStraight; }
  std::string Validate(const PlanarProblem& problem) const override {
    return CheckProblem(problem, "straight");
  }
  PlanarPlan Plan(const PlanarProblem& problem) const override {
    ThrowIfInvalid(*this, problem);
    PlanarPlan plan;
    plan.path = PlanarPath(CubicSplineCurve::Through({problem.start, problem.goal}));
    return plan;
  }
};

class HeuristicPlanner final : public WorkspacePlanner {
 public:
  explicit HeuristicPlanner(const HeuristicParams& p) : params_(p) {}
  PlannerKind kind() const override { return PlannerKind::kHeuristic; }
  std::string Validate(const PlanarProblem& problem) const override {
    const std::string why = CheckProblem(problem, "heuristic");
    if (!why.empty()) return why;
    return ValidateHeuristicInput(problem.start, problem.goal, problem.stem.center, params_);
  }
  PlanarPlan Plan(const PlanarProblem& problem) const override {
    ThrowIfInvalid(*this, problem);
    PlanarPlan plan;
    plan.path =
        PlanarPath(MakeHeuristicCurve(problem.start, problem.goal, problem.stem.center, params_));
    plan.blend_end_s = params_.s_e;
    return plan;
  }

 private:
  HeuristicParams params_;
};

class NavigationFunctionPlanner final : public WorkspacePlanner {
 public:
  explicit NavigationFunctionPlanner(const NavfnPlannerParams& p) : params_(p) {}
  PlannerKind kind() const override { return PlannerKind::kNavigationFunction; }
  std::string Validate(const PlanarProblem& problem) const override {
    std::string why = CheckProblem(problem, "navfn");
    if (!why.empty()) return why;
    if (!params_.descent.IsValid(&why)) return "navfn planner: " + why;
    if (!std::isfinite(params_.resample_spacing_m) || params_.resample_spacing_m <= 0)
      return "navfn planner: resample_spacing_m = " + std::to_string(params_.resample_spacing_m) +
             "; expected > 0";
    if (!std::isfinite(params_.stem_margin_m) || params_.stem_margin_m < 0 ||
        !std::isfinite(params_.obstacle_margin_m) || params_.obstacle_margin_m < 0)
      return "navfn planner: stem_margin_m = " + std::to_string(params_.stem_margin_m) +
             ", obstacle_margin_m = " + std::to_string(params_.obstacle_margin_m) +
             "; expected finite values >= 0";
    const SphereWorld world = MakePlanarSphereWorld(problem, params_);
    why = ValidateSphereWorld(world);
    if (!why.empty()) return why;
    if (SphereWorldClearance(world, problem.start) <= 0)
      return "navfn planner: the start " + P2(problem.start) +
             " is not in free space (inside the stem obstacle of radius stem + stem_margin_m, "
             "another obstacle, or outside the bounds)";
    return "";
  }
  PlanarPlan Plan(const PlanarProblem& problem) const override {
    ThrowIfInvalid(*this, problem);
    const SphereWorld world = MakePlanarSphereWorld(problem, params_);
    const DescentResult d = DescendNavigationFunction(world, problem.start, params_.descent);
    PlanarPlan plan;
    plan.raw_points = d.points;
    plan.iterations = d.iterations;
    if (d.status != DescentStatus::kConverged) {
      std::ostringstream out;
      out << "navigation-function descent " << DescentStatusName(d.status) << " after "
          << d.iterations << " iterations, " << d.final_distance_m << " m from the goal (kappa "
          << params_.descent.kappa << ")";
      plan.status = d.status == DescentStatus::kLocalMinimum ? PlannerStatus::kLocalMinimum
                                                             : PlannerStatus::kNotConverged;
      plan.message = out.str();
      return plan;
    }
    // End exactly on the goal, then knots every resample_spacing_m of arc length.
    Eigen::MatrixXd pts = d.points;
    pts.conservativeResize(Eigen::NoChange, pts.cols() + 1);
    pts.col(pts.cols() - 1) = problem.goal;
    double length = 0;
    for (Eigen::Index i = 1; i < pts.cols(); ++i) length += (pts.col(i) - pts.col(i - 1)).norm();
    const int n =
        std::clamp(static_cast<int>(std::ceil(length / params_.resample_spacing_m)) + 1, 4, 2000);
    const Eigen::MatrixXd r = ResampleByArcLength(pts, n);
    std::vector<Eigen::Vector2d> knots(static_cast<size_t>(n));
    for (int i = 0; i < n; ++i) knots[static_cast<size_t>(i)] = r.col(i);
    plan.path = PlanarPath(CubicSplineCurve::Through(std::move(knots)));
    return plan;
  }

 private:
  NavfnPlannerParams params_;
};

}  // namespace

SphereWorld MakePlanarSphereWorld(const PlanarProblem& problem, const NavfnPlannerParams& params) {
  SphereWorld w;
  w.dim = 2;
  w.goal = problem.goal;
  w.bound_center = problem.bounds.center;
  w.bound_radius_m = problem.bounds.radius_m;
  w.centers.push_back(problem.stem.center);
  w.radii_m.push_back(problem.stem.radius_m + params.stem_margin_m);
  if (params.include_other_obstacles) {
    for (const auto& o : problem.obstacles) {
      w.centers.push_back(o.center);
      w.radii_m.push_back(o.radius_m + params.obstacle_margin_m);
    }
  }
  return w;
}

std::unique_ptr<WorkspacePlanner> MakeStraightLinePlanner() {
  return std::make_unique<StraightLinePlanner>();
}
std::unique_ptr<WorkspacePlanner> MakeHeuristicPlanner(const HeuristicParams& params) {
  return std::make_unique<HeuristicPlanner>(params);
}
std::unique_ptr<WorkspacePlanner> MakeNavigationFunctionPlanner(const NavfnPlannerParams& params) {
  return std::make_unique<NavigationFunctionPlanner>(params);
}

}  // namespace cropsim::planning
