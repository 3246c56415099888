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

PlantJoint::PlantJoint(btRigidBody& part, btRigidBody* base, btRigidBody& world,
                       const btTransform& T_WC)
    : btTypedConstraint(D6_SPRING_2_CONSTRAINT_TYPE, part, base ? *base : world),
      to_world_(base == nullptr) {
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

void PlantJoint::SetHorizontalPointSpring(double k, double c, double h) {
  const btVector3 a1 = m_rbA.getCenterOfMassTransform().getBasis() * frame_a_.getOrigin();
  const btVector3 a2 = m_rbB.getCenterOfMassTransform().getBasis() * frame_b_.getOrigin();
  point_erp_ = h * k / (h * k + c);
  for (int i = 0; i < 2; ++i) {
    btVector3 e(0, 0, 0);
    e[i] = 1;
    const btVector3 ra = a1.cross(e), rb = a2.cross(e);
    const btScalar inv = m_rbA.getInvMass() + ra.dot(m_rbA.getInvInertiaTensorWorld() * ra) +
                         m_rbB.getInvMass() + rb.dot(m_rbB.getInvInertiaTensorWorld() * rb);
    point_cfm_[i] = (inv > 0 ? 1 / inv : 0) / (h * (h * k + c));
  }
}

void PlantJoint::SetPredicted(const btScalar* impulses, const Row* rows, int n, btScalar step_s) {
  predicted_rows_ = n;
  predicted_row_ = rows;
  predicted_force_a_.setZero();
  for (int i = 0; i < n; ++i) predicted_[i] = impulses[i];
  // Only the point rows (the first three, along x, y, z) push the part's centre.
  for (int i = 0; i < 3 && i < n; ++i) predicted_force_a_[i] = impulses[i] / step_s;
}

int PlantJoint::Rows(btScalar fps, btScalar erp, Row* rows) const {
  const btTransform& T_WA = m_rbA.getCenterOfMassTransform();
  const btTransform& T_WB = m_rbB.getCenterOfMassTransform();
  const btVector3 a1 = T_WA.getBasis() * frame_a_.getOrigin();
  const btVector3 a2 = T_WB.getBasis() * frame_b_.getOrigin();
  const btVector3 gap = (T_WB.getOrigin() + a2) - (T_WA.getOrigin() + a1);
  // Point rows, as btPoint2PointConstraint: v_A + ω_A × a1 = v_B + ω_B × a2, with
  // Baumgarte feedback of the gap at the world ERP.
  for (int i = 0; i < 3; ++i) {
    btVector3 e(0, 0, 0);
    e[i] = 1;
    Row& r = rows[i];
    r.lin_a = e;
    r.ang_a = a1.cross(e);
    r.lin_b = -e;
    r.ang_b = -a2.cross(e);
    r.err = fps * erp * gap[i];
    r.cfm = 0;
    if (point_erp_ >= 0 && i < 2) {
      r.err = fps * point_erp_ * gap[i];
      r.cfm = point_cfm_[i];
    }
  }
  if (rows_ == 3) return 3;
  // Spring rows: (ω_A − ω_B)·axis driven by the rotation vector θ from A's joint frame to
  // B's, softened by the CFM into the backward-Euler spring-damper.
  const btMatrix3x3 R_WCa = T_WA.getBasis() * frame_a_.getBasis();
  const btMatrix3x3 R_WCb = T_WB.getBasis() * frame_b_.getBasis();
  btQuaternion q_error;
  (R_WCb * R_WCa.transpose()).getRotation(q_error);
  const btVector3 theta = RotationVector(q_error);
  int n = 3;
  for (int k = 0; k < 3; ++k) {
    if (!implicit_[k]) continue;
    Row& r = rows[n++];
    const btVector3 axis = R_WCa.getColumn(k);
    r.lin_a = r.lin_b = btVector3(0, 0, 0);
    r.ang_a = axis;
    r.ang_b = -axis;
    r.err = fps * erp_ * theta.dot(axis);
    r.cfm = cfm_[k];
  }
  return n;
}

void PlantJoint::getInfo1(btConstraintInfo1* info) {
  info->m_numConstraintRows = solver_rows_ ? rows_ : 0;
  info->nub = info->m_numConstraintRows;
}

void PlantJoint::getInfo2(btConstraintInfo2* info) {
  // With a prediction this step, its rows are this step's rows: the bodies have not moved.
  Row computed[kMaxRows];
  const int n = predicted_rows_ > 0 ? predicted_rows_ : Rows(info->fps, info->erp, computed);
  const Row* rows = predicted_rows_ > 0 ? predicted_row_ : computed;
  const int s = info->rowskip;
  auto set3 = [](btScalar* out, const btVector3& v) {
    out[0] = v.x();
    out[1] = v.y();
    out[2] = v.z();
  };
  const btMatrix3x3& Ia = m_rbA.getInvInertiaTensorWorld();
  const btMatrix3x3& Ib = m_rbB.getInvInertiaTensorWorld();
  for (int i = 0; i < n; ++i) {
    const Row& r = rows[i];
    set3(info->m_J1linearAxis + i * s, r.lin_a);
    set3(info->m_J1angularAxis + i * s, r.ang_a);
    set3(info->m_J2linearAxis + i * s, r.lin_b);
    set3(info->m_J2angularAxis + i * s, r.ang_b);
    info->m_constraintError[i * s] = r.err;
    if (r.cfm == 0) continue;
    info->cfm[i * s] = r.cfm;
    // The predicted impulse is outside the solver's λ; its share of the CFM term
    // (λ cfm, solver units) goes into the error, which the solver scales by 1 / (J M⁻¹ Jᵀ).
    if (i < predicted_rows_) {
      const btScalar jmj = r.lin_a.length2() * m_rbA.getInvMass() + r.ang_a.dot(Ia * r.ang_a) +
                           r.lin_b.length2() * m_rbB.getInvMass() + r.ang_b.dot(Ib * r.ang_b);
      info->m_constraintError[i * s] -= predicted_[i] * r.cfm * jmj;
    }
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
