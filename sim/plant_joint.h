#pragma once
// The include wall (docs/architecture.md): only the module's own sources define
// CROPSIM_BUILDING_SIM.
#ifndef CROPSIM_BUILDING_SIM
#error "sim/plant_joint.h is private to sim/ (Bullet-typed): use sim/world.h"
#endif
/// Plant joints for the Bullet world (internal to sim/): the attachment point of a plant part
/// locked by three hard rows and, on the axes where the spring is stiff, the relative
/// rotation held by soft rows that act as a backward-Euler spring-damper; the soft axes get
/// their spring as explicit torques instead (PlantSpring).
///
/// Why not btGeneric6DofSpring2Constraint: its setup (Euler angles, limit motors for six
/// axes) costs as much per step as solving its rows, and its explicit spring rows are solved
/// as constraint rows, costing iterations; a leaf's spring is exact as a torque. The
/// dynamics are the same: the same locked point, the same implicit spring law.
#include <btBulletDynamicsCommon.h>

#include <array>

namespace cropsim::sim {

class PlantJoint : public btTypedConstraint {
 public:
  static constexpr int kMaxRows = 6;
  /// One constraint row: J_A·(v_A, ω_A) + J_B·(v_B, ω_B) + E λ = err, E = cfm·(J M⁻¹ Jᵀ).
  struct Row {
    btVector3 lin_a, ang_a, lin_b, ang_b;
    btScalar err = 0, cfm = 0;
  };

  /// Joint at world frame T_WC holding a part (body A) on its base (body B), or, base null,
  /// on `world`: a static body of this world alone. (Bullet's shared getFixedBody() would
  /// have every world, on every thread, add its constraint references to one object.)
  PlantJoint(btRigidBody& part, btRigidBody* base, btRigidBody& world, const btTransform& T_WC);

  /// Holds the relative rotation about each of the frame's axes with a spring k [N·m/rad]
  /// and damper c [N·m·s/rad], implicit at step h [s]: ERP = h k / (h k + c),
  /// CFM = D / (h (h k + c)), D the row's effective inertia (Bullet scales CFM by it). Only
  /// axes with CFM ≤ 1 get a row: beyond it sequential impulses stop converging (soft axes,
  /// such as a leaf's bending, whose ω h ≪ 1: PlantSpring samples them accurately). Returns
  /// the axes that got one.
  std::array<bool, 3> SetImplicitSpring(double k, double c, double h);

  /// Softens the point rows along world x and y (z stays locked) into a backward-Euler
  /// spring k [N/m] and damper c [N·s/m] about the built position, as SetImplicitSpring does
  /// for rotations (a clip on a swaying wire).
  void SetHorizontalPointSpring(double k, double c, double h);

  /// This step's rows at the bodies' current state (what the solver will see), at rate fps
  /// [1/s] and the world's ERP; returns their number.
  int Rows(btScalar fps, btScalar erp, Row* rows) const;

  btRigidBody& part() { return m_rbA; }
  btRigidBody* base() { return to_world_ ? nullptr : &m_rbB; }

  /// Impulses [N·s, N·m·s per row] applied ahead of the solver by PlantTreeSolver as
  /// external forces, for the `rows` it computed this step; the solver's rows then only find
  /// the change (contacts), and their CFM terms account for the whole impulse. This step's
  /// getInfo2 reads `rows` (the bodies have not moved since), which must live until then (the
  /// solver's own, kept to the next step). Cleared: none.
  void SetPredicted(const btScalar* impulses, const Row* rows, int n, btScalar step_s);
  void ClearPredicted() {
    predicted_rows_ = 0;
    predicted_force_a_.setZero();
  }
  /// false: the rows are left out of Bullet's solver this step (the prediction is exact).
  void SetSolverRows(bool on) { solver_rows_ = on; }

  /// Force the joint exerted on the part in the last step [N].
  btVector3 ForceOnPart() const { return predicted_force_a_ + feedback_.m_appliedForceBodyA; }

  void getInfo1(btConstraintInfo1* info) override;
  void getInfo2(btConstraintInfo2* info) override;
  void setParam(int, btScalar, int) override {}
  btScalar getParam(int, int) const override { return 0; }

 private:
  btTransform frame_a_, frame_b_;  // joint frame in each body's centre-of-mass frame
  bool to_world_ = false;
  std::array<bool, 3> implicit_{false, false, false};
  int rows_ = 3;
  btScalar erp_ = 0;
  btScalar cfm_[3] = {0, 0, 0};
  btScalar point_erp_ = -1;         // < 0: the point is locked at the world ERP
  btScalar point_cfm_[2] = {0, 0};  // x, y
  btJointFeedback feedback_;
  btScalar predicted_[kMaxRows] = {0, 0, 0, 0, 0, 0};
  const Row* predicted_row_ = nullptr;
  int predicted_rows_ = 0;
  btVector3 predicted_force_a_{0, 0, 0};
  bool solver_rows_ = true;
};

/// An explicit rotational spring-damper about the joint frame's axes that have no implicit
/// row: soft parts (leaves, ω h ≪ 1) are sampled accurately at the physics rate, and outside
/// the solver they cost no iterations.
struct PlantSpring {
  btRigidBody* a = nullptr;  // the stem segment below (null: the world)
  btRigidBody* b = nullptr;  // the part hanging on it
  btQuaternion q_AC, q_BC;   // joint frame in each body's frame (a null: in the world)
  double k = 0, c = 0;       // [N·m/rad], [N·m·s/rad]
  std::array<bool, 3> axes{true, true, true};  // joint-frame axes the spring acts on
  const btTypedConstraint* joint = nullptr;    // the spring acts while this joint holds

  /// Applies the spring torque −k θ and the damper torque −c (ω_b − ω_a) to b, and the
  /// spring's reaction to a; θ the rotation vector from a's joint frame to b's. The damper's
  /// reaction (≤ c ω, under a mN·m) is left out: applied explicitly to a stem segment's tiny
  /// spin inertia it is unstable at 240 Hz (c h / I ≈ 4).
  void Apply() const;
};

/// Rotation vector of q (angle ≤ π).
btVector3 RotationVector(const btQuaternion& q);

}  // namespace cropsim::sim
