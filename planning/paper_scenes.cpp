#include "planning/paper_scenes.h"

#include <cmath>
#include <numbers>

namespace cropsim::planning {

std::vector<int> PaperGoalScene::BehindGoals() const {
  std::vector<int> out;
  for (size_t i = 0; i < goal_angles_rad.size(); ++i)
    if (std::abs(goal_angles_rad[i]) < std::numbers::pi / 2) out.push_back(static_cast<int>(i));
  return out;
}

PlanningScene PaperGoalScene::SceneForGoal(int i) const {
  PlanningScene s;
  s.w_start << p_start, 0, 0, 0;
  const double a = goal_angles_rad.at(static_cast<size_t>(i));
  s.fruit.p_BC = stem_center + goal_radius_m * Eigen::Vector3d(std::cos(a), std::sin(a), 0);
  s.fruit.radius_m = fruit_radius_m;
  s.stem.p_BA = Eigen::Vector3d(stem_center.x(), stem_center.y(), 0);
  s.stem.direction = Eigen::Vector3d::UnitZ();
  s.stem.radius_m = stem_radius_m;
  s.bounds.center = (stem_center.head<2>() + p_start.head<2>()) / 2;
  s.bounds.radius_m = 0.45;
  return s;
}

PaperGoalScene Figure4Scene() {
  PaperGoalScene s;
  const double deg = std::numbers::pi / 180;
  for (double a : {0.0, 45.0, 90.0, 135.0, 180.0, -135.0, -90.0, -45.0})
    s.goal_angles_rad.push_back(a * deg);
  return s;
}

std::vector<PaperGoalComparison> CompareOnPaperGoals(const PaperGoalScene& fig,
                                                     const PlannerConfig& config) {
  std::vector<PaperGoalComparison> out;
  for (size_t i = 0; i < fig.goal_angles_rad.size(); ++i) {
    const PlanningScene scene = fig.SceneForGoal(static_cast<int>(i));
    const PlanarProblem problem = MakePlanarProblem(scene);
    PaperGoalComparison c;
    c.goal_angle_rad = fig.goal_angles_rad[i];
    for (PlannerKind kind : {PlannerKind::kHeuristic, PlannerKind::kNavigationFunction}) {
      PlannerConfig cfg = config;
      cfg.planner = kind;
      const bool h = kind == PlannerKind::kHeuristic;
      PlanarPlan& plan = h ? c.heuristic : c.navfn;
      plan = MakePlanner(cfg)->Plan(problem);
      if (plan.status != PlannerStatus::kSuccess) continue;
      const TcpPath path(plan.path, scene.w_start, scene.fruit.p_BC.z(), plan.blend_end_s);
      ComputePathMetrics(path, scene, GraspZoneRadius(scene, cfg),
                         h ? &c.heuristic_metrics : &c.navfn_metrics);
    }
    out.push_back(std::move(c));
  }
  return out;
}

Figure5Scene MakeFigure5Scene() {
  Figure5Scene f;
  f.world.dim = 2;
  f.world.goal = Eigen::Vector2d(0.55, 0.35);
  f.world.bound_center = Eigen::Vector2d(0.0, 0.0);
  f.world.bound_radius_m = 1.0;
  f.world.centers = {Eigen::Vector2d(-0.1, 0.3), Eigen::Vector2d(0.3, -0.25),
                     Eigen::Vector2d(0.35, 0.5)};
  f.world.radii_m = {0.2, 0.15, 0.12};
  f.start = Eigen::Vector2d(-0.6, -0.3);
  f.kappa = 4;
  return f;
}

}  // namespace cropsim::planning
