#include "sim/world.h"

#include <btBulletDynamicsCommon.h>

#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyFixedConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "core/error.h"
#include "sim/plant_joint.h"
#include "sim/plant_tree_solver.h"

static_assert(sizeof(btScalar) == sizeof(double),
              "cropsim needs Bullet in double precision (BT_USE_DOUBLE_PRECISION)");

namespace cropsim::sim {
namespace {

constexpr double kGravity = 9.81;
constexpr double kPlantMargin_m = 0.0005;  // thin leaves: Bullet's default 4 cm would swallow them
constexpr double kArmMargin_m = 0.002;

// What a collision object is (its user index); user index 2 is the arm frame's geometry rank
// or the plant index, user index 3 the element index within the plant.
enum Part { kNone = 0, kGround, kArm, kStem, kLeaf, kFruit, kProbe };

btVector3 Bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
Eigen::Vector3d Ei(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
btTransform Bt(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d& R = X.linear();
  btMatrix3x3 B(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
  return btTransform(B, Bt(Eigen::Vector3d(X.translation())));
}
Eigen::Isometry3d Ei(const btTransform& T) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const btMatrix3x3& B = T.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = B[r][c];
  X.translation() = Ei(T.getOrigin());
  return X;
}

/// Broadphase filter: the arm (and the probe) meets everything; arm links meet each other
/// only two geometry frames apart (as RobotModel::collision_pairs); plant parts never meet
/// each other (they are joined or interpenetrate by design), and only fruits (which can fall)
/// meet the ground: leaves hang well above it, and plane pairs cost a narrowphase each.
struct PartFilter : btOverlapFilterCallback {
  bool needBroadphaseCollision(btBroadphaseProxy* p0, btBroadphaseProxy* p1) const override {
    const auto* a = static_cast<const btCollisionObject*>(p0->m_clientObject);
    const auto* b = static_cast<const btCollisionObject*>(p1->m_clientObject);
    const int ca = a->getUserIndex(), cb = b->getUserIndex();
    if (ca == kArm && cb == kArm) return std::abs(a->getUserIndex2() - b->getUserIndex2()) >= 2;
    const bool actor_a = ca == kArm || ca == kProbe, actor_b = cb == kArm || cb == kProbe;
    if (actor_a && actor_b) return false;
    if (actor_a || actor_b) {
      const auto* actor = actor_a ? a : b;
      const int other = actor_a ? cb : ca;
      // The arm's base stands on the ground.
      return !(other == kGround && actor->getUserIndex() == kArm && actor->getUserIndex2() == 0);
    }
    if (ca == kGround || cb == kGround) {
      const int other = ca == kGround ? cb : ca;
      return other == kFruit;
    }
    return false;
  }
};

/// Rotational spring damping from a damping ratio: c = 2ζ √(k I) [N·m·s/rad].
double Damping(double ratio, double k, double inertia) {
  return 2 * ratio * std::sqrt(k * inertia);
}

}  // namespace

const char* ContactCategoryName(ContactCategory c) {
  switch (c) {
    case ContactCategory::kTargetStem:
      return "target_stem";
    case ContactCategory::kOtherStems:
      return "other_stems";
    case ContactCategory::kLeaves:
      return "leaves";
    case ContactCategory::kTargetFruit:
      return "target_fruit";
    case ContactCategory::kOtherFruits:
      return "other_fruits";
    case ContactCategory::kSelf:
      return "self";
    case ContactCategory::kGround:
      return "ground";
  }
  return "?";
}

struct World::Impl {
  const SceneSpec& scene;
  const RobotModel& robot;
  WorldOptions options;
  double dt = 1.0 / 240;

  // Smaller pools than Bullet's defaults (4096 each): a trial world has a few hundred
  // pairs, and the default pools cost ~25 ms of page faults per new world.
  static btDefaultCollisionConstructionInfo PoolSizes() {
    btDefaultCollisionConstructionInfo info;
    info.m_defaultMaxPersistentManifoldPoolSize = 1024;
    info.m_defaultMaxCollisionAlgorithmPoolSize = 1024;
    return info;
  }
  btDefaultCollisionConfiguration config{PoolSizes()};
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btMultiBodyConstraintSolver solver;
  PartFilter filter;
  std::unique_ptr<btMultiBodyDynamicsWorld> world;

  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btRigidBody>> bodies;  // every plant part, the ground, the probe
  // The static partner of joints to the world (plant bases, wire clips); not in the world.
  std::unique_ptr<btRigidBody> anchor =
      std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, nullptr));
  std::vector<std::unique_ptr<PlantJoint>> joints;  // cut ones stay here, out of the world
  std::vector<PlantSpring> springs;                 // explicit springs of soft joints
  std::unique_ptr<btDefaultMotionState> probe_state;
  btRigidBody* probe = nullptr;
  Eigen::Vector3d probe_force = Eigen::Vector3d::Zero();

  // Per plant: body indices into `bodies`.
  struct PlantBodies {
    std::vector<btRigidBody*> stem, leaves, fruits;
    std::vector<PlantJoint*> peduncles;  // null once cut
    std::vector<bool> cut;
    std::vector<PlantJoint*> joints;  // all of the plant's
  };
  std::vector<PlantBodies> plants;
  std::vector<PlantTreeSolver> tree_solvers;  // one per plant

