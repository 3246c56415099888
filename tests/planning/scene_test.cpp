#include <gtest/gtest.h>

#include "tests/common/input_error.h"

#include <functional>

#include "core/error.h"
#include "planning/harvest.h"
#include "planning/scene.h"

namespace cropsim::planning {
namespace {

using cropsim::testing::InputErrorOf;

const char* kScene = R"(
tcp_start: [0.6, -0.1, 0.9, 0, 0, 0]
fruit: {center_m: [0.89, 0.03, 0.95], radius_m: 0.04}
stem: {point_m: [0.95, 0.02, 0.0], direction: [0, 0.2, 1], radius_m: 0.006}
other_stems: [{point_m: [0.96, 0.35, 0.0], radius_m: 0.007}]
other_fruits: [{center_m: [0.9, 0.33, 1.1], radius_m: 0.04}]
bounds: {center_m: [0.8, 0.0], radius_m: 0.5}
)";

PlanningScene Load(const std::string& text) {
  YamlMap m = YamlMap::LoadString(text, "scene.yaml");
  PlanningScene s = LoadPlanningScene(m);
  m.Finish();
  return s;
}

TEST(PlanningScene, LoadsEveryFieldAndNormalisesTheStemDirection) {
  const PlanningScene s = Load(kScene);
  EXPECT_EQ(s.w_start[0], 0.6);
  EXPECT_EQ(s.fruit.p_BC, Eigen::Vector3d(0.89, 0.03, 0.95));
  EXPECT_NEAR(s.stem.direction.norm(), 1, 1e-15);
  EXPECT_NEAR(s.stem.direction.y() / s.stem.direction.z(), 0.2, 1e-15);
  ASSERT_EQ(s.other_stems.size(), 1u);
  EXPECT_EQ(s.other_stems[0].direction, Eigen::Vector3d::UnitZ());
  EXPECT_EQ(s.other_stems[0].radius_m, 0.007);
  ASSERT_EQ(s.other_fruits.size(), 1u);
  EXPECT_EQ(s.bounds.radius_m, 0.5);
  // The stem centre of a tilted stem is its axis point at the fruit's height.
  EXPECT_NEAR((s.StemCenter() - Eigen::Vector3d(0.95, 0.02 + 0.2 * 0.95, 0.95)).norm(), 0, 1e-12);
}

TEST(PlanningScene, SampleScenesLoad) {
  for (const char* name : {"front.yaml", "behind.yaml"}) {
    const PlanningScene s =
        LoadPlanningSceneFile(std::string(CROPSIM_SOURCE_DIR) + "/planning/scenes/" + name);
    EXPECT_TRUE(ValidatePlanningScene(s).empty()) << name;
  }
}

TEST(PlanningScene, RejectsUnknownKeysBadValuesAndNaNNamingTheKey) {
  std::string msg = InputErrorOf([] { Load(std::string(kScene) + "fruits: 1\n"); });
  EXPECT_NE(msg.find("'fruits'"), std::string::npos) << msg;
  msg = InputErrorOf([] { Load("tcp_start: [0.6, -0.1, .nan, 0, 0, 0]\n"); });
  EXPECT_NE(msg.find("'tcp_start'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("not finite"), std::string::npos) << msg;
  msg = InputErrorOf([] {
    Load(
        "tcp_start: [0.6, -0.1, 0.9, 0, 0, 0]\nfruit: {center_m: [0.89, 0.03, 0.95], radius_m: "
        "-1}\n");
  });
  EXPECT_NE(msg.find("'fruit.radius_m'"), std::string::npos) << msg;
  msg = InputErrorOf([] {
    Load(
        "tcp_start: [0.6, -0.1, 0.9, 0, 0, 0]\nfruit: {center_m: [0.89, 0.03, 0.95], radius_m: "
        "0.04}\n"
        "stem: {point_m: [0.95, 0.02, 0.0], direction: [1, 0, 0.1], radius_m: 0.006}\n");
  });
  EXPECT_NE(msg.find("'stem.direction'"), std::string::npos) << msg;
  msg = InputErrorOf([] { Load("tcp_start: [0.6, -0.1, 0.9]\n"); });
  EXPECT_NE(msg.find("has 3 numbers; expected 6"), std::string::npos) << msg;
  msg = InputErrorOf([] { Load("fruit: {center_m: [0, 0, 1], radius_m: 0.04}\n"); });
  EXPECT_NE(msg.find("'tcp_start'"), std::string::npos) << msg;
}

TEST(PlanningScene, RejectsAGoalInsideTheStemAndAStartInsideAnObstacle) {
  std::string text = kScene;
  text.replace(text.find("[0.89, 0.03, 0.95]"), 18, "[0.95, 0.21, 0.95]");
  std::string msg = InputErrorOf([&] { Load(text); });
  EXPECT_NE(msg.find("scene.yaml"), std::string::npos) << msg;
  EXPECT_NE(msg.find("goal (fruit centre (0.95, 0.21, 0.95)) is inside the stem"),
            std::string::npos)
      << msg;
  text = kScene;
  text.replace(text.find("[0.6, -0.1, 0.9, 0, 0, 0]"), 25, "[0.905, 0.335, 1.1, 0, 0, 0]");
  msg = InputErrorOf([&] { Load(text); });
  EXPECT_NE(msg.find("start (TCP (0.905, 0.335, 1.1)) is inside obstacle other_fruits[0]"),
            std::string::npos)
      << msg;
}

TEST(PlannerConfig, LoadsOverDefaultsAndRejectsBadValuesNamingTheKey) {
  YamlMap m = YamlMap::LoadString(
      "planner: navfn\nheuristic: {entry_radius_m: 0.12}\nnavfn: {kappa: 6, stem_margin_m: 0.03}\n"
      "limits: {tcp_speed_max_m_s: 0.3}\nsample_rate_hz: 500\nik: {integrator: euler, "
      "gain_position: 30}\n",
      "plan.yaml");
  const PlannerConfig c = LoadPlannerConfig(m);
  EXPECT_EQ(c.planner, PlannerKind::kNavigationFunction);
  EXPECT_EQ(c.heuristic.entry_radius_m, 0.12);
  EXPECT_EQ(c.heuristic.s_e, 0.8);
  EXPECT_EQ(c.navfn.descent.kappa, 6);
  EXPECT_EQ(c.navfn.stem_margin_m, 0.03);
  EXPECT_EQ(c.limits.tcp_speed_max_m_s, 0.3);
  EXPECT_EQ(c.sample_rate_hz, 500);
  EXPECT_EQ(c.ik.integrator, IkIntegrator::kEuler);
  EXPECT_EQ(c.ik.gain_position, 30);
  EXPECT_EQ(c.ik.gain_orientation, IkOptions{}.gain_orientation);
  const auto load = [](const std::string& text) {
    YamlMap mm = YamlMap::LoadString(text, "plan.yaml");
    LoadPlannerConfig(mm);
  };
  std::string msg = InputErrorOf([&] { load("heuristic: {s_a: 0.8, s_e: 0.8}\n"); });
  EXPECT_NE(msg.find("'heuristic.s_a'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("0 < s_a < s_e < 1"), std::string::npos) << msg;
  msg = InputErrorOf([&] { load("planner: rrt\n"); });
  EXPECT_NE(msg.find("'rrt' is not one of: straight, heuristic, navfn"), std::string::npos) << msg;
  msg = InputErrorOf([&] { load("navfn: {kapa: 3}\n"); });
  EXPECT_NE(msg.find("'navfn.kapa'"), std::string::npos) << msg;
  msg = InputErrorOf([&] { load("limits: {tcp_speed_max_m_s: .nan}\n"); });
  EXPECT_NE(msg.find("'limits.tcp_speed_max_m_s'"), std::string::npos) << msg;
}

}  // namespace
}  // namespace cropsim::planning
