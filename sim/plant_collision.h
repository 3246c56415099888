#pragma once
// The include wall (docs/architecture.md): only the module's own sources define
// CROPSIM_BUILDING_SIM.
#ifndef CROPSIM_BUILDING_SIM
#error "sim/plant_collision.h is private to sim/ (Bullet-typed): use sim/world.h"
#endif
/// Bullet's convex–convex narrowphase with a conservative skip of separated pairs, and its
/// compound–compound narrowphase without its per-call overhead (internal to sim/).
///
/// In a greenhouse row ~420 child-shape pairs of fruits, leaves and stems have overlapping
/// boxes, and ~20 of them touch: every step Bullet runs GJK on the others to find that they
/// are apart. Here each pair keeps the separating axis of its last GJK run; while its manifold
/// is empty and the two shapes, bounded along that axis at their current poses, are further
/// apart than any distance at which GJK could report a point, the GJK run is left out. A run
/// that finds no point leaves nothing behind (Bullet's detector starts from scratch each call
/// and an empty manifold is not refreshed), so the step's outcome is bit for bit Bullet's; the
/// manifolds are created and released exactly as Bullet's, so their order, which orders the
/// contact solver's rows, is unchanged too.
///
/// Only for pairs of boxes, cylinders and multi-spheres where one is not a box (Bullet's
/// polyhedral clipping path is for two polyhedra, box–box has its own algorithm).
#include <btBulletDynamicsCommon.h>

#include <BulletCollision/BroadphaseCollision/btDbvt.h>
#include <BulletCollision/CollisionDispatch/btActivatingCollisionAlgorithm.h>
#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkEpaPenetrationDepthSolver.h>
#include <vector>

namespace cropsim::sim {

/// How often the narrowphase of the pairs below ran GJK and how often it was left out.
struct NarrowphaseTally {
  long gjk_runs = 0;
  long skipped = 0;
  long closest_runs = 0;  // GJK run on to the closest points, for a better axis
};

/// A collision algorithm of discrete dispatch only (no body of this world has a CCD
/// threshold, so no time of impact is asked for).
class DiscreteAlgorithm : public btActivatingCollisionAlgorithm {
 public:
  using btActivatingCollisionAlgorithm::btActivatingCollisionAlgorithm;
  btScalar calculateTimeOfImpact(btCollisionObject*, btCollisionObject*, const btDispatcherInfo&,
                                 btManifoldResult*) override {
    return 1;
  }
};

class SeparatedPairAlgorithm : public DiscreteAlgorithm {
 public:
  struct CreateFunc : btCollisionAlgorithmCreateFunc {
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* body0,
                                                   const btCollisionObjectWrapper* body1) override;
    /// Registers this for the shape pairs it handles on `dispatcher`.
    void Register(btCollisionDispatcher* dispatcher);
    btGjkEpaPenetrationDepthSolver penetration;  // stateless, as Bullet's default
    NarrowphaseTally counts;
    bool skip = true;  // false: GJK every step, as Bullet (the comparison test)
  };

  SeparatedPairAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                         const btCollisionObjectWrapper* body0,
                         const btCollisionObjectWrapper* body1, CreateFunc* owner);
  ~SeparatedPairAlgorithm() override;

  void processCollision(const btCollisionObjectWrapper* body0,
                        const btCollisionObjectWrapper* body1, const btDispatcherInfo& info,
                        btManifoldResult* result) override;
  void getAllContactManifolds(btManifoldArray& manifolds) override {
    if (manifold_ && own_manifold_) manifolds.push_back(manifold_);
  }

  /// A lower bound on the distance between the shapes' cores (each shape without its
  /// margin, as GJK sees it) along the unit axis n_W, which points from shape B to shape A:
  /// min over A of n·x − max over B of n·x. Exposed for the tests.
  static btScalar CoreSeparation(const btConvexShape& a, const btTransform& X_WA,
                                 const btConvexShape& b, const btTransform& X_WB,
                                 const btVector3& n_W);
  /// The shape types this algorithm bounds (CoreSeparation).
  static bool Bounded(int shape_type);

 private:
  void SetAxis(const btVector3& v);  // unit axis_W_ from v, unless v is ~0

  CreateFunc* owner_;
  btPersistentManifold* manifold_;
  bool own_manifold_ = false;
  bool have_axis_ = false;
  btVector3 axis_W_{0, 0, 0};  // unit, from B to A: the last GJK run's separating direction
};

/// Bullet's compound–compound narrowphase (btCompoundCompoundCollisionAlgorithm, 3.24), call
/// for call: the same child pairs tested in the same order on the same child boxes, the same
/// child algorithms made, run, refreshed and freed in the same order, so the step is bit for
/// bit Bullet's. Fruits, leaves and the arm's links are compounds, and ~250 such pairs a step
/// reach the narrowphase in a greenhouse row, most of them with no child pair near: Bullet
/// spends ~1,200 instructions on each call outside the child algorithms (four stack manifolds
/// built for its scratch array, a hashed child-pair cache, profiling samples). Here the child
/// pairs of a compound pair are a short array with the cache's order (appended; a removal
/// moves the last into the gap) and the trees are walked by recursion in the order of
/// Bullet's stack.
class CompoundPairAlgorithm : public DiscreteAlgorithm {
 public:
  struct CreateFunc : btCollisionAlgorithmCreateFunc {
    btCollisionAlgorithm* CreateCollisionAlgorithm(btCollisionAlgorithmConstructionInfo& ci,
                                                   const btCollisionObjectWrapper* body0,
                                                   const btCollisionObjectWrapper* body1) override;
    /// Registers this for compound–compound pairs on `dispatcher`.
    void Register(btCollisionDispatcher* dispatcher);
  };

  CompoundPairAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                        const btCollisionObjectWrapper* body0,
                        const btCollisionObjectWrapper* body1);
  ~CompoundPairAlgorithm() override;

  void processCollision(const btCollisionObjectWrapper* body0,
                        const btCollisionObjectWrapper* body1, const btDispatcherInfo& info,
                        btManifoldResult* result) override;
  void getAllContactManifolds(btManifoldArray& manifolds) override;

 private:
  struct ChildPair {
    int a = -1, b = -1;  // child indices in compound 0 and 1
    btCollisionAlgorithm* algo = nullptr;
  };
  struct Walk;  // one call's traversal state
  void RemoveAll();
  void Visit(Walk& w, const btDbvtNode* a, const btDbvtNode* b);
  void Collide(Walk& w, int a, int b);
  void DropSeparated(const btCollisionObjectWrapper* body0, const btCollisionObjectWrapper* body1,
                     btScalar threshold);

  btPersistentManifold* shared_;  // Bullet's ci.m_manifold, handed to the child algorithms
  int revision0_, revision1_;
  std::vector<ChildPair> pairs_;  // in the order of Bullet's child-pair cache
  std::vector<ChildPair> drop_;   // scratch of DropSeparated
  btManifoldArray scratch_;
};

/// A fruit's body: btMultiSphereShape with one sphere (scaled into the ellipsoid), whose
/// support mapping is Bullet's for one sphere, value for value, without the batch of 128
/// spheres it sets up per call (270 instructions a call, half a million calls in 1,000 steps
/// of a greenhouse row).
class SingleSphereShape : public btMultiSphereShape {
 public:
  using btMultiSphereShape::btMultiSphereShape;
  btVector3 localGetSupportingVertexWithoutMargin(const btVector3& dir) const override;
};

}  // namespace cropsim::sim