  // The arm.
  std::unique_ptr<btMultiBody> arm;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> arm_constraints;
  std::vector<btMultiBodyJointMotor*> motors;
  std::vector<Eigen::Vector3d> com_F;  // centre of mass of each moving frame, in that frame
  std::unique_ptr<btMultiBodyFixedConstraint> grip;
  mutable RobotData data;

  FruitRef target;
  ContactSummary contacts{};
  std::optional<std::string> diverged;
  int steps = 0;

  Impl(const SceneSpec& s, const RobotModel& r, const WorldOptions& o)
      : scene(s), robot(r), options(o), data(r) {
    dt = 1.0 / options.rate_hz;
    world = std::make_unique<btMultiBodyDynamicsWorld>(&dispatcher, &broadphase, &solver, &config);
    world->setGravity(btVector3(0, 0, -kGravity));
    world->getSolverInfo().m_numIterations = options.solver_iterations;
    world->getPairCache()->setOverlapFilterCallback(&filter);
  }

  ~Impl() {
    if (grip) world->removeMultiBodyConstraint(grip.get());
    for (auto& c : arm_constraints) world->removeMultiBodyConstraint(c.get());
    for (auto& j : joints) world->removeConstraint(j.get());  // a no-op for cut ones
    for (auto& c : colliders) world->removeCollisionObject(c.get());
    if (arm) world->removeMultiBody(arm.get());
    for (auto& b : bodies) world->removeRigidBody(b.get());
    world.reset();
  }

