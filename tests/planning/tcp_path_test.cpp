#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/geometry.h"
#include "planning/paper_scenes.h"
#include "planning/planner.h"
#include "planning/tcp_path.h"

namespace cropsim::planning {
namespace {

struct Fixture {
  PlanningScene scene;
  PlanarPlan plan;
  TcpPath path;
  Fixture(PlannerKind kind, int goal) {
    scene = Figure4Scene().SceneForGoal(goal);
    scene.w_start << 0.55, -0.15, 0.7, 0.3, -0.2, 0.4;  // tilted start, lower than the fruit
    const PlanarProblem pr = MakePlanarProblem(scene);
    std::unique_ptr<WorkspacePlanner> planner =
        kind == PlannerKind::kHeuristic  ? MakeHeuristicPlanner({})
        : kind == PlannerKind::kStraight ? MakeStraightLinePlanner()
                                         : MakeNavigationFunctionPlanner({});
    plan = planner->Plan(pr);
    path = TcpPath(plan.path, scene.w_start, scene.fruit.p_BC.z(), plan.blend_end_s);
  }
};

TEST(TcpPath, StartsAtTheStartPoseAndEndsLevelAtTheGoalHeadingAlongTheTangent) {
  for (PlannerKind kind :
       {PlannerKind::kStraight, PlannerKind::kHeuristic, PlannerKind::kNavigationFunction}) {
    for (int goal : {0, 3, 6}) {
      const Fixture f(kind, goal);
      Vector6d w0, w1;
      f.path.Evaluate(0, &w0);
      f.path.Evaluate(1, &w1);
      EXPECT_LT((w0 - f.scene.w_start).norm(), 1e-12);
      EXPECT_LT((w1.head<3>() - f.scene.fruit.p_BC).norm(), 1e-9);
      EXPECT_NEAR(w1[3], 0, 1e-12);
      EXPECT_NEAR(w1[4], 0, 1e-12);
      // The heading is the direction of motion arriving at the goal, by a backward difference
      // (a long one for the heuristic, whose last piece is straight and has p'(1) = p''(1) = 0).
      const double h = kind == PlannerKind::kHeuristic ? 0.05 : 1e-6;
      const Eigen::Vector2d chord = f.plan.path.Position(1) - f.plan.path.Position(1 - h);
      EXPECT_NEAR(WrapAngle(w1[5] - std::atan2(chord.y(), chord.x())), 0, 1e-5)
          << PlannerKindName(kind) << " goal " << goal;
      // The tool's approach axis (+x of the TCP) points along it.
      const Eigen::Vector3d approach = PoseFromW(w1).linear().col(0);
      EXPECT_NEAR(approach.head<2>().normalized().dot(chord.normalized()), 1, 1e-9);
      EXPECT_NEAR(approach.z(), 0, 1e-12);
      // The turn is the shorter one.
      EXPECT_LE(std::abs(w1[5] - w0[5]), std::numbers::pi + 1e-12);
    }
  }
}

TEST(TcpPath, HeuristicFinishesTheBlendsAtTheEntryPointSoTheApproachIsHorizontalAndStraight) {
  const Fixture f(PlannerKind::kHeuristic, 2);
  const double s_e = f.plan.blend_end_s;
  EXPECT_EQ(s_e, HeuristicParams{}.s_e);
  Vector6d we, w;
  f.path.Evaluate(s_e, &we);
  for (int i = 0; i <= 50; ++i) {
    f.path.Evaluate(s_e + (1 - s_e) * i / 50.0, &w);
    EXPECT_LT((w.tail<4>() - we.tail<4>()).norm(), 1e-12) << "z and orientation frozen after s_e";
  }
  EXPECT_NEAR(we[2], f.scene.fruit.p_BC.z(), 1e-12);
}

TEST(TcpPath, DerivativesMatchFiniteDifferencesAndTheTwistMatchesTheRotationRate) {
  const Fixture f(PlannerKind::kHeuristic, 5);
  for (double s : {0.05, 0.3, 0.55, 0.79, 0.9}) {
    const double h = 1e-6;
    Vector6d w, dw, d2w, wp, wm;
    f.path.Evaluate(s, &w, &dw, &d2w);
    f.path.Evaluate(s + h, &wp);
    f.path.Evaluate(s - h, &wm);
    EXPECT_LT(((wp - wm) / (2 * h) - dw).norm(), 1e-6) << s;
    EXPECT_LT(((wp - 2 * w + wm) / (h * h) - d2w).norm(), 1e-2) << s;
    // ω from R(s+h) R(s−h)ᵀ.
    const Eigen::Vector3d omega_fd =
        RotationError(PoseFromW(wp).linear(), PoseFromW(wm).linear()) / (2 * h);
    EXPECT_LT((f.path.TwistPerUnitRate(s).tail<3>() - omega_fd).norm(), 1e-6) << s;
  }
}

TEST(TimeScaling, HasZeroVelocityAndAccelerationAtBothEnds) {
  const TimeScaling ts{2.5};
  EXPECT_EQ(ts.s(0), 0);
  EXPECT_EQ(ts.s(2.5), 1);
  EXPECT_EQ(ts.s_dot(0), 0);
  EXPECT_EQ(ts.s_dot(2.5), 0);
  EXPECT_EQ(ts.s_ddot(0), 0);
  EXPECT_EQ(ts.s_ddot(2.5), 0);
  EXPECT_NEAR(ts.s_dot(1.25), 1.875 / 2.5, 1e-12);
  const double h = 1e-6;
  EXPECT_NEAR((ts.s(1.0 + h) - ts.s(1.0 - h)) / (2 * h), ts.s_dot(1.0), 1e-8);
}

TEST(TimeScaling, MinimumDurationIsTheShortestThatRespectsTheTcpLimits) {
  for (PlannerKind kind :
       {PlannerKind::kStraight, PlannerKind::kHeuristic, PlannerKind::kNavigationFunction}) {
    const Fixture f(kind, 1);
    SpeedLimits lim;
    lim.tcp_speed_max_m_s = 0.2;
    lim.tcp_angular_speed_max_rad_s = 0.8;
    const double T = MinimumDurationForTcpLimits(f.path, lim);
    const auto peak = [&](double duration) {
      const TimeScaling ts{duration};
      double v = 0, w = 0;
      for (int i = 0; i <= 20000; ++i) {
        const double t = duration * i / 20000;
        const Vector6d tw = f.path.TwistPerUnitRate(ts.s(t)) * ts.s_dot(t);
        v = std::max(v, tw.head<3>().norm() / lim.tcp_speed_max_m_s);
        w = std::max(w, tw.tail<3>().norm() / lim.tcp_angular_speed_max_rad_s);
      }
      return std::max(v, w);
    };
    EXPECT_LE(peak(T), 1.0) << PlannerKindName(kind);
    EXPECT_GT(peak(0.99 * T), 1.0) << PlannerKindName(kind) << ": T is not the smallest";
    // Zero TCP velocity at both ends.
    const TimeScaling ts{T};
    EXPECT_EQ((f.path.TwistPerUnitRate(0) * ts.s_dot(0)).norm(), 0);
    EXPECT_EQ((f.path.TwistPerUnitRate(1) * ts.s_dot(T)).norm(), 0);
  }
}

}  // namespace
}  // namespace cropsim::planning
