// Pose IK: solve rate on random reachable poses, statuses of expected failures, determinism and
// bad input. Residuals are recomputed here with FK, not taken from the solver's report.
#include <gtest/gtest.h>

#include "tests/common/input_error.h"

#include <cmath>
#include <limits>
#include <string>

#include "core/error.h"
#include "core/geometry.h"
#include "core/random.h"
#include "core/robot_model.h"
#include "planning/ik.h"

namespace cropsim::planning {
namespace {

struct Residual {
  double position_m, orientation_rad;
};

Residual ResidualOf(const RobotModel& model, const Eigen::Isometry3d& X_BT_d,
                    const Eigen::VectorXd& q) {
  RobotData data(model);
  ForwardKinematics(model, q, &data);
  return {(X_BT_d.translation() - data.X_BT.translation()).norm(),
          RotationError(X_BT_d.linear(), data.X_BT.linear()).norm()};
}

using cropsim::testing::InputErrorOf;

// Reachable = the TCP pose of a random in-limit, collision-free configuration.
TEST(PoseIk, SolvesAtLeast995PercentOfRandomReachablePoses) {
  const RobotModel model = BuiltInArm();
  RobotData data(model);
  Rng rng(DeriveSeed(7, "pose-ik-test"));
  const Eigen::VectorXd q_seed = model.MidConfiguration();
  IkOptions options;
  int solved = 0, targets = 0, reported_converged = 0;
  while (targets < 10000) {
    const Eigen::VectorXd q_true = RandomConfiguration(model, &rng);
    ASSERT_TRUE(model.WithinLimits(q_true));
    ForwardKinematics(model, q_true, &data);
    if (SelfCollisionDistance(model, data) <= 0) continue;
    const Eigen::Isometry3d X_BT_d = data.X_BT;
    ++targets;
    options.seed = targets;
    const IkResult r = SolvePoseIk(model, X_BT_d, q_seed, options);
    const Residual res = ResidualOf(model, X_BT_d, r.q);
    const bool ok =
        model.WithinLimits(r.q) && res.position_m <= 1e-5 && res.orientation_rad <= 1e-4;
    solved += ok;
    reported_converged += r.converged();
    // The only other outcome on reachable targets: every solution found was in self-collision.
    if (ok && !r.converged()) {
      EXPECT_EQ(r.status, IkStatus::kSelfCollision);
      EXPECT_LE(r.min_self_distance_m, 0);
    }
    // The report is honest: a converged status means the residual really is within tolerance.
    if (r.converged()) {
      EXPECT_TRUE(ok);
      EXPECT_LE(res.position_m, options.tolerance_position_m * (1 + 1e-9));
      EXPECT_GT(r.min_self_distance_m, 0);
    }
    EXPECT_NEAR(r.position_error_m, res.position_m, 1e-12);
    EXPECT_NEAR(r.orientation_error_rad, res.orientation_rad, 1e-12);
  }
  EXPECT_GE(solved, 9950) << "solved " << solved << " of " << targets;
  EXPECT_GE(reported_converged, 9950) << "collision-free solutions for " << reported_converged;
}

TEST(PoseIk, SelfCollidingSolutionIsMovedClearInTheNullSpaceWithoutARestart) {
  const RobotModel model = BuiltInArm();
  RobotData data(model);
  Rng rng(17);
  IkOptions accept_any;
  accept_any.max_restarts = 0;
  accept_any.reject_self_collision = false;
  IkOptions reject = accept_any;
  reject.reject_self_collision = true;
  int colliding = 0, repaired = 0;
  while (colliding < 50) {
    const Eigen::VectorXd q_true = RandomConfiguration(model, &rng);
    ForwardKinematics(model, q_true, &data);
    if (SelfCollisionDistance(model, data) <= 0) continue;
    const Eigen::Isometry3d X_BT_d = data.X_BT;
    const IkResult first = SolvePoseIk(model, X_BT_d, model.MidConfiguration(), accept_any);
    if (!first.converged() || first.min_self_distance_m > 0) continue;
    ++colliding;  // the plain descent ends in self-collision
    const IkResult r = SolvePoseIk(model, X_BT_d, model.MidConfiguration(), reject);
    EXPECT_EQ(r.attempts, 1);
    if (!r.converged()) continue;
    ForwardKinematics(model, r.q, &data);
    EXPECT_GT(SelfCollisionDistance(model, data), 0);
    const Residual res = ResidualOf(model, X_BT_d, r.q);
    EXPECT_LE(res.position_m, reject.tolerance_position_m * (1 + 1e-9));
    ++repaired;
  }
  // Most are repaired in place (measured: about 4 in 5); the rest are left to restarts.
  EXPECT_GE(repaired, 30);
}

TEST(PoseIk, SevenDofArmWithContinuousJointSolvesReachablePoses) {
  const RobotModel model =
      LoadRobotModel(std::string(CROPSIM_SHARED_TEST_DATA_DIR) + "/arm7.urdf", "world", "tool");
  RobotData data(model);
  Rng rng(3);
  int solved = 0;
  for (int t = 0; t < 500; ++t) {
    const Eigen::VectorXd q_true = RandomConfiguration(model, &rng);
    ForwardKinematics(model, q_true, &data);
    IkOptions options;
    options.reject_self_collision = false;  // the target itself may be in self-collision
    const IkResult r = SolvePoseIk(model, data.X_BT, model.MidConfiguration(), options);
    const Residual res = ResidualOf(model, data.X_BT, r.q);
    solved += r.converged() && res.position_m <= 1e-5 && res.orientation_rad <= 1e-4;
  }
  EXPECT_GE(solved, 495);
}

TEST(PoseIk, SameSeedGivesIdenticalSolution) {
  const RobotModel model = BuiltInArm();
  const Eigen::Isometry3d X_BT_d =
      PoseFromW((Vector6d() << 0.7, -0.3, 0.9, 0.2, -0.4, 1.0).finished());
  IkOptions options;
  options.seed = 42;
  // A poor seed, so that restarts are exercised.
  const Eigen::VectorXd q_seed = model.LowerLimits();
  const IkResult a = SolvePoseIk(model, X_BT_d, q_seed, options);
  const IkResult b = SolvePoseIk(model, X_BT_d, q_seed, options);
  EXPECT_EQ(a.q, b.q);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.status, b.status);
}

TEST(PoseIk, SolutionStaysWithinJointLimitsFromAnOutOfLimitSeed) {
  const RobotModel model = BuiltInArm();
  RobotData data(model);
  Rng rng(5);
  const Eigen::VectorXd q_true = RandomConfiguration(model, &rng);
  ForwardKinematics(model, q_true, &data);
  const Eigen::VectorXd q_seed = model.UpperLimits().array() + 1.0;
  const IkResult r = SolvePoseIk(model, data.X_BT, q_seed);
  EXPECT_TRUE(model.WithinLimits(r.q, 0));
}

TEST(PoseIk, UnreachableTargetIsAnUnreachableStatusWithTheDistanceNotAnException) {
  const RobotModel model = BuiltInArm();
  const Eigen::Isometry3d X_BT_d = PoseFromW((Vector6d() << 4.0, 0, 1.0, 0, 0, 0).finished());
  IkOptions options;
  options.max_restarts = 3;
  const IkResult r = SolvePoseIk(model, X_BT_d, model.MidConfiguration(), options);
  EXPECT_FALSE(r.converged());
  // It stalls at the stretched arm (a singular configuration), but the target is beyond any
  // reach: that, with how far, is what the status says.
  EXPECT_EQ(r.status, IkStatus::kUnreachable) << IkStatusName(r.status);
  EXPECT_NEAR(r.beyond_reach_m, std::hypot(4.0, 1.0) - ReachBound(model), 1e-12);
  EXPECT_GT(r.beyond_reach_m, 0);
  EXPECT_EQ(r.attempts, 4);
  EXPECT_TRUE(model.WithinLimits(r.q));
  const Residual res = ResidualOf(model, X_BT_d, r.q);
  EXPECT_NEAR(r.position_error_m, res.position_m, 1e-12);
  // The best is the arm stretched towards the target: shoulder at x = 0.14 m, shoulder to TCP
  // 0.35 + 0.30 + 0.20 + 0.13 = 0.98 m, so 4 − 0.14 − 0.98 = 2.88 m short.
  EXPECT_NEAR(res.position_m, 2.88, 1e-3);
  // The bound is conservative: the true shortfall is at least the distance beyond it.
  EXPECT_LE(r.beyond_reach_m, res.position_m);
}

TEST(PoseIk, AnAbsurdlyFarTargetIsUnreachableWithTheClampedSeed) {
  const RobotModel model = BuiltInArm();
  const Eigen::Isometry3d X_BT_d = PoseFromW((Vector6d() << 1e200, 0, 0, 0, 0, 0).finished());
  const IkResult r = SolvePoseIk(model, X_BT_d, model.MidConfiguration());
  EXPECT_EQ(r.status, IkStatus::kUnreachable);
  ASSERT_EQ(r.q.size(), model.dof());
  EXPECT_EQ(r.q, model.MidConfiguration());
  EXPECT_NEAR(r.beyond_reach_m / 1e200, 1.0, 1e-12);
  EXPECT_TRUE(std::isfinite(r.position_error_m));
}

TEST(PoseIk, ReachBoundCoversEveryConfiguration) {
  const RobotModel model = BuiltInArm();
  RobotData data(model);
  Rng rng(3);
  double farthest = 0;
  for (int k = 0; k < 2000; ++k) {
    ForwardKinematics(model, RandomConfiguration(model, &rng), &data);
    farthest = std::max(farthest, data.X_BT.translation().norm());
  }
  EXPECT_LE(farthest, ReachBound(model));
  EXPECT_GT(farthest, 0.6 * ReachBound(model));  // and it is not absurdly loose
}

TEST(PoseIk, TargetBeyondTheLiftIsReportedAsJointLimits) {
  // Straight up from the top of the lift: only the lift (at its upper limit) could get there.
  const RobotModel model = BuiltInArm();
  RobotData data(model);
  Eigen::VectorXd q = Eigen::VectorXd::Zero(model.dof());
  q[0] = model.joints[0].upper;
  q[2] = -M_PI / 2;  // arm straight up
  ForwardKinematics(model, q, &data);
  Eigen::Isometry3d X_BT_d = data.X_BT;
  X_BT_d.translation().z() += 0.05;
  IkOptions options;
  options.max_restarts = 0;
  const IkResult r = SolvePoseIk(model, X_BT_d, q, options);
  EXPECT_EQ(r.status, IkStatus::kJointLimits) << IkStatusName(r.status);
  EXPECT_DOUBLE_EQ(r.q[0], model.joints[0].upper);
}

TEST(PoseIk, NonFiniteTargetIsAnInputError) {
  const RobotModel model = BuiltInArm();
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() << 0.5, std::nan(""), 1.0;
  const std::string m = InputErrorOf([&] { SolvePoseIk(model, X, model.MidConfiguration()); });
  EXPECT_NE(m.find("target pose is not finite"), std::string::npos) << m;
  EXPECT_NE(m.find("nan"), std::string::npos) << m;
}

TEST(PoseIk, NonFiniteSeedIsAnInputErrorNamingTheEntry) {
  const RobotModel model = BuiltInArm();
  Eigen::VectorXd q = model.MidConfiguration();
  q[2] = std::numeric_limits<double>::infinity();
  const std::string m = InputErrorOf([&] { SolvePoseIk(model, Eigen::Isometry3d::Identity(), q); });
  EXPECT_NE(m.find("the IK seed entry 3 is inf"), std::string::npos) << m;
}

TEST(PoseIk, WrongSizeSeedIsAnInputErrorNamingBothSizes) {
  const RobotModel model = BuiltInArm();
  const std::string m = InputErrorOf(
      [&] { SolvePoseIk(model, Eigen::Isometry3d::Identity(), Eigen::VectorXd::Zero(7)); });
  EXPECT_NE(m.find("the IK seed has 7 entries"), std::string::npos) << m;
  EXPECT_NE(m.find("has 9 joints"), std::string::npos) << m;
}

TEST(PoseIk, InvalidOptionsAreAnInputError) {
  const RobotModel model = BuiltInArm();
  IkOptions options;
  options.max_iterations = 0;
  std::string why;
  EXPECT_FALSE(options.IsValid(&why));
  const std::string m = InputErrorOf([&] {
    SolvePoseIk(model, Eigen::Isometry3d::Identity(), model.MidConfiguration(), options);
  });
  EXPECT_NE(m.find("max_iterations must be >= 1, got 0"), std::string::npos) << m;
  EXPECT_TRUE(IkOptions{}.IsValid(&why));
}

}  // namespace
}  // namespace cropsim::planning
