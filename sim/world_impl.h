#pragma once
// The include wall (docs/architecture.md): only the module's own sources define
// CROPSIM_BUILDING_SIM.
#ifndef CROPSIM_BUILDING_SIM
#error "sim/world_impl.h is private to sim/ (Bullet-typed): use sim/world.h"
#endif
/// World::Impl: the Bullet state of one world, shared by the files that build and run it
/// (world.cpp: construction and stepping; world_plants.cpp, world_arm.cpp, world_contacts.cpp,
/// world_render.cpp). Private to sim/: Bullet types stay out of the public headers.
#include <btBulletDynamicsCommon.h>

#include <BulletCollision/CollisionDispatch/btCompoundCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btCompoundCompoundCollisionAlgorithm.h>
#include <BulletDynamics/Featherstone/btMultiBody.h>
#include <BulletDynamics/Featherstone/btMultiBodyConstraintSolver.h>
#include <BulletDynamics/Featherstone/btMultiBodyDynamicsWorld.h>
#include <BulletDynamics/Featherstone/btMultiBodyFixedConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyGearConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointLimitConstraint.h>
#include <BulletDynamics/Featherstone/btMultiBodyJointMotor.h>
#include <BulletDynamics/Featherstone/btMultiBodyLinkCollider.h>
#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include "sim/plant_collision.h"
#include "sim/plant_joint.h"
#include "sim/plant_tree_solver.h"
#include "sim/world.h"

static_assert(sizeof(btScalar) == sizeof(double),
              "cropsim needs Bullet in double precision (BT_USE_DOUBLE_PRECISION)");

namespace cropsim::sim {
namespace world_detail {

constexpr double kGravity = 9.81;
constexpr double kPlantMargin_m = 0.0005;  // thin leaves: Bullet's default 4 cm would swallow them
constexpr double kArmMargin_m = 0.002;
// Padding of a plant part's broadphase box (PlantDynamicsWorld::updateAabbs).
constexpr double kPlantAabbPad_m = 0.005;
constexpr double kArmFriction = 0.5;    // Bullet multiplies it with a plant part's (0.6): 0.3
constexpr double kJawMass_kg = 0.05;    // each jaw link (the gripper's mass stays on its frame)
constexpr double kJawSpeed_m_s = 0.15;  // closing speed of each jaw
// The coupling of the two jaws: stiff against the grip force (60 N default) and the fruit's
// weight, with a position term so that the solver's drift does not accumulate (0.2 left
// 2 mm between the strokes under a 10 N side load, 0.8 leaves 0.7 mm).
constexpr double kJawCouplingForce_N = 2000.0;
constexpr double kJawCouplingErp = 0.8;
// Torsional friction of a finger pad on a fruit (Bullet multiplies the two bodies' spinning
// friction: 0.05 × 0.06 = 0.003 m, the (2/3) μ r of a pad of radius 15 mm at μ 0.3). Without
// it a pinch between two pads is a free hinge and the fruit swings about the jaw axis.
constexpr double kJawSpinningFriction = 0.05;
constexpr double kFruitSpinningFriction = 0.06;

// What a collision object is (its user index); user index 2 is the arm frame's geometry rank
// or the plant index, user index 3 the element index within the plant.
enum Part { kNone = 0, kGround, kArm, kStem, kLeaf, kFruit, kProbe };

inline btVector3 Bt(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }
inline Eigen::Vector3d Ei(const btVector3& v) { return {v.x(), v.y(), v.z()}; }
inline btTransform Bt(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d& R = X.linear();
  btMatrix3x3 B(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2));
  return btTransform(B, Bt(Eigen::Vector3d(X.translation())));
}
inline Eigen::Isometry3d Ei(const btTransform& T) {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  const btMatrix3x3& B = T.getBasis();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) X.linear()(r, c) = B[r][c];
  X.translation() = Ei(T.getOrigin());
  return X;
}

/// Broadphase filter: the arm (and the probe) meets everything; arm links meet each other
/// only two geometry frames apart (as RobotModel::collision_pairs). Plants touch: fruits meet
/// stems (their own included), other fruits, leaves and the ground (the support wire runs
/// inside the stem's cylinder from the clips up to the head, so a fruit meets it as the
/// stem). Leaves with leaves or stems, and stems with stems, stay off for speed: a blade is
/// light and sprung, so those contacts would cost narrowphase pairs at every node without
/// changing where a fruit or a stem is. Leaves hang well above the ground, and plane pairs
/// cost a narrowphase each.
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
    if (ca == kGround || cb == kGround) return ca == kFruit || cb == kFruit;
    return plant_contacts && (ca == kFruit || cb == kFruit);
  }
  bool plant_contacts = true;
};