  btRigidBody* AddBody(double mass, const Eigen::Vector3d& inertia, btCollisionShape* shape,
                       const Eigen::Isometry3d& X_W, Part part, int index2, int index3) {
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, shape, Bt(inertia));
    info.m_startWorldTransform = Bt(X_W);
    info.m_friction = 0.6;
    info.m_linearDamping = 0.05;  // air drag, keeps resting parts from creeping
    info.m_angularDamping = 0.05;
    auto body = std::make_unique<btRigidBody>(info);
    body->setUserIndex(part);
    body->setUserIndex2(index2);
    body->setUserIndex3(index3);
    body->setSleepingThresholds(options.sleep_linear_m_s, options.sleep_angular_rad_s);
    body->setFlags(0);  // no implicit gyroscopic term: negligible for plant parts, 2 % of a step
    if (!options.allow_sleeping && mass > 0) body->setActivationState(DISABLE_DEACTIVATION);
    btRigidBody* raw = body.get();
    world->addRigidBody(raw);
    bodies.push_back(std::move(body));
    return raw;
  }

  template <class Shape, class... Args>
  Shape* MakeShape(double margin, Args&&... args) {
    auto shape = std::make_unique<Shape>(std::forward<Args>(args)...);
    shape->setMargin(margin);
    Shape* raw = shape.get();
    shapes.push_back(std::move(shape));
    return raw;
  }

  /// Sprung joint at frame X_WC holding `part` on `base` (null: the world). The point is
  /// locked; the rotation is sprung about the rest pose with stiffness k [N·m/rad] and
  /// damping c [N·m·s/rad].
  ///
  /// Stiff joints (stem segments: 10 g on 10 N·m/rad ring at ~600 rad/s, far beyond what an
  /// explicit spring can sample at 240 Hz) are implicit: soft angular rows whose ERP and CFM
  /// make the solver apply the backward-Euler spring-damper impulse (PlantJoint). The
  /// sequential-impulse iteration only converges for CFM below ~1, i.e. for stiff joints;
  /// soft ones (leaves, ω h ≪ 1) get explicit spring torques, accurate there.
  PlantJoint* AddSpringJoint(btRigidBody* part, btRigidBody* base, const Eigen::Isometry3d& X_WC,
                             double k, double c, int iterations = 0) {
    const btTransform T_WC = Bt(X_WC);
    auto j = std::make_unique<PlantJoint>(*part, base, *anchor, T_WC);
    std::array<bool, 3> implicit{false, false, false};
    if (options.implicit_springs) implicit = j->SetImplicitSpring(k, c, dt);
    if (!implicit[0] || !implicit[1] || !implicit[2]) {
      PlantSpring spring;
      for (int i = 0; i < 3; ++i) spring.axes[i] = !implicit[i];
      spring.a = base;
      spring.b = part;
      spring.q_AC =
          base ? base->getOrientation().inverse() * T_WC.getRotation() : T_WC.getRotation();
      spring.q_BC = part->getOrientation().inverse() * T_WC.getRotation();
      spring.k = k;
      spring.c = c;
      spring.joint = j.get();
      springs.push_back(spring);
    }
    if (iterations > 0) j->setOverrideNumSolverIterations(iterations);
    PlantJoint* raw = j.get();
    world->addConstraint(raw, true);
    joints.push_back(std::move(j));
    return raw;
  }

  void BuildPlant(int p) {
    const PlantSpec& plant = scene.plants[p];
    PlantBodies pb;
    const size_t first_joint = joints.size();
    const int n_seg = static_cast<int>(plant.stem.size());
    // Mass hanging on each segment, for the stem joints' damping.
    std::vector<double> carried(n_seg, 0.0);
    for (const auto& l : plant.leaves) carried[l.segment] += l.mass_kg;
    for (const auto& f : plant.fruits) carried[f.segment] += f.mass_kg;
    for (int i = 0; i < n_seg; ++i) {
      const StemSegment& s = plant.stem[i];
      const Eigen::Vector3d axis = s.p_W_top - s.p_W_bottom;
      const double len = axis.norm();
      Eigen::Isometry3d X_W = Eigen::Isometry3d::Identity();
      X_W.translation() = 0.5 * (s.p_W_bottom + s.p_W_top);
      X_W.linear() =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
      auto* shape =
          MakeShape<btCylinderShapeZ>(kPlantMargin_m, btVector3(s.radius_m, s.radius_m, 0.5 * len));
      const double m = s.mass_kg;
      const double ixx = m * (3 * s.radius_m * s.radius_m + len * len) / 12;
      btRigidBody* body = AddBody(
          m,
          options.stem_inertia_scale * Eigen::Vector3d(ixx, ixx, 0.5 * m * s.radius_m * s.radius_m),
          shape, X_W, kStem, p, i);
      const double inertia = (m + carried[i]) * len * len;
      Eigen::Isometry3d X_WJ = Eigen::Isometry3d::Identity();
      X_WJ.translation() = s.p_W_bottom;
      AddSpringJoint(body, i == 0 ? nullptr : pb.stem.back(), X_WJ, plant.stem_stiffness_Nm_per_rad,
                     Damping(plant.stem_damping_ratio, plant.stem_stiffness_Nm_per_rad, inertia),
                     options.plant_solver_iterations);
      pb.stem.push_back(body);
    }
    // Clips to the support wire: the plant hangs from them (a point lock each).
    for (double z : plant.wire_pin_z_m) {
      int i = 0;
      while (i + 1 < n_seg && plant.stem[i].p_W_top.z() < z) ++i;
      btTransform T_WP = btTransform::getIdentity();
      T_WP.setOrigin(Bt(scene.StemAxisAt(p, z)));
      auto pin = std::make_unique<PlantJoint>(*pb.stem[i], nullptr, *anchor, T_WP);
      pin->setOverrideNumSolverIterations(options.plant_solver_iterations);
      world->addConstraint(pin.get(), true);
      joints.push_back(std::move(pin));
    }
    for (int l = 0; l < static_cast<int>(plant.leaves.size()); ++l)
      pb.leaves.push_back(BuildLeaf(p, l, pb));
    for (int f = 0; f < static_cast<int>(plant.fruits.size()); ++f) BuildFruit(p, f, &pb);
    for (size_t j = first_joint; j < joints.size(); ++j) pb.joints.push_back(joints[j].get());
    std::vector<btRigidBody*> parts = pb.stem;
    parts.insert(parts.end(), pb.leaves.begin(), pb.leaves.end());
    parts.insert(parts.end(), pb.fruits.begin(), pb.fruits.end());
    tree_solvers.emplace_back(parts, pb.joints);
    plants.push_back(std::move(pb));
  }

  btRigidBody* BuildLeaf(int p, int l, const PlantBodies& pb) {
    const LeafSpec& leaf = scene.plants[p].leaves[l];
    const Eigen::Isometry3d X_WH = LeafRestFrame(leaf);  // hinge frame, x along the petiole
    const double s_com = leaf.petiole_length_m + 0.5 * leaf.blade_length_m;
    auto* compound = MakeShape<btCompoundShape>(kPlantMargin_m);
    auto* petiole = MakeShape<btCylinderShapeX>(
        kPlantMargin_m,
        btVector3(0.5 * leaf.petiole_length_m, leaf.petiole_radius_m, leaf.petiole_radius_m));
    auto* blade = MakeShape<btBoxShape>(
        kPlantMargin_m, btVector3(0.5 * leaf.blade_length_m, 0.5 * leaf.blade_width_m,
                                  0.5 * leaf.blade_thickness_m));
    btTransform t;
    t.setIdentity();
    t.setOrigin(btVector3(0.5 * leaf.petiole_length_m - s_com, 0, 0));
    compound->addChildShape(t, petiole);
    t.setOrigin(btVector3(0, 0, 0));
    compound->addChildShape(t, blade);
    Eigen::Isometry3d X_WL = X_WH;
    X_WL.translation() += s_com * X_WH.linear().col(0);
    const double m = leaf.mass_kg, L = leaf.blade_length_m, w = leaf.blade_width_m,
                 th = leaf.blade_thickness_m;
    const Eigen::Vector3d inertia(m * (w * w + th * th) / 12, m * (L * L + th * th) / 12,
                                  m * (L * L + w * w) / 12);
    btRigidBody* body = AddBody(m, inertia, compound, X_WL, kLeaf, p, l);
    const double k = leaf.stiffness_Nm_per_rad;
    AddSpringJoint(body, pb.stem[leaf.segment], X_WH, k,
                   Damping(leaf.damping_ratio, k, inertia.y() + m * s_com * s_com),
                   options.leaf_solver_iterations);
    return body;
  }

  void BuildFruit(int p, int f, PlantBodies* pb) {
    const FruitSpec& fruit = scene.plants[p].fruits[f];
    auto* compound = MakeShape<btCompoundShape>(kPlantMargin_m);
    const btVector3 origin(0, 0, 0);
    const btScalar unit_radius = 1.0;
    auto* body_shape = MakeShape<btMultiSphereShape>(kPlantMargin_m, &origin, &unit_radius, 1);
    const double a = 0.5 * fruit.diameter_m, c = 0.5 * fruit.length_m;
    body_shape->setLocalScaling(btVector3(a, a, c));
    btTransform t;
    t.setIdentity();
    compound->addChildShape(t, body_shape);
    const Eigen::Vector3d top(0, 0, c);
    const Eigen::Vector3d attach = fruit.p_W_attach - fruit.p_W_center;
    const Eigen::Vector3d ped = attach - top;
    if (ped.norm() > 1e-4) {
      auto* peduncle = MakeShape<btCylinderShapeZ>(
          kPlantMargin_m, btVector3(0.5 * fruit.peduncle_diameter_m,
                                    0.5 * fruit.peduncle_diameter_m, 0.5 * ped.norm()));
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      X.translation() = top + 0.5 * ped;
      X.linear() =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ped).toRotationMatrix();
      compound->addChildShape(Bt(X), peduncle);
    }
    const double m = fruit.mass_kg;
    const Eigen::Vector3d inertia(m * (a * a + c * c) / 5, m * (a * a + c * c) / 5,
                                  2 * m * a * a / 5);
    Eigen::Isometry3d X_WF = Eigen::Isometry3d::Identity();
    X_WF.translation() = fruit.p_W_center;
    btRigidBody* body = AddBody(m, inertia, compound, X_WF, kFruit, p, f);
    Eigen::Isometry3d X_WA = Eigen::Isometry3d::Identity();
    X_WA.translation() = fruit.p_W_attach;
    const double k = fruit.stiffness_Nm_per_rad;
    auto* joint =
        AddSpringJoint(body, pb->stem[fruit.segment], X_WA, k,
                       Damping(fruit.damping_ratio, k, inertia.x() + m * attach.squaredNorm()),
                       options.plant_solver_iterations);
    pb->fruits.push_back(body);
    pb->peduncles.push_back(joint);
    pb->cut.push_back(false);
  }

  void BuildArm(const Eigen::VectorXd& q0) {
    const int n = robot.dof();
    // Mass, centre of mass and inertia of every moving frame (links fixed to it lumped).
    std::vector<double> mass(n + 1, 0.0);
    com_F.assign(n + 1, Eigen::Vector3d::Zero());
    std::vector<Eigen::Matrix3d> inertia(n + 1, Eigen::Matrix3d::Zero());
    for (const auto& l : robot.links) {
      mass[l.frame] += l.mass_kg;
      com_F[l.frame] += l.mass_kg * (l.X_FL * l.X_LI).translation();
    }
    for (int k = 0; k <= n; ++k)
      if (mass[k] > 0) com_F[k] /= mass[k];
    for (const auto& l : robot.links) {
      const Eigen::Isometry3d X_FI = l.X_FL * l.X_LI;
      const Eigen::Vector3d d = X_FI.translation() - com_F[l.frame];
      inertia[l.frame] +=
          X_FI.linear() * l.inertia_I * X_FI.linear().transpose() +
          l.mass_kg * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
    }
    // Bullet wants a diagonal inertia in the link frame; the off-diagonal terms of the lumped
    // links are small for this arm and are dropped. Massless frames get a token mass.
    auto diag = [&](int k) {
      Eigen::Vector3d I = inertia[k].diagonal();
      if (mass[k] <= 0) {
        mass[k] = 0.01;
        I = Eigen::Vector3d::Constant(1e-5);
      }
      return Bt(I.cwiseMax(1e-6));
    };
    const btVector3 base_inertia = diag(0);
    arm = std::make_unique<btMultiBody>(n, mass[0], base_inertia, true, false);
    Eigen::Isometry3d X_WB0 = scene.X_WB;
    X_WB0.translation() += scene.X_WB.linear() * com_F[0];
    arm->setBaseWorldTransform(Bt(X_WB0));
    for (int i = 0; i < n; ++i) {
      const JointModel& j = robot.joints[i];
      const btVector3 I = diag(i + 1);
      const Eigen::Quaterniond q_JP(j.X_PJ.linear().transpose());
      const btQuaternion rot_parent_to_this(q_JP.x(), q_JP.y(), q_JP.z(), q_JP.w());
      const btVector3 parent_com_to_pivot = Bt(Eigen::Vector3d(j.X_PJ.translation() - com_F[i]));
      const btVector3 pivot_to_com = Bt(com_F[i + 1]);
      if (j.type == JointType::kPrismatic) {
        arm->setupPrismatic(i, mass[i + 1], I, i - 1, rot_parent_to_this, Bt(j.axis_J),
                            parent_com_to_pivot, pivot_to_com, true);
      } else {
        arm->setupRevolute(i, mass[i + 1], I, i - 1, rot_parent_to_this, Bt(j.axis_J),
                           parent_com_to_pivot, pivot_to_com, true);
      }
    }
    arm->finalizeMultiDof();
    arm->setHasSelfCollision(true);
    arm->setLinearDamping(0);
    arm->setAngularDamping(0);
    arm->setUseGyroTerm(true);
    for (int i = 0; i < n; ++i) arm->setJointPos(i, q0[i]);
    world->addMultiBody(arm.get());
    btAlignedObjectArray<btQuaternion> scratch_q;
    btAlignedObjectArray<btVector3> scratch_m;
    arm->forwardKinematics(scratch_q, scratch_m);

    // Colliders: one compound per moving frame with shapes, its rank among such frames.
    std::set<int> geometry_frames;
    for (const auto& l : robot.links)
      if (!l.shapes.empty()) geometry_frames.insert(l.frame);
    int rank = 0;
    for (int frame : geometry_frames) {
      auto* compound = MakeShape<btCompoundShape>(kArmMargin_m);
      for (const auto& l : robot.links) {
        if (l.frame != frame) continue;
        for (const auto& s : l.shapes) {
          btCollisionShape* shape = nullptr;
          if (s.type == "box") {
            shape = MakeShape<btBoxShape>(kArmMargin_m, Bt(Eigen::Vector3d(0.5 * s.size)));
          } else if (s.type == "cylinder") {
            shape = MakeShape<btCylinderShapeZ>(
                kArmMargin_m, btVector3(s.size.x(), s.size.x(), 0.5 * s.size.z()));
          } else if (s.type == "sphere") {
            shape = MakeShape<btSphereShape>(kArmMargin_m, s.size.x());
          } else if (s.type == "capsule") {
            shape = MakeShape<btCapsuleShapeZ>(kArmMargin_m, s.size.x(), s.size.z());
          } else {
            continue;
          }
          Eigen::Isometry3d X_CS = l.X_FL * s.X_LS;  // in the link's centre-of-mass frame C
          X_CS.translation() -= com_F[frame];
          compound->addChildShape(Bt(X_CS), shape);
        }
      }
      auto col = std::make_unique<btMultiBodyLinkCollider>(arm.get(), frame - 1);
      col->setCollisionShape(compound);
      col->setUserIndex(kArm);
      col->setUserIndex2(rank++);
      col->setUserIndex3(frame);
      col->setFriction(0.5);
      const btTransform T = frame == 0 ? arm->getBaseWorldTransform()
                                       : arm->getLink(frame - 1).m_cachedWorldTransform;
      col->setWorldTransform(T);
      if (frame == 0) {
        arm->setBaseCollider(col.get());
        col->setCollisionFlags(col->getCollisionFlags() | btCollisionObject::CF_STATIC_OBJECT);
      } else {
        arm->getLink(frame - 1).m_collider = col.get();
      }
      world->addCollisionObject(col.get(), btBroadphaseProxy::DefaultFilter,
                                btBroadphaseProxy::AllFilter);
      colliders.push_back(std::move(col));
    }
    arm->updateCollisionObjectWorldTransforms(scratch_q, scratch_m);

    for (int i = 0; i < n; ++i) {
      const JointModel& j = robot.joints[i];
      const double effort = j.effort_max > 0 ? j.effort_max : 100.0;
      auto motor = std::make_unique<btMultiBodyJointMotor>(arm.get(), i, 0.0, effort * dt);
      motor->setPositionTarget(q0[i], options.motor_kp);
      motor->setVelocityTarget(0.0, 1.0);
      motors.push_back(motor.get());
      world->addMultiBodyConstraint(motor.get());
      arm_constraints.push_back(std::move(motor));
      if (j.type != JointType::kContinuous) {
        auto limit =
            std::make_unique<btMultiBodyJointLimitConstraint>(arm.get(), i, j.lower, j.upper);
        world->addMultiBodyConstraint(limit.get());
        arm_constraints.push_back(std::move(limit));
      }
    }
  }

  static Eigen::Isometry3d LeafRestFrame(const LeafSpec& leaf) {
    const Eigen::Vector3d u(std::cos(leaf.azimuth_rad), std::sin(leaf.azimuth_rad), 0);
    const Eigen::Vector3d x = std::cos(leaf.pitch_down_rad) * u -
                              std::sin(leaf.pitch_down_rad) * Eigen::Vector3d::UnitZ();
    const Eigen::Vector3d y(-u.y(), u.x(), 0);
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.linear().col(0) = x;
    X.linear().col(1) = y;
    X.linear().col(2) = x.cross(y);
    X.translation() = leaf.p_W_attach;
    return X;
  }

  int Category(const btCollisionObject* other, const btCollisionObject* self_arm) const {
    switch (other->getUserIndex()) {
      case kArm:
        return self_arm ? static_cast<int>(ContactCategory::kSelf) : -1;
      case kGround:
        return static_cast<int>(ContactCategory::kGround);
      case kLeaf:
        return static_cast<int>(ContactCategory::kLeaves);
      case kStem:
        return static_cast<int>(other->getUserIndex2() == target.plant
                                    ? ContactCategory::kTargetStem
                                    : ContactCategory::kOtherStems);
      case kFruit:
        return static_cast<int>(other->getUserIndex2() == target.plant &&
                                        other->getUserIndex3() == target.fruit
                                    ? ContactCategory::kTargetFruit
                                    : ContactCategory::kOtherFruits);
      default:
        return -1;
    }
  }

  void RecordContacts() {
    std::array<double, kContactCategoryCount> impulse{}, strongest{};
    std::array<int, kContactCategoryCount> strongest_frame{};
    probe_force.setZero();
    const int n = dispatcher.getNumManifolds();
    for (int i = 0; i < n; ++i) {
      const btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
      const btCollisionObject* a = m->getBody0();
      const btCollisionObject* b = m->getBody1();
      double sum = 0;
      btVector3 normal_sum(0, 0, 0);  // impulse on b along the normal (from b towards a)
      for (int k = 0; k < m->getNumContacts(); ++k) {
        const btManifoldPoint& pt = m->getContactPoint(k);
        sum += pt.getAppliedImpulse();
        normal_sum += pt.m_normalWorldOnB * pt.getAppliedImpulse();
      }
      if (sum <= 0) continue;
      if (a->getUserIndex() == kProbe) probe_force += Ei(normal_sum) / dt;
      if (b->getUserIndex() == kProbe) probe_force -= Ei(normal_sum) / dt;
      int cat = -1;
      const btCollisionObject* arm_part = nullptr;
      if (a->getUserIndex() == kArm) {
        cat = Category(b, a);
        arm_part = a;
      } else if (b->getUserIndex() == kArm) {
        cat = Category(a, b);
        arm_part = b;
      }
      if (cat < 0) continue;
      impulse[cat] += sum;
      if (sum > strongest[cat]) {
        strongest[cat] = sum;
        strongest_frame[cat] = arm_part->getUserIndex3();
      }
    }
    const int gap_steps = std::max(1, static_cast<int>(std::lround(kContactEpisodeGap_s / dt)));
    for (int c = 0; c < kContactCategoryCount; ++c) {
      ContactStats& s = contacts[c];
      if (impulse[c] <= 0) {
        ++s.steps_since_contact;
        continue;
      }
      if (s.episodes == 0 || s.steps_since_contact > gap_steps) {
        ++s.episodes;
        s.episode_impulse_Ns = 0;
      }
      s.steps_since_contact = 0;
      ++s.steps;
      s.impulse_Ns += impulse[c];
      s.episode_impulse_Ns += impulse[c];
      s.peak_episode_impulse_Ns = std::max(s.peak_episode_impulse_Ns, s.episode_impulse_Ns);
      if (impulse[c] / dt > s.peak_force_N) {
        s.peak_force_N = impulse[c] / dt;
        s.peak_frame = strongest_frame[c];
      }
    }
  }

  /// Joint impulses of every awake plant solved exactly ahead of Bullet's step. A plant with
  /// a part in the broadphase's overlapping pairs with the arm or the probe (within about
  /// 4 cm: Bullet pads each box by its 2 cm contact threshold), or touching the ground, keeps
  /// its rows in Bullet's solver for the contacts' share; the others are done. The pairs are
  /// the last step's: a part would have to close 4 cm in one step (10 m/s) to be touched
  /// unseen.
  void PredictPlantJoints() {
    std::vector<char> engaged(plants.size(), 0);
    auto plant_of = [](const btCollisionObject* o) {
      const int part = o->getUserIndex();
      return part == kStem || part == kLeaf || part == kFruit ? o->getUserIndex2() : -1;
    };
    auto actor = [](const btCollisionObject* o) {
      return o->getUserIndex() == kArm || o->getUserIndex() == kProbe;
    };
    const btBroadphasePairArray& pairs = world->getPairCache()->getOverlappingPairArray();
    for (int i = 0; i < pairs.size(); ++i) {
      const auto* a = static_cast<const btCollisionObject*>(pairs[i].m_pProxy0->m_clientObject);
      const auto* b = static_cast<const btCollisionObject*>(pairs[i].m_pProxy1->m_clientObject);
      if (actor(a) && plant_of(b) >= 0) engaged[plant_of(b)] = 1;
      if (actor(b) && plant_of(a) >= 0) engaged[plant_of(a)] = 1;
    }
    for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {  // the ground's box is endless
      const btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
      if (m->getNumContacts() == 0) continue;
      for (const btCollisionObject* o : {m->getBody0(), m->getBody1()})
        if (plant_of(o) >= 0) engaged[plant_of(o)] = 1;
    }
    const btScalar erp = world->getSolverInfo().m_erp;
    for (size_t p = 0; p < plants.size(); ++p) {
      const bool predicted = tree_solvers[p].Predict(dt, erp);
      for (PlantJoint* j : plants[p].joints) j->SetSolverRows(!predicted || engaged[p]);
    }
  }

  /// A peduncle pulled harder than its break force lets go. (Bullet's breaking threshold
  /// would compare each row's impulse, spring rows included, and clamp it there.)
  void BreakOverloadedPeduncles() {
    for (int p = 0; p < static_cast<int>(plants.size()); ++p) {
      PlantBodies& pb = plants[p];
      for (size_t f = 0; f < pb.peduncles.size(); ++f) {
        PlantJoint* j = pb.peduncles[f];
        if (j && j->isEnabled() &&
            j->ForceOnPart().length() >= scene.plants[p].fruits[f].break_force_N)
          j->setEnabled(false);
      }
    }
  }

  void CheckDivergence() {
    double kinetic = 0;
    for (const auto& b : bodies) {
      if (b->getInvMass() == 0) continue;
      const btVector3 p = b->getWorldTransform().getOrigin();
      const btVector3 v = b->getLinearVelocity(), w = b->getAngularVelocity();
      const double speed = v.length();
      if (!std::isfinite(p.x() + p.y() + p.z()) || !std::isfinite(speed) ||
          !std::isfinite(w.length())) {
        diverged = "NaN in the state of a " + std::string(PartName(b->getUserIndex())) + " body";
        return;
      }
      if (speed > options.max_speed_m_s) {
        std::ostringstream out;
        out << "a " << PartName(b->getUserIndex()) << " body moves at " << speed << " m/s (limit "
            << options.max_speed_m_s << " m/s)";
        diverged = out.str();
        return;
      }
      kinetic += 0.5 * v.length2() / b->getInvMass();
    }
    if (kinetic > options.max_kinetic_energy_J) {
      std::ostringstream out;
      out << "plant kinetic energy " << kinetic << " J exceeds " << options.max_kinetic_energy_J
          << " J";
      diverged = out.str();
      return;
    }
    if (arm) {
      for (int i = 0; i < arm->getNumLinks(); ++i) {
        if (!std::isfinite(arm->getJointPos(i)) || !std::isfinite(arm->getJointVel(i))) {
          diverged = "NaN in arm joint " + robot.joints[i].name;
          return;
        }
      }
    }
  }

  static const char* PartName(int part) {
    switch (part) {
      case kStem:
        return "stem";
      case kLeaf:
        return "leaf";
      case kFruit:
        return "fruit";
      default:
        return "world";
    }
  }
};

