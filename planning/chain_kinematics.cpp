#include "planning/chain_kinematics.h"

#include <cmath>

namespace cropsim::planning {

ChainKinematics::ChainKinematics(const RobotModel& model) : model_(model) {
  for (const JointModel& j : model.joints) {
    Joint c;
    c.prismatic = j.type == JointType::kPrismatic;
    c.identity_rotation = j.X_PJ.linear() == Eigen::Matrix3d::Identity();
    for (int a = 0; a < 3; ++a)
      if (j.axis_J == Eigen::Vector3d::Unit(a)) c.unit_axis = a;
    joints_.push_back(c);
  }
}

void ChainKinematics::FkAndJacobian(const Eigen::VectorXd& q, RobotData* data) const {
  const int n = model_.dof();
  for (int k = 0; k < n; ++k) {
    const JointModel& j = model_.joints[k];
    const Joint& c = joints_[k];
    const Eigen::Isometry3d& X_BP = data->X_BF[k];
    Eigen::Isometry3d& X_BF = data->X_BF[k + 1];
    // R_BJ = R_BP R_PJ: with R_PJ = I every product of it is a coefficient times 1 plus zeros.
    Eigen::Matrix3d R_BJ;
    if (c.identity_rotation)
      R_BJ = X_BP.linear();
    else
      R_BJ = X_BP.linear() * j.X_PJ.linear();
    const Eigen::Vector3d p_BJ = X_BP.linear() * j.X_PJ.translation() + X_BP.translation();
    if (c.prismatic) {
      // R_JF = I, p_JF = axis q.
      X_BF.linear() = R_BJ;
      if (c.unit_axis >= 0)
        X_BF.translation() = R_BJ.col(c.unit_axis) * q[k];
      else
        X_BF.translation().noalias() = R_BJ * (j.axis_J * q[k]);
      X_BF.translation() += p_BJ;
    } else if (c.unit_axis >= 0) {
      // Eigen's AngleAxis about a unit axis a: c on the other two diagonal entries, (1 - c) + c
      // on a's, ±s off the diagonal in the plane normal to a; R_BF's columns are then one or
      // two products of R_BJ's columns.
      const double s = std::sin(q[k]), co = std::cos(q[k]);
      const int a = c.unit_axis, u = (a + 1) % 3, v = (a + 2) % 3;
      // R_JF: e_u -> co e_u + s e_v, e_v -> -s e_u + co e_v, e_a -> ((1 - co) + co) e_a.
      X_BF.linear().col(u) = R_BJ.col(u) * co + R_BJ.col(v) * s;
      X_BF.linear().col(v) = R_BJ.col(u) * -s + R_BJ.col(v) * co;
      X_BF.linear().col(a) = R_BJ.col(a) * ((1 - co) + co);
      X_BF.translation() = p_BJ;
    } else {
      X_BF.linear().noalias() = R_BJ * Eigen::AngleAxisd(q[k], j.axis_J).toRotationMatrix();
      X_BF.translation() = p_BJ;
    }
  }
  const Eigen::Isometry3d& X_BN = data->X_BF[n];
  data->X_BT.linear().noalias() = X_BN.linear() * model_.X_NT.linear();
  data->X_BT.translation().noalias() = X_BN.linear() * model_.X_NT.translation();
  data->X_BT.translation() += X_BN.translation();
  // The TCP Jacobian (PointJacobian at the TCP): a unit axis picks a column of R_BF.
  const Eigen::Vector3d p_BT = data->X_BT.translation();
  data->J.resize(6, n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Isometry3d& X_BF = data->X_BF[k + 1];
    const int a = joints_[k].unit_axis;
    const Eigen::Vector3d z_B = a >= 0 ? Eigen::Vector3d(X_BF.linear().col(a))
                                       : Eigen::Vector3d(X_BF.linear() * model_.joints[k].axis_J);
    if (joints_[k].prismatic) {
      data->J.col(k).head<3>() = z_B;
      data->J.col(k).tail<3>().setZero();
    } else {
      data->J.col(k).head<3>() = z_B.cross(p_BT - X_BF.translation());
      data->J.col(k).tail<3>() = z_B;
    }
  }
}

}  // namespace cropsim::planning