/// A stem segment, leaf or fruit (cut or not).
inline bool IsPlantPart(const btCollisionObject& o) {
  const int part = o.getUserIndex();
  return part == kStem || part == kLeaf || part == kFruit;
}

/// The plant a collision object is a part of, or −1 (ground, arm, probe).
inline int PlantOf(const btCollisionObject* o) { return IsPlantPart(*o) ? o->getUserIndex2() : -1; }

/// Tags on collision shapes (btCollisionShape user index) for the per-child filter.
enum ShapeTag { kShapePeduncle = 1, kShapeActor = 2 };

/// Per-child filter of compound shapes (Bullet's gCompoundChildShapePairCallback and its
/// compound-compound twin): the peduncle, child 1 of its fruit's compound, meets only the
/// arm and the probe. It runs from the fruit's top to the node on its stem, so against plant
/// parts it would fight the joint it stands for; the fruit's body (child 0) meets its stem.
inline bool ChildShapesMayCollide(const btCollisionShape* s0, const btCollisionShape* s1) {
  const int t0 = s0->getUserIndex(), t1 = s1->getUserIndex();
  if (t0 == kShapePeduncle) return t1 == kShapeActor;
  if (t1 == kShapePeduncle) return t0 == kShapeActor;
  return true;
}

/// Islands from contacts, not from bounding boxes. Bullet's island manager unites every
/// overlapping broadphase pair, so in a row of plants a fruit's box overlapping a neighbour's
/// leaf, or the arm's boxes near a plant, tie every plant into one island that never sleeps
/// while any part of any plant moves. Here two bodies share an island only while their
/// manifold has contact points: a resting plant sleeps on its own, and wakes in the step
/// something touches it (the narrowphase runs for every pair with one awake body, so the
/// touch is found in that step and the woken island is solved with it).
struct ContactIslandManager : btSimulationIslandManager {
  void updateActivationState(btCollisionWorld* world, btDispatcher* dispatcher) override {
    int index = 0;  // as btSimulationIslandManager: tags for the movable objects
    btCollisionObjectArray& objects = world->getCollisionObjectArray();
    for (int i = 0; i < objects.size(); ++i) {
      btCollisionObject* o = objects[i];
      if (!o->isStaticOrKinematicObject()) o->setIslandTag(index++);
      o->setCompanionId(-1);
      o->setHitFraction(1);
    }
    initUnionFind(index);
    for (int i = 0; i < dispatcher->getNumManifolds(); ++i) {
      const btPersistentManifold* m = dispatcher->getManifoldByIndexInternal(i);
      if (m->getNumContacts() == 0) continue;
      const btCollisionObject* a = m->getBody0();
      const btCollisionObject* b = m->getBody1();
      if (a->mergesSimulationIslands() && b->mergesSimulationIslands())
        getUnionFind().unite(a->getIslandTag(), b->getIslandTag());
    }
  }
};

