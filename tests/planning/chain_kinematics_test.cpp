// ChainKinematics leaves out only exact zero terms, so its poses and Jacobian must equal
// ForwardKinematicsAndJacobian's bit for bit, on the built-in arm (unit axes, identity origin
// rotations) and on arm7 (rpy origins, a skewed and a negative axis, a continuous joint).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "core/random.h"
#include "core/robot_model.h"
#include "planning/chain_kinematics.h"

namespace cropsim::planning {
namespace {

void ExpectSameAsCoreKinematics(const RobotModel& model, uint64_t seed) {
  const ChainKinematics chain(model);
  RobotData core(model), fast(model);
  Rng rng(seed);
  for (int trial = 0; trial < 500; ++trial) {
    Eigen::VectorXd q(model.dof());
    for (int i = 0; i < model.dof(); ++i) {
      const auto& j = model.joints[i];
      const double lo = std::isfinite(j.lower) ? j.lower : -7,
                   hi = std::isfinite(j.upper) ? j.upper : 7;
      q[i] = trial == 0 ? 0.0 : rng.Uniform(lo, hi);
    }
    ForwardKinematicsAndJacobian(model, q, &core);
    chain.FkAndJacobian(q, &fast);
    for (int k = 0; k <= model.dof(); ++k)
      ASSERT_TRUE(core.X_BF[k].matrix() == fast.X_BF[k].matrix())
          << model.name << " frame " << k << " trial " << trial << "\n"
          << (core.X_BF[k].matrix() - fast.X_BF[k].matrix());
    ASSERT_TRUE(core.X_BT.matrix() == fast.X_BT.matrix()) << model.name << " trial " << trial;
    ASSERT_TRUE(core.J == fast.J) << model.name << " trial " << trial << "\n" << (core.J - fast.J);
  }
}

TEST(ChainKinematics, EqualsTheCoreKinematicsBitForBitOnTheBuiltInArm) {
  ExpectSameAsCoreKinematics(BuiltInArm(), 11);
}

TEST(ChainKinematics, EqualsTheCoreKinematicsBitForBitWithRotatedOriginsAndSkewedAxes) {
  ExpectSameAsCoreKinematics(
      LoadRobotModel(std::string(CROPSIM_SHARED_TEST_DATA_DIR) + "/arm7.urdf", "world", "tool"),
      12);
}

}  // namespace
}  // namespace cropsim::planning