World::World(const SceneSpec& scene, const RobotModel& robot, const Eigen::VectorXd& q0,
             const WorldOptions& options)
    : impl_(std::make_unique<Impl>(scene, robot, options)) {
  if (options.with_arm && q0.size() != robot.dof()) {
    std::ostringstream out;
    out << "start configuration has " << q0.size() << " values; robot '" << robot.name << "' has "
        << robot.dof() << " joints";
    throw InputError(out.str());
  }
  auto* ground_shape =
      impl_->MakeShape<btStaticPlaneShape>(0.0, btVector3(0, 0, 1), scene.ground_z_m);
  impl_->AddBody(0, Eigen::Vector3d::Zero(), ground_shape, Eigen::Isometry3d::Identity(), kGround,
                 0, 0);
  for (int p = 0; p < static_cast<int>(scene.plants.size()); ++p) impl_->BuildPlant(p);
  if (options.with_arm) impl_->BuildArm(q0);
}

World::~World() = default;

void World::SetTarget(const FruitRef& target) { impl_->target = target; }

void World::SetJointTargets(const Eigen::VectorXd& q_d, const Eigen::VectorXd& qdot_d) {
  for (size_t i = 0; i < impl_->motors.size(); ++i) {
    impl_->motors[i]->setPositionTarget(q_d[i], impl_->options.motor_kp);
    impl_->motors[i]->setVelocityTarget(qdot_d[i], 1.0);
  }
}

