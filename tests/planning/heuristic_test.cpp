#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/error.h"
#include "planning/planar_path.h"
#include "planning/planner.h"

namespace cropsim::planning {
namespace {

constexpr double kPi = std::numbers::pi;

struct StemScene {
  Eigen::Vector2d start{0.55, -0.15}, stem{0.95, 0.0}, goal;
  HeuristicParams params;
  explicit StemScene(double goal_angle_rad) {
    goal = stem + 0.06 * Eigen::Vector2d(std::cos(goal_angle_rad), std::sin(goal_angle_rad));
  }
  PlanarPath Path() const { return PlanarPath(MakeHeuristicCurve(start, goal, stem, params)); }
};

double Radius(const PlanarPath& path, const Eigen::Vector2d& c, double s) {
  return (path.Position(s) - c).norm();
}

TEST(HeuristicPlanner, MeetsTheBoundaryValuesOfTheRadiusAndEndsAtTheGoal) {
  for (double angle : {0.0, 0.7, 2.0, kPi, -2.5}) {
    const StemScene su(angle);
    const PlanarPath path = su.Path();
    EXPECT_NEAR(Radius(path, su.stem, 0), (su.start - su.stem).norm(), 1e-12);
    EXPECT_NEAR((path.Position(0) - su.start).norm(), 0, 1e-12);
    EXPECT_NEAR(Radius(path, su.stem, su.params.s_e), su.params.entry_radius_m, 1e-12);
    EXPECT_NEAR((path.Position(1) - su.goal).norm(), 0, 1e-12);
    // The entry point (r_e, φ_g): on the ray from the stem centre through the goal.
    const Eigen::Vector2d entry =
        su.stem + su.params.entry_radius_m * (su.goal - su.stem).normalized();
    EXPECT_NEAR((path.Position(su.params.s_e) - entry).norm(), 0, 1e-12) << angle;
  }
}

TEST(HeuristicPlanner, NeverEntersTheEntryCircleBeforeTheEntryPoint) {
  for (double angle = -kPi + 0.05; angle < kPi; angle += 0.3) {
    const StemScene su(angle);
    const PlanarPath path = su.Path();
    double prev = Radius(path, su.stem, 0);
    for (int i = 1; i <= 800; ++i) {
      const double s = su.params.s_e * i / 800;
      const double r = Radius(path, su.stem, s);
      EXPECT_GE(r, su.params.entry_radius_m - 1e-12) << "s = " << s;
      EXPECT_LE(r, prev + 1e-15) << "radius must decrease monotonically, s = " << s;
      prev = r;
    }
  }
}

TEST(HeuristicPlanner, IsTwiceContinuouslyDifferentiableAtSaAndSe) {
  const StemScene su(0.5);
  const PlanarPath path = su.Path();
  for (double s0 : {su.params.s_a, su.params.s_e}) {
    Eigen::Vector2d p_l, v_l, a_l, p_r, v_r, a_r;
    const double eps = 1e-9;
    path.Evaluate(s0 - eps, &p_l, &v_l, &a_l);
    path.Evaluate(s0 + eps, &p_r, &v_r, &a_r);
    EXPECT_LT((p_l - p_r).norm(), 1e-8) << "C0 at s = " << s0;
    EXPECT_LT((v_l - v_r).norm(), 1e-6) << "C1 at s = " << s0;
    EXPECT_LT((a_l - a_r).norm(), 1e-5) << "C2 at s = " << s0;
    // The analytic derivatives agree with central differences on both sides.
    for (double side : {-1.0, 1.0}) {
      const double s = s0 + side * 1e-3, h = 1e-5;
      Eigen::Vector2d p, v, a;
      path.Evaluate(s, &p, &v, &a);
      const Eigen::Vector2d fd_v = (path.Position(s + h) - path.Position(s - h)) / (2 * h);
      const Eigen::Vector2d fd_a = (path.Position(s + h) - 2 * p + path.Position(s - h)) / (h * h);
      EXPECT_LT((fd_v - v).norm(), 1e-6);
      EXPECT_LT((fd_a - a).norm(), 1e-3);
    }
  }
}

TEST(HeuristicPlanner, LastPieceIsAStraightRadialSegmentFromTheEntryPoint) {
  const StemScene su(2.3);
  const PlanarPath path = su.Path();
  const Eigen::Vector2d dir = (su.goal - su.stem).normalized();
  for (int i = 0; i <= 100; ++i) {
    const double s = su.params.s_e + (1 - su.params.s_e) * i / 100;
    const Eigen::Vector2d d = path.Position(s) - su.stem;
    EXPECT_NEAR(dir.x() * d.y() - dir.y() * d.x(), 0, 1e-12) << "off the radial line at s = " << s;
    EXPECT_GT(d.dot(dir), 0);
  }
  EXPECT_NEAR(path.GoalTangent().dot(-dir), 1, 1e-9) << "the approach is radial, towards the stem";
}

TEST(HeuristicPlanner, GoesRoundTheShorterWayForAGoalBehindTheStem) {
  // The start is at ≈ −159° about the stem; the goal straight behind it (0°) is 159° away
  // anticlockwise and 201° clockwise.
  const StemScene su_behind(0.0);
  const double phi_s = std::atan2(su_behind.start.y() - su_behind.stem.y(),
                                  su_behind.start.x() - su_behind.stem.x());
  const HeuristicCurve h =
      MakeHeuristicCurve(su_behind.start, su_behind.goal, su_behind.stem, su_behind.params);
  EXPECT_NEAR(h.delta_phi, -phi_s, 1e-12);
  EXPECT_GT(h.delta_phi, 0);
  // Anticlockwise from −159° to 0° passes −90°: round the −y side of the stem.
  const PlanarPath path(h);
  double min_y = 1e9, max_y = -1e9;
  for (int i = 0; i <= 200; ++i) {
    const Eigen::Vector2d d = path.Position(i / 200.0) - su_behind.stem;
    min_y = std::min(min_y, d.y());
    max_y = std::max(max_y, d.y());
  }
  EXPECT_LT(min_y, -0.09) << "swings round the −y side";
  EXPECT_LT(max_y, 0.01) << "never crosses to the +y side";
  // A goal at 135°: 294° anticlockwise or 66° clockwise → clockwise (negative Δφ).
  const StemScene su_side(135 * kPi / 180);
  EXPECT_LT(MakeHeuristicCurve(su_side.start, su_side.goal, su_side.stem, su_side.params).delta_phi,
            0);
  EXPECT_LE(
      std::abs(
          MakeHeuristicCurve(su_side.start, su_side.goal, su_side.stem, su_side.params).delta_phi),
      kPi);
}

std::string ErrorOf(const HeuristicParams& p, Eigen::Vector2d start = {0.55, -0.15},
                    Eigen::Vector2d goal = {0.89, 0.0}) {
  try {
    MakeHeuristicCurve(start, goal, {0.95, 0.0}, p);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(HeuristicPlanner, RejectsInvalidParametersNamingThem) {
  HeuristicParams p;
  p.s_a = 0.8;
  p.s_e = 0.8;
  EXPECT_NE(ErrorOf(p).find("s_a = 0.8, s_e = 0.8"), std::string::npos) << ErrorOf(p);
  p.s_a = 0.9;
  EXPECT_NE(ErrorOf(p).find("0 < s_a < s_e < 1"), std::string::npos);
  p = {};
  p.entry_radius_m = std::nan("");
  EXPECT_NE(ErrorOf(p).find("entry_radius_m = nan"), std::string::npos) << ErrorOf(p);
  p = {};
  p.length_scale_m = 0.2;  // r_s ≈ 0.427 ≥ r_e + L = 0.3
  EXPECT_NE(ErrorOf(p).find("r_s = 0.427"), std::string::npos) << ErrorOf(p);
  EXPECT_NE(ErrorOf(p).find("r_e + L = 0.3"), std::string::npos) << ErrorOf(p);
  EXPECT_NE(ErrorOf({}, {std::nan(""), 0}).find("not finite"), std::string::npos);
}

TEST(HeuristicPlanner, PlannerRejectsAGoalInsideTheStem) {
  PlanarProblem pr;
  pr.start = {0.55, -0.15};
  pr.stem = {{0.95, 0}, 0.006};
  pr.goal = {0.953, 0.0};
  pr.bounds = {{0.75, 0}, 0.5};
  try {
    MakeHeuristicPlanner({})->Plan(pr);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("goal (0.953, 0) is inside the stem"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace cropsim::planning
