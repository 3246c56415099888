#include "sim/plant_joint.h"

#include <cmath>

namespace cropsim::sim {

btVector3 RotationVector(const btQuaternion& q_in) {
  const btQuaternion q = q_in.w() < 0 ? -q_in : q_in;
  const btVector3 v(q.x(), q.y(), q.z());
  const btScalar s = v.length();
  if (s < 1e-12) return 2 * v;
  return v * (2 * std::atan2(s, q.w()) / s);
}

PlantJoint::PlantJoint(btRigidBody& part, btRigidBody* base, const btTransform& T_WC)
    : btTypedConstraint(D6_SPRING_2_CONSTRAINT_TYPE, part, base ? *base : getFixedBody()) {
  frame_a_ = part.getCenterOfMassTransform().inverse() * T_WC;
  frame_b_ = base ? base->getCenterOfMassTransform().inverse() * T_WC : T_WC;
  setJointFeedback(&feedback_);
}

std::array<bool, 3> PlantJoint::SetImplicitSpring(double k, double c, double h) {
  const btMatrix3x3 R_WC = m_rbA.getCenterOfMassTransform().getBasis() * frame_a_.getBasis();
  erp_ = h * k / (h * k + c);
  rows_ = 3;
  for (int i = 0; i < 3; ++i) {
    const btVector3 axis = R_WC.getColumn(i);
    const btScalar inv = axis.dot(m_rbA.getInvInertiaTensorWorld() * axis) +
                         axis.dot(m_rbB.getInvInertiaTensorWorld() * axis);
    cfm_[i] = (inv > 0 ? 1 / inv : 0) / (h * (h * k + c));
    implicit_[i] = cfm_[i] <= 1;
    rows_ += implicit_[i];
  }
  return implicit_;
}

void PlantJoint::getInfo1(btConstraintInfo1* info) {
  info->m_numConstraintRows = rows_;
  info->nub = rows_;
}

void PlantJoint::getInfo2(btConstraintInfo2* info) {
  // Rows come zeroed from the solver; only the non-zero Jacobian entries are written.
  const btTransform& T_WA = m_rbA.getCenterOfMassTransform();
  const btTransform& T_WB = m_rbB.getCenterOfMassTransform();
  const btVector3 a1 = T_WA.getBasis() * frame_a_.getOrigin();
  const btVector3 a2 = T_WB.getBasis() * frame_b_.getOrigin();
  const btVector3 gap = (T_WB.getOrigin() + a2) - (T_WA.getOrigin() + a1);
  const int s = info->rowskip;
  auto set3 = [](btScalar* row, const btVector3& v) {
    row[0] = v.x();
    row[1] = v.y();
    row[2] = v.z();
  };
  // Point rows, as btPoint2PointConstraint: v_A + ω_A × a1 = v_B + ω_B × a2, with
  // Baumgarte feedback of the gap at the world ERP.
  for (int i = 0; i < 3; ++i) {
    btVector3 e(0, 0, 0);
    e[i] = 1;
    info->m_J1linearAxis[i * s + i] = 1;
    info->m_J2linearAxis[i * s + i] = -1;
    set3(info->m_J1angularAxis + i * s, a1.cross(e));
    set3(info->m_J2angularAxis + i * s, -a2.cross(e));
    info->m_constraintError[i * s] = info->fps * info->erp * gap[i];
  }
  if (rows_ == 3) return;
  // Spring rows: (ω_A − ω_B)·axis driven by the rotation vector θ from A's joint frame to
  // B's, softened by the CFM into the backward-Euler spring-damper.
  const btMatrix3x3 R_WCa = T_WA.getBasis() * frame_a_.getBasis();
  const btMatrix3x3 R_WCb = T_WB.getBasis() * frame_b_.getBasis();
  btQuaternion q_error;
  (R_WCb * R_WCa.transpose()).getRotation(q_error);
  const btVector3 theta = RotationVector(q_error);
  int row = 3;
  for (int k = 0; k < 3; ++k) {
    if (!implicit_[k]) continue;
    const int r = row++ * s;
    const btVector3 axis = R_WCa.getColumn(k);
    set3(info->m_J1angularAxis + r, axis);
    set3(info->m_J2angularAxis + r, -axis);
    info->m_constraintError[r] = info->fps * erp_ * theta.dot(axis);
    info->cfm[r] = cfm_[k];
  }
}

void PlantSpring::Apply() const {
  if (!joint->isEnabled() || (!b->isActive() && !(a && a->isActive()))) return;
  const btQuaternion q_WCa = a ? a->getOrientation() * q_AC : q_AC;
  const btQuaternion q_WCb = b->getOrientation() * q_BC;
  const btVector3 theta = RotationVector(q_WCb * q_WCa.inverse());
  const btVector3 w_rel =
      b->getAngularVelocity() - (a ? a->getAngularVelocity() : btVector3(0, 0, 0));
  const btMatrix3x3 R_WC(q_WCa);
  btVector3 spring(0, 0, 0), damper(0, 0, 0);
  for (int i = 0; i < 3; ++i) {
    if (!axes[i]) continue;
    const btVector3 axis = R_WC.getColumn(i);
    spring -= k * theta.dot(axis) * axis;
    damper -= c * w_rel.dot(axis) * axis;
  }
  b->applyTorque(spring + damper);
  if (a) a->applyTorque(-spring);
}

}  // namespace cropsim::sim