bool World::Step() {
  if (impl_->diverged) return false;
  for (const auto& s : impl_->springs) s.Apply();
  if (impl_->options.exact_plant_joints) impl_->PredictPlantJoints();
  impl_->world->stepSimulation(impl_->dt, 0, impl_->dt);
  impl_->BreakOverloadedPeduncles();
  ++impl_->steps;
  impl_->RecordContacts();
  impl_->CheckDivergence();
  return !impl_->diverged;
}

double World::MaxStemFruitSpeed() const {
  double v = 0;
  for (const auto& pb : impl_->plants)
    for (const auto* list : {&pb.stem, &pb.fruits})
      for (const btRigidBody* b : *list)
        v = std::max(v, static_cast<double>(b->getLinearVelocity().length()));
  return v;
}

double World::time_s() const { return impl_->steps * impl_->dt; }
double World::dt_s() const { return impl_->dt; }
int World::steps() const { return impl_->steps; }
const std::optional<std::string>& World::diverged() const { return impl_->diverged; }

Eigen::VectorXd World::JointPositions() const {
  Eigen::VectorXd q(impl_->robot.dof());
  for (int i = 0; i < q.size(); ++i) q[i] = impl_->arm ? impl_->arm->getJointPos(i) : 0.0;
  return q;
}

