// Solves a pose of the built-in arm with the installed library and checks it by FK.
#include <cstdio>

#include "core/robot_model.h"
#include "planning/ik.h"

int main() {
  const cropsim::RobotModel arm = cropsim::BuiltInArm();
  cropsim::RobotData data(arm);
  Eigen::VectorXd q = arm.MidConfiguration();
  q[1] += 0.3;
  cropsim::ForwardKinematics(arm, q, &data);
  const Eigen::Isometry3d target = data.X_BT;
  const cropsim::planning::IkResult r =
      cropsim::planning::SolvePoseIk(arm, target, arm.MidConfiguration());
  cropsim::ForwardKinematics(arm, r.q, &data);
  const double error = (data.X_BT.translation() - target.translation()).norm();
  std::printf("consumer: %s, %d DOF, IK %s, FK residual %.2e m\n", arm.name.c_str(), arm.dof(),
              cropsim::planning::IkStatusName(r.status), error);
  return r.converged() && error < 1e-5 ? 0 : 1;
}