/// btMultiBodyDynamicsWorld with the ContactIslandManager.
struct PlantDynamicsWorld : btMultiBodyDynamicsWorld {
  PlantDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* broadphase,
                     btMultiBodyConstraintSolver* solver, btCollisionConfiguration* config)
      : btMultiBodyDynamicsWorld(dispatcher, broadphase, solver, config) {
    // The base owns m_islandManager and frees it as below in its destructor.
    m_islandManager->~btSimulationIslandManager();
    btAlignedFree(m_islandManager);
    m_islandManager = new (btAlignedAlloc(sizeof(ContactIslandManager), 16)) ContactIslandManager;
    // A sleeping body keeps its pose, so its box need not be recomputed every step.
    setForceUpdateAllAabbs(false);
  }
  /// As Bullet's (btCollisionWorld::updateSingleAabb), but a plant part's box is padded by
  /// kPlantAabbPad_m instead of Bullet's 2 cm contact threshold, at its current pose only.
  /// Bullet keeps contact points up to a shape's breaking threshold (2 % of its bounding
  /// radius: 1–3 mm for fruits and leaves), and the narrowphase runs at the step's current
  /// poses, so a 5 mm pad misses no point; the 2 cm boxes kept ~370 fruit–leaf and
  /// fruit–stem pairs in the narrowphase of a greenhouse row that were centimetres apart.
  /// Bullet also unites the box with the box at the pose predicted for the step's end, for
  /// continuous collision, which no body here uses: for plant parts that prediction, a
  /// quaternion exponential per body and step, is left out (predictUnconstraintMotion). A pair
  /// then enters and leaves the broadphase by its boxes at the current pose, which could order
  /// the manifolds differently when a box edge is crossed within one step's motion; the trial
  /// records of the built-in lab and greenhouse scenarios are byte for byte the same. The
  /// arm's and the probe's boxes keep Bullet's 2 cm and sweep.
  void updateAabbs() override {
    const btVector3 bullet(gContactBreakingThreshold, gContactBreakingThreshold,
                           gContactBreakingThreshold);
    const btVector3 plant(kPlantAabbPad_m, kPlantAabbPad_m, kPlantAabbPad_m);
    for (int i = 0; i < m_collisionObjects.size(); ++i) {
      btCollisionObject* o = m_collisionObjects[i];
      if (!m_forceUpdateAllAabbs && !o->isActive()) continue;
      const btVector3& pad = IsPlantPart(*o) ? plant : bullet;
      btVector3 lo, hi;
      o->getCollisionShape()->getAabb(o->getWorldTransform(), lo, hi);
      lo -= pad;
      hi += pad;
      if (getDispatchInfo().m_useContinuous && !IsPlantPart(*o) &&
          o->getInternalType() == btCollisionObject::CO_RIGID_BODY &&
          !o->isStaticOrKinematicObject()) {
        btVector3 lo2, hi2;
        o->getCollisionShape()->getAabb(o->getInterpolationWorldTransform(), lo2, hi2);
        lo.setMin(lo2 - pad);
        hi.setMax(hi2 + pad);
      }
      m_broadphasePairCache->setAabb(o->getBroadphaseHandle(), lo, hi, m_dispatcher1);
    }
  }
  /// As Bullet's, for awake bodies only: Bullet damps and predicts every movable body, but a
  /// sleeping one has zero velocity (the damping leaves it zero) and its predicted pose is
  /// not read (integrateTransforms predicts the awake ones again). A plant part's predicted
  /// pose is not read either (updateAabbs), so only the other bodies are predicted.
  ///
  /// The damping factors (1 − d)^h are Bullet's (btRigidBody::applyDamping), computed once
  /// per damping value and step instead of twice per body and step (2 % of a greenhouse
  /// step in std::pow); no body has Bullet's additional damping.
  void predictUnconstraintMotion(btScalar h) override {
    for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
      btRigidBody* body = m_nonStaticRigidBodies[i];
      if (body->isStaticOrKinematicObject() || !body->isActive()) continue;
      body->setLinearVelocity(body->getLinearVelocity() *
                              DampingFactor(body->getLinearDamping(), h));
      body->setAngularVelocity(body->getAngularVelocity() *
                               DampingFactor(body->getAngularDamping(), h));
      if (!IsPlantPart(*body))
        body->predictIntegratedTransform(h, body->getInterpolationWorldTransform());
    }
    predictMultiBodyTransforms(h);
  }
  /// As Bullet's, without its second prediction of every awake body's pose: Bullet predicts
  /// them here again only to compare the motion with a body's CCD threshold, and no body of
  /// this world has one (continuous collision is off), so no predictive contact is made
  /// (with one, Bullet's runs).
  /// As Bullet's, after `before_solve` (set by the world): the plant joints are solved once
  /// this step's contacts are known, with the damped velocities and gravity in place.
  void solveConstraints(btContactSolverInfo& info) override {
    if (before_solve) before_solve();
    btMultiBodyDynamicsWorld::solveConstraints(info);
  }
  std::function<void()> before_solve;
  void createPredictiveContacts(btScalar h) override {
    for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i)
      if (m_nonStaticRigidBodies[i]->getCcdSquareMotionThreshold() != 0)
        return btMultiBodyDynamicsWorld::createPredictiveContacts(h);
    releasePredictiveContacts();
    for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i)
      m_nonStaticRigidBodies[i]->setHitFraction(1);
  }

 private:
  btScalar DampingFactor(btScalar damping, btScalar h) {
    for (const DampingCache& c : damping_cache_)
      if (c.damping == damping && c.h == h) return c.factor;
    const btScalar factor = btPow(btScalar(1) - damping, h);
    if (damping_cache_.size() < 4) damping_cache_.push_back({damping, h, factor});
    return factor;
  }
  struct DampingCache {
    btScalar damping, h, factor;
  };
  std::vector<DampingCache> damping_cache_;
};