Eigen::VectorXd World::JointVelocities() const {
  Eigen::VectorXd v(impl_->robot.dof());
  for (int i = 0; i < v.size(); ++i) v[i] = impl_->arm ? impl_->arm->getJointVel(i) : 0.0;
  return v;
}

Eigen::Isometry3d World::TcpPose() const { return TcpPoseAt(JointPositions()); }

Eigen::Isometry3d World::TcpPoseAt(const Eigen::VectorXd& q) const {
  ForwardKinematics(impl_->robot, q, &impl_->data);
  return impl_->scene.X_WB * impl_->data.X_BT;
}

Eigen::Isometry3d World::FruitPose(const FruitRef& f) const {
  return Ei(impl_->plants[f.plant].fruits[f.fruit]->getWorldTransform());
}

double World::FruitDiameter(const FruitRef& f) const { return impl_->scene.fruit(f).diameter_m; }

Eigen::Isometry3d World::LeafPose(int plant, int leaf) const {
  const LeafSpec& spec = impl_->scene.plants[plant].leaves[leaf];
  Eigen::Isometry3d X_WL = Ei(impl_->plants[plant].leaves[leaf]->getWorldTransform());
  X_WL.translation() -= (spec.petiole_length_m + 0.5 * spec.blade_length_m) * X_WL.linear().col(0);
  return X_WL;
}

