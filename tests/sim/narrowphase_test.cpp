// The narrowphase's shortcuts (SeparatedPairAlgorithm's skip of separated pairs,
// CompoundPairAlgorithm): a greenhouse row steps bit for bit as with Bullet's own narrowphase
// (GJK on every pair, Bullet's compound–compound algorithm), while a probe pushes fruits into
// and out of contact, and most of the pairs' GJK runs are left out.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "core/scenario.h"
#include "sim/execution.h"
#include "sim/greenhouse.h"
#include "sim/world.h"
#include "sim/world_testing.h"
#include "trial/trial.h"

namespace cropsim::sim {
namespace {

SceneSpec Row() {
  Scenario s = DefaultScenario();
  s.crop = CropPreset("greenhouse");
  return GenerateGreenhouse(s.crop, RobotBasePose(s.robot), s.seed);
}

/// Steps the world n times with the arm at q0 and a probe sphere moving from `from` to `to`.
void Sweep(World& w, const Eigen::VectorXd& q0, const Eigen::Vector3d& from,
           const Eigen::Vector3d& to, int n) {
  w.SetJointTargets(q0, Eigen::VectorXd::Zero(q0.size()));
  for (int i = 0; i < n; ++i) {
    WorldProbe::SetProbe(w, from + (to - from) * (double(i) / n), 0.03);
    ASSERT_TRUE(w.Step()) << *w.diverged();
  }
}

/// Every body's state, the arm's and the contact impulses of a and b bit for bit the same.
void ExpectSameSteps(const World& a, const World& b) {
  const WorldState sa = a.SaveState(), sb = b.SaveState();
  EXPECT_EQ(sa.bodies, sb.bodies);
  EXPECT_EQ(sa.arm_q, sb.arm_q);
  EXPECT_EQ(sa.arm_qdot, sb.arm_qdot);
  for (int c = 0; c < kContactCategoryCount; ++c)
    EXPECT_EQ(a.contacts()[c].impulse_Ns, b.contacts()[c].impulse_Ns) << c;
}

TEST(SeparatedPairs, AGreenhouseRowStepsBitForBitAsWithBulletsOwnNarrowphase) {
  const SceneSpec scene = Row();
  const RobotModel robot = BuiltInArm();
  const Eigen::VectorXd q0 = trial::BuiltInReadyPose();
  WorldOptions skip, every;
  skip.allow_sleeping = every.allow_sleeping = false;
  every.skip_separated_pairs = every.lean_compound_pairs = false;
  World a(scene, robot, q0, skip), b(scene, robot, q0, every);
  // Through the fruits of the first plant, level with its lowest fruit: contacts come and go.
  const FruitSpec& f = scene.plants[0].fruits[0];
  const Eigen::Vector3d from = f.p_W_center + Eigen::Vector3d(0, -0.3, 0);
  const Eigen::Vector3d to = f.p_W_center + Eigen::Vector3d(0, 0.3, 0);
  Sweep(a, q0, from, to, 480);
  Sweep(b, q0, from, to, 480);
  ExpectSameSteps(a, b);
  EXPECT_EQ(WorldProbe::ProbeForce(a), WorldProbe::ProbeForce(b));
  // The probe moved the plant: the comparison is not of two resting worlds.
  EXPECT_GT((a.FruitPose({0, 0}).translation() - f.p_W_center).norm(), 0.005);
  const auto [runs, skipped] = WorldProbe::NarrowphaseCounts(a);
  const auto [runs_b, skipped_b] = WorldProbe::NarrowphaseCounts(b);
  std::printf("GJK runs %ld, left out %ld (every pair: %ld runs)\n", runs, skipped, runs_b);
  EXPECT_EQ(skipped_b, 0);
  EXPECT_EQ(runs + skipped, runs_b);  // the same pairs reached the narrowphase
  EXPECT_GT(skipped, runs);
}

// The arm's links are compounds of several children, so the arm's sweep through a plant makes
// compound pairs with several child pairs at once (their algorithms made, run and freed in
// Bullet's order).
TEST(CompoundPairs, TheArmSweepingThroughAPlantStepsBitForBitAsWithBulletsAlgorithm) {
  const SceneSpec scene = Row();
  const RobotModel robot = BuiltInArm();
  const Eigen::VectorXd q0 = trial::BuiltInReadyPose();
  WorldOptions lean, bullet;
  lean.allow_sleeping = bullet.allow_sleeping = false;
  bullet.lean_compound_pairs = false;
  World a(scene, robot, q0, lean), b(scene, robot, q0, bullet);
  // Every joint swings from the ready pose and back, the arm's outer links through the
  // nearest plant's leaves and fruits.
  for (int i = 0; i < 960; ++i) {
    const double s = std::sin(M_PI * i / 480.0);
    const Eigen::VectorXd q = q0 + Eigen::VectorXd::Constant(q0.size(), 0.6 * s);
    for (World* w : {&a, &b}) {
      w->SetJointTargets(q, Eigen::VectorXd::Zero(q0.size()));
      ASSERT_TRUE(w->Step()) << *w->diverged();
    }
  }
  ExpectSameSteps(a, b);
  double touched = 0;
  for (int c = 0; c < kContactCategoryCount; ++c)
    if (c != static_cast<int>(ContactCategory::kSelf) &&
        c != static_cast<int>(ContactCategory::kGround))
      touched += a.contacts()[c].impulse_Ns;
  std::printf("arm's contact impulse on the plants: %.4f N s\n", touched);
  EXPECT_GT(touched, 0.01);  // the sweep met the plant
}

}  // namespace
}  // namespace cropsim::sim