/// The arm's joint-space inverse mass matrix M⁻¹ at its current configuration, for the
/// servos' rows (ArmServo): the response to a unit impulse on a joint is a column of it.
/// Bullet's motor finds each column with two articulated-body passes per row and step (the
/// row's second body is the arm again), a quarter of a lab trial's instructions; here one
/// composite-rigid-body pass and an 11×11 Cholesky per step serve every servo.
class ArmResponse {
 public:
  /// The arm has a fixed base and only revolute, prismatic and fixed joints.
  static bool Supported(const btMultiBody& arm);
  /// Recomputes M⁻¹ unless the joint positions are those of the last call.
  void Update(const btMultiBody& arm);
  const Eigen::MatrixXd& inverse() const { return inverse_; }
  /// Tests: each row compares its column with Bullet's articulated-body response and keeps
  /// the largest difference relative to the column's diagonal entry (−1: never checked).
  bool check = false;
  double worst_error = -1;

 private:
  Eigen::VectorXd q_;
  Eigen::MatrixXd inverse_;
};

/// btMultiBodyJointMotor whose row takes its response from ArmResponse (the same row
/// otherwise, field for field).
class ArmServo : public btMultiBodyJointMotor {
 public:
  ArmServo(btMultiBody* arm, int link, btScalar max_impulse, ArmResponse* response);
  void createConstraintRows(btMultiBodyConstraintArray& rows, btMultiBodyJacobianData& data,
                            const btContactSolverInfo& info) override;

 private:
  ArmResponse* response_;
};

/// Bullet's multibody solver without its per-sweep loop over the typed constraints for
/// solveConstraintObsolete: every typed constraint here is a PlantJoint, whose rows are all
/// in the solver's row pools and whose solveConstraintObsolete is btTypedConstraint's no-op,
/// so the loop only looks up both bodies' solver entries (already made by the setup: a
/// constraint's bodies are in its island) 2 × 517 times a sweep in a greenhouse row, 2 % of
/// its step. The rows and their order are Bullet's, so the step is too, bit for bit.
class PlantConstraintSolver : public btMultiBodyConstraintSolver {
 public:
  btScalar solveSingleIteration(int iteration, btCollisionObject** bodies, int num_bodies,
                                btPersistentManifold** manifolds, int num_manifolds,
                                btTypedConstraint** constraints, int /*num_constraints*/,
                                const btContactSolverInfo& info, btIDebugDraw* draw) override {
    return btMultiBodyConstraintSolver::solveSingleIteration(
        iteration, bodies, num_bodies, manifolds, num_manifolds, constraints, 0, info, draw);
  }
};

