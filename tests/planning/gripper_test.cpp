// The gripper as the planners see it (planning/gripper.h) and the gripper-aware options of
// the planners: sizes from crops9.urdf, the box-cylinder distance against sampled boxes,
// navfn's footprint and final approach, and the heuristic's entry radius.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <random>

#include "core/error.h"
#include "planning/gripper.h"
#include "planning/harvest.h"
#include "planning/paper_scenes.h"

namespace cropsim::planning {
namespace {

constexpr double kPi = std::numbers::pi;

TEST(Gripper, SizesOfTheBuiltInArmAreThoseOfItsUrdfBoxes) {
  const GripperGeometry g = GripperFromRobot(BuiltInArm());
  // crops9.urdf, link gripper (TCP at x = 0.13): palm box at x 0.04 (0.06 × 0.15 × 0.07),
  // fingers at x 0.145, y ±0.065 (0.15 × 0.01 × 0.04), camera_link at (0.03, 0, 0.075)
  // (0.025 × 0.09 × 0.025).
  ASSERT_EQ(g.boxes.size(), 4u);
  int fingers = 0;
  for (const auto& b : g.boxes) fingers += b.finger;
  EXPECT_EQ(fingers, 2);
  EXPECT_NEAR(g.finger_tip_m, 0.145 + 0.075 - 0.13, 1e-12);
  EXPECT_NEAR(g.jaw_opening_m, 2 * (0.065 - 0.005), 1e-12);
  EXPECT_NEAR(g.palm_front_m, 0.04 + 0.03 - 0.13, 1e-12);
  EXPECT_NEAR(g.half_width_m, 0.075, 1e-12);
  // The furthest point: the camera's corner (−0.1125, ±0.045, 0.0875) beats the palm's
  // (−0.12, ±0.075, ±0.035).
  EXPECT_NEAR(g.reach_m, std::sqrt(0.1125 * 0.1125 + 0.045 * 0.045 + 0.0875 * 0.0875), 1e-12);
  EXPECT_GT(g.reach_m, std::sqrt(0.12 * 0.12 + 0.075 * 0.075 + 0.035 * 0.035));
}

TEST(Gripper, CylinderDistanceMatchesADenseSamplingOfTheBoxes) {
  const GripperGeometry g = GripperFromRobot(BuiltInArm());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int checked = 0, overlapping = 0;
  for (int trial = 0; trial < 60; ++trial) {
    Eigen::Isometry3d X_BT = Eigen::Isometry3d::Identity();
    X_BT.linear() = (Eigen::AngleAxisd(kPi * u(rng), Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitY()))
                        .toRotationMatrix();
    X_BT.translation() = Eigen::Vector3d(0.5, 0.1, 0.9);
    CylinderObstacle c;
    c.p_BA = X_BT.translation() + Eigen::Vector3d(0.15 * u(rng), 0.15 * u(rng), 0);
    c.direction = Eigen::Vector3d(0.1 * u(rng), 0.1 * u(rng), 1).normalized();
    c.radius_m = 0.006;
    const double d = GripperCylinderDistance(g, X_BT, c);
    // Independent: the smallest axis distance over a 1 mm-ish grid filling every box.
    double brute = 1e9;
    for (const auto& b : g.boxes) {
      const Eigen::Vector3d h = b.half_extents_m;
      const int n = 24;
      for (int i = 0; i <= n; ++i)
        for (int j = 0; j <= n; ++j)
          for (int k = 0; k <= n; ++k) {
            const Eigen::Vector3d q(h.x() * (2.0 * i / n - 1), h.y() * (2.0 * j / n - 1),
                                    h.z() * (2.0 * k / n - 1));
            brute = std::min(brute, c.AxisDistance(X_BT * (b.X_TS * q)));
          }
    }
    brute -= c.radius_m;
    EXPECT_LE(d, brute + 1e-9) << "trial " << trial;  // the samples lie in the boxes
    if (brute > 0.007) {
      EXPECT_NEAR(d, brute, 0.007) << "trial " << trial;  // grid spacing ≤ 6.3 mm
      ++checked;
    } else if (brute < 0) {
      EXPECT_LT(d, 0) << "trial " << trial;
      ++overlapping;
    }
  }
  EXPECT_GT(checked, 20);
  EXPECT_GT(overlapping, 3);
}

// Goals 5 cm from the stem every 15° about it, seen from the paper's start.
PaperGoalScene CloseGoals() {
  PaperGoalScene fig = Figure4Scene();
  fig.goal_radius_m = 0.05;
  fig.goal_angles_rad.clear();
  for (int a = -180; a < 180; a += 15) fig.goal_angles_rad.push_back(a * kPi / 180);
  return fig;
}

TEST(NavfnGripperFootprint, KeepsTheGripperOffTheStemWhereTheTcpDiscDoesNot) {
  const GripperGeometry g = GripperFromRobot(BuiltInArm());
  const PaperGoalScene fig = CloseGoals();
  int tcp_overlaps = 0;
  for (size_t i = 0; i < fig.goal_angles_rad.size(); ++i) {
    const PlanningScene scene = fig.SceneForGoal(static_cast<int>(i));
    for (bool footprint : {false, true}) {
      PlannerConfig c;
      c.planner = PlannerKind::kNavigationFunction;
      c.navfn_gripper_footprint = footprint;
      const PlanarPlan plan = MakePlanner(c, &g)->Plan(MakePlanarProblem(scene));
      ASSERT_EQ(plan.status, PlannerStatus::kSuccess) << i << " " << plan.message;
      const TcpPath path(plan.path, scene.w_start, scene.fruit.p_BC.z(), plan.blend_end_s);
      const double d = MinGripperStemClearance(g, path, scene, 401, nullptr);
      if (!footprint) {
        tcp_overlaps += d < 0;
        continue;
      }
      EXPECT_GT(d, 0.02) << "goal " << i << " at " << fig.goal_angles_rad[i];
      // The final approach: the stem ahead of the fruit, in its shadow, at the goal pose.
      ASSERT_TRUE(plan.approach_point.allFinite());
      Vector6d w;
      path.Evaluate(1, &w);
      const Eigen::Vector3d p_T = PoseFromW(w).inverse() * scene.StemCenter();
      EXPECT_GT(p_T.x(), 0) << "goal " << i;
      EXPECT_LE(std::abs(p_T.y()), scene.fruit.radius_m - scene.stem.radius_m - 0.005 + 1e-3)
          << "goal " << i;
      // The orientation is final from the approach point on: the last piece is straight.
      path.Evaluate(plan.blend_end_s, &w);
      EXPECT_NEAR((w.head<2>() - plan.approach_point).norm(), 0, 2e-3) << "goal " << i;
    }
  }
  EXPECT_GE(tcp_overlaps, 3) << "the TCP-only disc should let the gripper cross the stem";
}

TEST(HeuristicEntryRadius, FromTheGripperTheFingertipsClearTheFruitAtTheEntryPoint) {
  const GripperGeometry g = GripperFromRobot(BuiltInArm());
  const PaperGoalScene fig = CloseGoals();
  PlannerConfig c;
  c.heuristic_entry_from_gripper = true;
  for (size_t i = 0; i < fig.goal_angles_rad.size(); ++i) {
    const PlanningScene scene = fig.SceneForGoal(static_cast<int>(i));
    const PlanarPlan plan = MakePlanner(c, &g)->Plan(MakePlanarProblem(scene));
    ASSERT_EQ(plan.status, PlannerStatus::kSuccess);
    const double r_e = 0.05 + scene.fruit.radius_m + g.finger_tip_m + c.heuristic_entry_margin_m;
    EXPECT_NEAR(plan.entry_radius_m, r_e, 1e-12);
    const TcpPath path(plan.path, scene.w_start, scene.fruit.p_BC.z(), plan.blend_end_s);
    Vector6d w;
    path.Evaluate(plan.blend_end_s, &w);
    const Eigen::Isometry3d X_BT = PoseFromW(w);
    const Eigen::Vector3d tip = X_BT * Eigen::Vector3d(g.finger_tip_m, 0, 0);
    EXPECT_NEAR((tip - scene.fruit.p_BC).norm(), scene.fruit.radius_m + 0.01, 1e-6) << i;
    EXPECT_GT(MinGripperStemClearance(g, path, scene, 401, nullptr), 0) << "goal " << i;
  }
  // The paper's fixed r_e when the option is off.
  const PlanarPlan fixed =
      MakePlanner(PlannerConfig{})->Plan(MakePlanarProblem(fig.SceneForGoal(0)));
  EXPECT_EQ(fixed.entry_radius_m, HeuristicParams{}.entry_radius_m);
}

TEST(GripperOptions, NeedTheGrippersShapesAndAreReadFromYaml) {
  PlannerConfig c;
  c.navfn_gripper_footprint = true;
  c.planner = PlannerKind::kNavigationFunction;
  EXPECT_THROW(MakePlanner(c), InputError);
  YamlMap map(YAML::Load("planner: navfn\nnavfn: {footprint: gripper, approach_extra_m: 0.04}\n"
                         "heuristic: {entry_radius: gripper, entry_margin_m: 0.02}\n"
                         "gripper_check: true\n"),
              "test.yaml");
  const PlannerConfig r = LoadPlannerConfig(map);
  EXPECT_TRUE(r.navfn_gripper_footprint);
  EXPECT_TRUE(r.heuristic_entry_from_gripper);
  EXPECT_TRUE(r.gripper_check);
  EXPECT_EQ(r.navfn.approach_extra_m, 0.04);
  EXPECT_EQ(r.heuristic_entry_margin_m, 0.02);
  YamlMap bad(YAML::Load("navfn: {footprint: fingers}\n"), "bad.yaml");
  try {
    LoadPlannerConfig(bad);
    ADD_FAILURE() << "accepted footprint: fingers";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("footprint"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace cropsim::planning