Eigen::Isometry3d World::StemSegmentPose(int plant, int segment) const {
  return Ei(impl_->plants[plant].stem[segment]->getWorldTransform());
}

Eigen::Vector3d World::StemAxisAt(int plant, double z) const {
  const auto& spec = impl_->scene.plants[plant].stem;
  Eigen::Vector3d best = Eigen::Vector3d::Zero();
  double best_dz = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < spec.size(); ++i) {
    const Eigen::Isometry3d X = StemSegmentPose(plant, static_cast<int>(i));
    const double half = 0.5 * (spec[i].p_W_top - spec[i].p_W_bottom).norm();
    const Eigen::Vector3d a = X * Eigen::Vector3d(0, 0, -half), b = X * Eigen::Vector3d(0, 0, half);
    if (z >= a.z() && z <= b.z() && b.z() > a.z())
      return a + (z - a.z()) / (b.z() - a.z()) * (b - a);
    const double dz = std::min(std::abs(z - a.z()), std::abs(z - b.z()));
    if (dz < best_dz) {
      best_dz = dz;
      best = std::abs(z - a.z()) < std::abs(z - b.z()) ? a : b;
    }
  }
  return best;
}

bool World::PeduncleIntact(const FruitRef& f) const {
  const auto* j = impl_->plants[f.plant].peduncles[f.fruit];
  return j && j->isEnabled();
}