/// Rotational spring damping from a damping ratio: c = 2ζ √(k I) [N·m·s/rad].
inline double Damping(double ratio, double k, double inertia) {
  return 2 * ratio * std::sqrt(k * inertia);
}

}  // namespace world_detail
using namespace world_detail;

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
  // Before the dispatcher, which keeps a pointer to it (and its algorithms, to their owner).
  SeparatedPairAlgorithm::CreateFunc narrowphase;
  CompoundPairAlgorithm::CreateFunc compound_pairs;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  PlantConstraintSolver solver;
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
    std::vector<PlantJoint*> stem_joints;  // segment i on segment i − 1 (0: on the world)
    std::vector<PlantJoint*> leaf_joints;
    std::vector<PlantJoint*> peduncles;  // null once cut
    std::vector<bool> cut;
    std::vector<PlantJoint*> joints;  // all of the plant's
  };
  std::vector<PlantBodies> plants;
  std::vector<PlantTreeSolver> tree_solvers;  // one per plant
  std::vector<PlantJoint*> path_joints;       // PredictPlantJoints' scratch

  // The arm.
  std::unique_ptr<btMultiBody> arm;
  std::vector<std::unique_ptr<btMultiBodyLinkCollider>> colliders;
  std::vector<std::unique_ptr<btMultiBodyConstraint>> arm_constraints;
  std::vector<btMultiBodyJointMotor*> motors;
  ArmResponse arm_response;            // shared by the servos (ArmServo)
  std::vector<Eigen::Vector3d> com_F;  // centre of mass of each moving frame, in that frame
  std::unique_ptr<btMultiBodyFixedConstraint> grip;  // robots without a jaw pair: a weld
  /// A finger of the gripper (a box on the TCP's frame to one side of the approach axis),
  /// driven as a prismatic jaw link after the arm's joints: link and shape indices in the
  /// robot model, side +1 (+y_T) or −1, and its y_T range in the open pose [m].
  struct JawSpec {
    int link = -1, shape = -1;
    double side = 0;
    double y_lo_m = 0, y_hi_m = 0;
  };
  static std::vector<JawSpec> FindJaws(const RobotModel& robot);
  std::vector<JawSpec> jaws;  // empty, or {+y finger, −y finger}
  std::vector<btMultiBodyJointMotor*> jaw_motors;
  bool jaws_closed = false;
  FruitRef grasped;  // the fruit Grasp closed on
  FruitRef pull_fruit;
  Eigen::Vector3d pull_force = Eigen::Vector3d::Zero();
  mutable RobotData data;

  FruitRef target;
  ContactSummary contacts{};
  // Leaves the arm touched: body, blade area [m²], blade centre at the first touch, and the
  // largest displacement from it so far [m].
  struct TouchedLeaf {
    const btRigidBody* body;
    double area_m2;
    btVector3 p_W_first;
    double displacement_m;
  };
  std::vector<TouchedLeaf> touched_leaves;
  std::optional<std::string> diverged;
  int steps = 0;

  Impl(const SceneSpec& s, const RobotModel& r, const WorldOptions& o)
      : scene(s), robot(r), options(o), data(r) {
    dt = 1.0 / options.rate_hz;
    // Bullet's per-child filters are process globals: set once (the same pure function for
    // every world and thread).
    static const bool filters_set = [] {
      gCompoundChildShapePairCallback = &ChildShapesMayCollide;
      gCompoundCompoundChildShapePairCallback = &ChildShapesMayCollide;
      return true;
    }();
    (void)filters_set;
    auto plant_world =
        std::make_unique<PlantDynamicsWorld>(&dispatcher, &broadphase, &solver, &config);
    if (options.exact_plant_joints) plant_world->before_solve = [this] { PredictPlantJoints(); };
    world = std::move(plant_world);
    world->setGravity(btVector3(0, 0, -kGravity));
    world->getSolverInfo().m_numIterations = options.solver_iterations;
    filter.plant_contacts = options.plant_contacts;
    narrowphase.skip = options.skip_separated_pairs;
    narrowphase.Register(&dispatcher);
    if (options.lean_compound_pairs) compound_pairs.Register(&dispatcher);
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
    info.m_friction = options.plant_friction;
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
                             double k, double c, int iterations = 0);
  void BuildPlant(int p);
  btRigidBody* BuildLeaf(int p, int l, PlantBodies* pb);
  void BuildFruit(int p, int f, PlantBodies* pb);
  void BuildArm(const Eigen::VectorXd& q0);
  void BuildArmBody(const Eigen::VectorXd& q0);  // the steps of BuildArm
  int AddArmColliders();                         // returns the gripper's rank
  void AddJawColliders(int gripper_rank);
  void AddArmServos(const Eigen::VectorXd& q0);
  static Eigen::Isometry3d LeafRestFrame(const LeafSpec& leaf);
  int Category(const btCollisionObject* other, const btCollisionObject* self_arm) const;
  void RecordContacts();

  /// Joint impulses of every awake plant solved exactly ahead of Bullet's constraint solver,
  /// inside its step (PlantDynamicsWorld::before_solve: after the narrowphase, so the
  /// contacts are this step's). A plant with a contact point with the arm, the probe, the
  /// ground or another plant keeps all its rows in Bullet's solver for the contacts' share. A
  /// leaf's contact within its plant (a leaf resting on its own fruit) keeps only the joints
  /// on the tree path between the two parts: the contact and those joints form a closed
  /// loop, so the rest of the plant feels no net change and its exact impulses stand. The
  /// others are done.
  void PredictPlantJoints();
  /// Appends to `on` the joints on the tree path between two parts of plant p (their own
  /// joints and the stem joints between their segments); false (nothing appended) if
  /// neither is a leaf, or a part is no longer on the plant's tree (a fruit cut or broken
  /// off): the whole plant then keeps its rows.
  bool MarkJointPath(int p, const btCollisionObject* a, const btCollisionObject* b,
                     std::vector<PlantJoint*>* on) const;

  /// Puts a plant to sleep (Bullet's ISLAND_SLEEPING, velocities zero) once every stem
  /// segment and fruit of it has stayed below the sleeping thresholds for Bullet's
  /// deactivation time, whatever its leaves do, unless it touches the arm, the probe or
  /// another plant (contact points: the island would wake it again in the next step) or a
  /// pull acts on it. Leaves resting on a fruit chatter in the contact solver (0.1–2 rad/s;
  /// 30 sweeps do not cure it), which kept every such plant awake for ever. A sleeping plant
  /// wakes in the step something touches it (ContactIslandManager).
  void SleepRestingPlants();

  /// A peduncle pulled harder than its break force lets go. (Bullet's breaking threshold
  /// would compare each row's impulse, spring rows included, and clamp it there.)
  void BreakOverloadedPeduncles();
  void CheckDivergence();
  static const char* PartName(int part);
};

}  // namespace cropsim::sim
