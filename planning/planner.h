#pragma once
/// The workspace planners behind one interface (OMPL style): a planar problem in, a status
/// and a planar path out. Expected failures (a descent that does not converge or stalls in a
/// local minimum) are PlannerStatus values; bad input throws InputError.
#include <Eigen/Core>
#include <memory>
#include <string>
#include <vector>

#include "planning/navigation_function.h"
#include "planning/planar_path.h"
#include "planning/scene.h"

namespace cropsim::planning {

enum class PlannerKind { kStraight, kHeuristic, kNavigationFunction };
/// "straight", "heuristic", "navfn".
const char* PlannerKindName(PlannerKind kind);
/// Inverse of PlannerKindName; throws InputError naming the value and the choices.
PlannerKind PlannerKindFromName(const std::string& name);

/// kInvalidInput is only returned by PlanHarvest, for a scene that the planner cannot plan
/// in (e.g. a perceived stem through the fruit centre); the planners themselves throw.
enum class PlannerStatus { kSuccess, kNotConverged, kLocalMinimum, kInvalidInput };
const char* PlannerStatusName(PlannerStatus status);

struct Circle {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();  // [m]
  double radius_m = 0;
};

/// The planar problem in the horizontal plane of B.
struct PlanarProblem {
  Eigen::Vector2d start = Eigen::Vector2d::Zero();  // TCP start [m]
  Eigen::Vector2d goal = Eigen::Vector2d::Zero();   // fruit centre [m]
  Circle stem;                                      // stem centre r_st and stem radius
  std::vector<Circle> obstacles;                    // other stems and fruits in this plane
  Circle bounds;                                    // bounding circle
};

/// The planar problem of a scene: stems cut at the fruit's height, other fruits whose
/// sphere crosses that height as circles of their cross-section.
PlanarProblem MakePlanarProblem(const PlanningScene& scene);

/// The navigation-function planner: the stem becomes a circle of radius stem + margin;
/// other obstacles are included only on request (the paper used the stem alone).
struct NavfnPlannerParams {
  NavigationFunctionOptions descent;
  double stem_margin_m = 0.02;     // added to the stem radius for the obstacle [m]
  double obstacle_margin_m = 0.0;  // added to other obstacles' radii [m]
  bool include_other_obstacles = false;
  double resample_spacing_m = 0.005;  // arc-length spacing of the path's spline knots [m]
};

struct PlanarPlan {
  PlannerStatus status = PlannerStatus::kSuccess;
  std::string message;  // why it stopped, for non-success
  PlanarPath path;      // empty unless status is kSuccess
  /// s at which the 6-D completion's blends finish: s_e for the heuristic, 1 otherwise.
  double blend_end_s = 1;
  Eigen::MatrixXd raw_points;  // navfn: the descent iterates (2 × K) [m]; else empty
  int iterations = 0;
};

class WorkspacePlanner {
 public:
  virtual ~WorkspacePlanner() = default;
  virtual PlannerKind kind() const = 0;
  /// Empty if Plan() accepts the problem; otherwise why, naming the value (NaN, start or goal
  /// in the stem or an obstacle, overlapping obstacles, invalid parameters, r_s ≥ r_e + L).
  virtual std::string Validate(const PlanarProblem& problem) const = 0;
  /// Throws InputError with Validate()'s message on invalid input.
  virtual PlanarPlan Plan(const PlanarProblem& problem) const = 0;
};

std::unique_ptr<WorkspacePlanner> MakeStraightLinePlanner();
std::unique_ptr<WorkspacePlanner> MakeHeuristicPlanner(const HeuristicParams& params);
std::unique_ptr<WorkspacePlanner> MakeNavigationFunctionPlanner(const NavfnPlannerParams& params);

/// The sphere world the navfn planner descends in (exposed for figures and tests).
SphereWorld MakePlanarSphereWorld(const PlanarProblem& problem, const NavfnPlannerParams& params);

}  // namespace cropsim::planning