void World::CutPeduncle(const FruitRef& f) {
  auto& pb = impl_->plants[f.plant];
  if (pb.peduncles[f.fruit]) {
    impl_->world->removeConstraint(pb.peduncles[f.fruit]);
    pb.peduncles[f.fruit]->setEnabled(false);  // stops its spring
    pb.peduncles[f.fruit] = nullptr;
  }
  pb.cut[f.fruit] = true;
}

void World::Grasp(const FruitRef& f) {
  CROPSIM_CHECK(impl_->arm && !impl_->grip, "Grasp needs an arm and an open gripper");
  btRigidBody* fruit = impl_->plants[f.plant].fruits[f.fruit];
  const int link = impl_->robot.dof() - 1;
  const btTransform T_WA = impl_->arm->getLink(link).m_cachedWorldTransform;
  const btTransform T_WF = fruit->getWorldTransform();
  const btTransform T_AF = T_WA.inverse() * T_WF;
  impl_->grip = std::make_unique<btMultiBodyFixedConstraint>(
      impl_->arm.get(), link, fruit, T_AF.getOrigin(), btVector3(0, 0, 0), T_AF.getBasis(),
      btMatrix3x3::getIdentity());
  impl_->grip->setMaxAppliedImpulse(impl_->options.grip_force_N * impl_->dt);
  fruit->activate(true);
  impl_->world->addMultiBodyConstraint(impl_->grip.get());
}

bool World::Holding() const { return impl_->grip != nullptr; }

const ContactSummary& World::contacts() const { return impl_->contacts; }
void World::ResetContacts() { impl_->contacts = {}; }

int World::FruitsKnockedOff() const {
  int n = 0;
  for (const auto& pb : impl_->plants)
    for (size_t f = 0; f < pb.peduncles.size(); ++f)
      n += !pb.cut[f] && pb.peduncles[f] && !pb.peduncles[f]->isEnabled();
  return n;
}

void World::SetProbe(const Eigen::Vector3d& p_W, double radius_m) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = p_W;
  if (!impl_->probe) {
    auto* shape = impl_->MakeShape<btSphereShape>(kPlantMargin_m, radius_m);
    impl_->probe_state = std::make_unique<btDefaultMotionState>(Bt(X));
    btRigidBody::btRigidBodyConstructionInfo info(0, impl_->probe_state.get(), shape);
    auto body = std::make_unique<btRigidBody>(info);
    body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    body->setActivationState(DISABLE_DEACTIVATION);
    body->setUserIndex(kProbe);
    impl_->probe = body.get();
    impl_->world->addRigidBody(body.get());
    impl_->bodies.push_back(std::move(body));
  }
  impl_->probe_state->setWorldTransform(Bt(X));
}

Eigen::Vector3d World::ProbeForce() const { return impl_->probe_force; }

int World::body_count() const { return static_cast<int>(impl_->bodies.size()); }
int World::constraint_count() const { return impl_->world->getNumConstraints(); }
int World::awake_body_count() const {
  int n = 0;
  for (const auto& b : impl_->bodies) n += b->getInvMass() > 0 && b->isActive();
  return n;
}

}  // namespace cropsim::sim
