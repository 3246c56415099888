#pragma once
// Forward kinematics and the TCP Jacobian of a RobotModel, prepared once for the many calls of
// the trajectory IK (four per step with RK4): per joint, whether its origin rotation is the
// identity and its axis a unit coordinate axis (every joint of the built-in arm), so the 3×3
// products skip the zeros. The values are ForwardKinematicsAndJacobian's, bit for bit: only
// exact zero terms are left out (tests/planning/chain_kinematics_test.cpp).
#include <vector>

#include "core/robot_model.h"

namespace cropsim::planning {

class ChainKinematics {
 public:
  explicit ChainKinematics(const RobotModel& model);
  /// data.X_BF, data.X_BT and data.J at q, as ForwardKinematicsAndJacobian gives them.
  void FkAndJacobian(const Eigen::VectorXd& q, RobotData* data) const;

 private:
  struct Joint {
    bool prismatic = false;
    bool identity_rotation = false;  // X_PJ.linear() is exactly I
    int unit_axis = -1;              // 0, 1, 2 if axis_J is exactly that unit vector, else -1
  };
  const RobotModel& model_;
  std::vector<Joint> joints_;
};

}  // namespace cropsim::planning
