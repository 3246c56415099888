#include "sim/plant_collision.h"

#include <BulletCollision/CollisionDispatch/btCollisionObjectWrapper.h>
#include <BulletCollision/CollisionDispatch/btCompoundCompoundCollisionAlgorithm.h>
#include <BulletCollision/CollisionDispatch/btConvexConvexAlgorithm.h>
#include <BulletCollision/CollisionShapes/btCompoundShape.h>
#include <BulletCollision/CollisionShapes/btMultiSphereShape.h>
#include <BulletCollision/NarrowPhaseCollision/btGjkPairDetector.h>
#include <BulletCollision/NarrowPhaseCollision/btVoronoiSimplexSolver.h>
#include <LinearMath/btAabbUtil2.h>
#include <algorithm>
#include <cmath>
#include <new>

namespace cropsim::sim {
namespace {

// Rounding allowance on the separation test [m]: the bound and GJK's distance are computed
// differently, each to ~1e-15 m at these sizes.
constexpr btScalar kSlack_m = 1e-6;

// max over the shape's core (as GJK's support mapping without margin covers it) of d·x, d in
// the shape's frame. A box's core is its box less the margin, a cylinder's its cylinder less
// the margin (Bullet's support points are exactly these); a multi-sphere's support points
// are p∘s + r (d̂∘s) − m d̂ (s its scaling, m its margin), whose hull lies within the
// scaled spheres grown by m.
btScalar CoreSupport(const btConvexShape& shape, const btVector3& d) {
  switch (shape.getShapeType()) {
    case BOX_SHAPE_PROXYTYPE: {
      const btVector3& h = static_cast<const btBoxShape&>(shape).getImplicitShapeDimensions();
      return std::abs(d.x()) * h.x() + std::abs(d.y()) * h.y() + std::abs(d.z()) * h.z();
    }
    case CYLINDER_SHAPE_PROXYTYPE: {
      const auto& cylinder = static_cast<const btCylinderShape&>(shape);
      const btVector3& h = cylinder.getImplicitShapeDimensions();
      const int up = cylinder.getUpAxis();
      const int xx = up == 0 ? 1 : 0, zz = up == 2 ? 1 : 2;  // Bullet's radial axes
      return h[xx] * std::sqrt(d[xx] * d[xx] + d[zz] * d[zz]) + h[up] * std::abs(d[up]);
    }
    default: {  // MULTI_SPHERE_SHAPE_PROXYTYPE (Bounded)
      const auto& spheres = static_cast<const btMultiSphereShape&>(shape);
      const btVector3& s = spheres.getLocalScaling();
      const btScalar m = spheres.getMargin();
      btScalar best = -BT_LARGE_FLOAT;
      for (int i = 0; i < spheres.getSphereCount(); ++i) {
        const btVector3 axes = s * spheres.getSphereRadius(i) - btVector3(m, m, m);
        best = std::max(best, (spheres.getSpherePosition(i) * s).dot(d) + (axes * d).length());
      }
      return best;
    }
  }
}

}  // namespace

void SeparatedPairAlgorithm::SetAxis(const btVector3& v) {
  const btScalar length2 = v.length2();
  have_axis_ = length2 > SIMD_EPSILON * SIMD_EPSILON;
  if (have_axis_) axis_W_ = v / std::sqrt(length2);
}

btVector3 SingleSphereShape::localGetSupportingVertexWithoutMargin(const btVector3& dir) const {
  // btMultiSphereShape::localGetSupportingVertexWithoutMargin (Bullet 3.24) for sphere 0.
  btVector3 vec = dir;
  const btScalar length2 = vec.length2();
  if (length2 < SIMD_EPSILON * SIMD_EPSILON) {
    vec.setValue(1, 0, 0);
  } else {
    const btScalar rlen = btScalar(1.) / btSqrt(length2);
    vec *= rlen;
  }
  const btVector3 p = getSpherePosition(0) * m_localScaling +
                      vec * m_localScaling * getSphereRadius(0) - vec * getMargin();
  // Bullet keeps its zero start unless the candidate's dot beats −BT_LARGE_FLOAT (a NaN).
  return p.dot(vec) > btScalar(-BT_LARGE_FLOAT) ? p : btVector3(0, 0, 0);
}

bool SeparatedPairAlgorithm::Bounded(int shape_type) {
  return shape_type == BOX_SHAPE_PROXYTYPE || shape_type == CYLINDER_SHAPE_PROXYTYPE ||
         shape_type == MULTI_SPHERE_SHAPE_PROXYTYPE;
}

btScalar SeparatedPairAlgorithm::CoreSeparation(const btConvexShape& a, const btTransform& X_WA,
                                                const btConvexShape& b, const btTransform& X_WB,
                                                const btVector3& n_W) {
  // n·x over A is at least n·o_A − h_A(−n), over B at most n·o_B + h_B(n); d * R is Rᵀ d.
  return n_W.dot(X_WA.getOrigin() - X_WB.getOrigin()) - CoreSupport(a, -n_W * X_WA.getBasis()) -
         CoreSupport(b, n_W * X_WB.getBasis());
}

btCollisionAlgorithm* SeparatedPairAlgorithm::CreateFunc::CreateCollisionAlgorithm(
    btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* body0,
    const btCollisionObjectWrapper* body1) {
  // The dispatcher's pool holds objects of its largest algorithm (Bullet's convex–convex is
  // among them); a larger one would overrun it.
  static_assert(sizeof(SeparatedPairAlgorithm) <= sizeof(btConvexConvexAlgorithm));
  void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(SeparatedPairAlgorithm));
  return new (mem) SeparatedPairAlgorithm(ci, body0, body1, this);
}

void SeparatedPairAlgorithm::CreateFunc::Register(btCollisionDispatcher* dispatcher) {
  const int types[] = {BOX_SHAPE_PROXYTYPE, CYLINDER_SHAPE_PROXYTYPE, MULTI_SPHERE_SHAPE_PROXYTYPE};
  for (int t0 : types)
    for (int t1 : types)
      if (t0 != BOX_SHAPE_PROXYTYPE || t1 != BOX_SHAPE_PROXYTYPE)
        dispatcher->registerCollisionCreateFunc(t0, t1, this);
}

SeparatedPairAlgorithm::SeparatedPairAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                                               const btCollisionObjectWrapper* body0,
                                               const btCollisionObjectWrapper* body1,
                                               CreateFunc* owner)
    : DiscreteAlgorithm(ci, body0, body1), owner_(owner), manifold_(ci.m_manifold) {}

SeparatedPairAlgorithm::~SeparatedPairAlgorithm() {
  if (own_manifold_ && manifold_) m_dispatcher->releaseManifold(manifold_);
}

void SeparatedPairAlgorithm::processCollision(const btCollisionObjectWrapper* body0,
                                              const btCollisionObjectWrapper* body1,
                                              const btDispatcherInfo& info,
                                              btManifoldResult* result) {
  // As btConvexConvexAlgorithm::processCollision for two shapes that are not both polyhedra
  // and not capsules (Bullet 3.24), with the skip in front.
  if (!manifold_) {
    manifold_ =
        m_dispatcher->getNewManifold(body0->getCollisionObject(), body1->getCollisionObject());
    own_manifold_ = true;
  }
  result->setPersistentManifold(manifold_);
  const auto* a = static_cast<const btConvexShape*>(body0->getCollisionShape());
  const auto* b = static_cast<const btConvexShape*>(body1->getCollisionShape());
  const btScalar reach = a->getMargin() + b->getMargin() +
                         manifold_->getContactBreakingThreshold() +
                         result->m_closestPointDistanceThreshold;
  // GJK reports a distance of at least the cores' distance less both margins, and the
  // manifold takes a point only up to its breaking threshold: with the cores further apart
  // than `reach` no point can come, and an empty manifold has nothing to refresh.
  if (owner_->skip && have_axis_ && manifold_->getNumContacts() == 0 &&
      result->m_closestPointDistanceThreshold == 0 &&
      CoreSeparation(*a, body0->getWorldTransform(), *b, body1->getWorldTransform(), axis_W_) >
          reach + kSlack_m) {
    ++owner_->counts.skipped;
    return;
  }
  btGjkPairDetector::ClosestPointInput input;
  btVoronoiSimplexSolver simplex;
  btGjkPairDetector gjk(a, b, &simplex, &owner_->penetration);
  gjk.setMinkowskiA(a);
  gjk.setMinkowskiB(b);
  input.m_maximumDistanceSquared = reach * reach;
  input.m_transformA = body0->getWorldTransform();
  input.m_transformB = body1->getWorldTransform();
  gjk.getClosestPoints(input, *result, info.m_debugDraw);
  ++owner_->counts.gjk_runs;
  // Bullet's convex–convex perturbs the poses for more points only with perturbation
  // iterations set (its default: none).
  have_axis_ = false;
  if (manifold_->getNumContacts() == 0) {
    SetAxis(gjk.getCachedSeparatingAxis());
    // GJK stops as soon as some axis shows the pair beyond its reach, so that axis often
    // clears it by a hair and fails the test in the next step. Run to convergence instead
    // (into nothing: the manifold is Bullet's) for the axis of the closest points.
    if (have_axis_ && CoreSeparation(*a, input.m_transformA, *b, input.m_transformB, axis_W_) <=
                          reach + kSlack_m) {
      struct Discard : btDiscreteCollisionDetectorInterface::Result {
        void setShapeIdentifiersA(int, int) override {}
        void setShapeIdentifiersB(int, int) override {}
        void addContactPoint(const btVector3&, const btVector3&, btScalar) override {}
      } discard;
      btVoronoiSimplexSolver simplex2;
      btGjkPairDetector closest(a, b, &simplex2, &owner_->penetration);
      input.m_maximumDistanceSquared = BT_LARGE_FLOAT;
      closest.getClosestPoints(input, discard, nullptr);
      ++owner_->counts.closest_runs;
      SetAxis(closest.getCachedSeparatingAxis());
    }
  }
  if (own_manifold_) result->refreshContactPoints();
}

// ---- CompoundPairAlgorithm ------------------------------------------------------------

btCollisionAlgorithm* CompoundPairAlgorithm::CreateFunc::CreateCollisionAlgorithm(
    btCollisionAlgorithmConstructionInfo& ci, const btCollisionObjectWrapper* body0,
    const btCollisionObjectWrapper* body1) {
  // The dispatcher's pool holds objects of its largest algorithm (Bullet's compound–compound
  // is among them).
  static_assert(sizeof(CompoundPairAlgorithm) <= sizeof(btCompoundCompoundCollisionAlgorithm));
  void* mem = ci.m_dispatcher1->allocateCollisionAlgorithm(sizeof(CompoundPairAlgorithm));
  return new (mem) CompoundPairAlgorithm(ci, body0, body1);
}

void CompoundPairAlgorithm::CreateFunc::Register(btCollisionDispatcher* dispatcher) {
  dispatcher->registerCollisionCreateFunc(COMPOUND_SHAPE_PROXYTYPE, COMPOUND_SHAPE_PROXYTYPE, this);
}

CompoundPairAlgorithm::CompoundPairAlgorithm(const btCollisionAlgorithmConstructionInfo& ci,
                                             const btCollisionObjectWrapper* body0,
                                             const btCollisionObjectWrapper* body1)
    : DiscreteAlgorithm(ci, body0, body1),
      shared_(ci.m_manifold),
      revision0_(
          static_cast<const btCompoundShape*>(body0->getCollisionShape())->getUpdateRevision()),
      revision1_(
          static_cast<const btCompoundShape*>(body1->getCollisionShape())->getUpdateRevision()) {}

CompoundPairAlgorithm::~CompoundPairAlgorithm() { RemoveAll(); }

void CompoundPairAlgorithm::RemoveAll() {
  for (const ChildPair& p : pairs_) {
    p.algo->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(p.algo);
  }
  pairs_.clear();
}

void CompoundPairAlgorithm::getAllContactManifolds(btManifoldArray& manifolds) {
  for (const ChildPair& p : pairs_) p.algo->getAllContactManifolds(manifolds);
}

/// What one processCollision call hands down its traversal.
struct CompoundPairAlgorithm::Walk {
  const btCollisionObjectWrapper* body0;
  const btCollisionObjectWrapper* body1;
  const btCompoundShape* shape0;
  const btCompoundShape* shape1;
  const btDispatcherInfo& info;
  btManifoldResult* result;
  btTransform X_01;  // compound 1's frame in compound 0's
  btScalar threshold;
};

void CompoundPairAlgorithm::processCollision(const btCollisionObjectWrapper* body0,
                                             const btCollisionObjectWrapper* body1,
                                             const btDispatcherInfo& info,
                                             btManifoldResult* result) {
  const auto* shape0 = static_cast<const btCompoundShape*>(body0->getCollisionShape());
  const auto* shape1 = static_cast<const btCompoundShape*>(body1->getCollisionShape());
  const btDbvt* tree0 = shape0->getDynamicAabbTree();
  const btDbvt* tree1 = shape1->getDynamicAabbTree();
  // Bullet falls back to its compound–convex algorithm for a compound without a tree; every
  // compound of this world has one (btCompoundShape's default).
  btAssert(tree0 && tree1);
  if (!tree0 || !tree1) return;
  if (shape0->getUpdateRevision() != revision0_ || shape1->getUpdateRevision() != revision1_) {
    RemoveAll();
    revision0_ = shape0->getUpdateRevision();
    revision1_ = shape1->getUpdateRevision();
  }
  // Last step's points, refreshed at the compounds' poses.
  for (const ChildPair& p : pairs_) {
    p.algo->getAllContactManifolds(scratch_);
    for (int m = 0; m < scratch_.size(); ++m) {
      if (!scratch_[m]->getNumContacts()) continue;
      result->setPersistentManifold(scratch_[m]);
      result->refreshContactPoints();
      result->setPersistentManifold(nullptr);
    }
    scratch_.resize(0);
  }
  Walk w{body0,
         body1,
         shape0,
         shape1,
         info,
         result,
         body0->getWorldTransform().inverse() * body1->getWorldTransform(),
         result->m_closestPointDistanceThreshold};
  if (tree0->m_root && tree1->m_root) Visit(w, tree0->m_root, tree1->m_root);
  DropSeparated(body0, body1, w.threshold);
}

void CompoundPairAlgorithm::Visit(Walk& w, const btDbvtNode* a, const btDbvtNode* b) {
  // b's box in compound 0's frame, grown by the threshold, against a's.
  btVector3 lo, hi;
  btTransformAabb(b->volume.Mins(), b->volume.Maxs(), 0, w.X_01, lo, hi);
  const btVector3 grow(w.threshold, w.threshold, w.threshold);
  if (!Intersect(a->volume, btDbvtAabbMm::FromMM(lo - grow, hi + grow))) return;
  // Bullet's stack pushes the child pairs first to last and pops them last to first.
  if (a->isinternal() && b->isinternal()) {
    Visit(w, a->childs[1], b->childs[1]);
    Visit(w, a->childs[0], b->childs[1]);
    Visit(w, a->childs[1], b->childs[0]);
    Visit(w, a->childs[0], b->childs[0]);
  } else if (a->isinternal()) {
    Visit(w, a->childs[1], b);
    Visit(w, a->childs[0], b);
  } else if (b->isinternal()) {
    Visit(w, a, b->childs[1]);
    Visit(w, a, b->childs[0]);
  } else {
    Collide(w, a->dataAsInt, b->dataAsInt);
  }
}

void CompoundPairAlgorithm::Collide(Walk& w, int a, int b) {
  const btCollisionShape* child0 = w.shape0->getChildShape(a);
  const btCollisionShape* child1 = w.shape1->getChildShape(b);
  // The filter is a pure function of the shapes, and so are the boxes: asked first, it
  // spares the boxes of the pairs it refuses.
  if (gCompoundCompoundChildShapePairCallback &&
      !gCompoundCompoundChildShapePairCallback(child0, child1))
    return;
  const btTransform X_W0 = w.body0->getWorldTransform() * w.shape0->getChildTransform(a);
  const btTransform X_W1 = w.body1->getWorldTransform() * w.shape1->getChildTransform(b);
  btVector3 lo0, hi0, lo1, hi1;
  child0->getAabb(X_W0, lo0, hi0);
  child1->getAabb(X_W1, lo1, hi1);
  const btVector3 grow(w.threshold, w.threshold, w.threshold);
  lo0 -= grow;  // Bullet grows only the first child's box here
  hi0 += grow;
  if (!TestAabbAgainstAabb2(lo0, hi0, lo1, hi1)) return;
  const btCollisionObjectWrapper wrap0(w.body0, child0, w.body0->getCollisionObject(), X_W0, -1, a);
  const btCollisionObjectWrapper wrap1(w.body1, child1, w.body1->getCollisionObject(), X_W1, -1, b);
  btCollisionAlgorithm* algo = nullptr;
  const bool closest = w.threshold > 0;  // a closest-points query: a child algorithm for it alone
  if (closest) {
    algo = m_dispatcher->findAlgorithm(&wrap0, &wrap1, nullptr, BT_CLOSEST_POINT_ALGORITHMS);
  } else {
    for (const ChildPair& p : pairs_)
      if (p.a == a && p.b == b) {
        algo = p.algo;
        break;
      }
    if (!algo) {
      algo = m_dispatcher->findAlgorithm(&wrap0, &wrap1, shared_, BT_CONTACT_POINT_ALGORITHMS);
      pairs_.push_back({a, b, algo});
    }
  }
  const btCollisionObjectWrapper* outer0 = w.result->getBody0Wrap();
  const btCollisionObjectWrapper* outer1 = w.result->getBody1Wrap();
  w.result->setBody0Wrap(&wrap0);
  w.result->setBody1Wrap(&wrap1);
  w.result->setShapeIdentifiersA(-1, a);
  w.result->setShapeIdentifiersB(-1, b);
  algo->processCollision(&wrap0, &wrap1, w.info, w.result);
  w.result->setBody0Wrap(outer0);
  w.result->setBody1Wrap(outer1);
  if (closest) {
    algo->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(algo);
  }
}

void CompoundPairAlgorithm::DropSeparated(const btCollisionObjectWrapper* body0,
                                          const btCollisionObjectWrapper* body1,
                                          btScalar threshold) {
  if (pairs_.empty()) return;
  const auto* shape0 = static_cast<const btCompoundShape*>(body0->getCollisionShape());
  const auto* shape1 = static_cast<const btCompoundShape*>(body1->getCollisionShape());
  const btVector3 grow(threshold, threshold, threshold);
  // Bullet frees the algorithms of the pairs whose boxes came apart in the cache's order,
  // then takes the pairs out of the cache in that order (the last moves into each gap).
  drop_.clear();
  for (const ChildPair& p : pairs_) {
    btVector3 lo0, hi0, lo1, hi1;
    shape0->getChildShape(p.a)->getAabb(body0->getWorldTransform() * shape0->getChildTransform(p.a),
                                        lo0, hi0);
    shape1->getChildShape(p.b)->getAabb(body1->getWorldTransform() * shape1->getChildTransform(p.b),
                                        lo1, hi1);
    if (TestAabbAgainstAabb2(lo0 - grow, hi0 + grow, lo1 - grow, hi1 + grow)) continue;
    p.algo->~btCollisionAlgorithm();
    m_dispatcher->freeCollisionAlgorithm(p.algo);
    drop_.push_back(p);
  }
  for (const ChildPair& d : drop_) {
    for (ChildPair& p : pairs_) {
      if (p.a != d.a || p.b != d.b) continue;
      p = pairs_.back();
      pairs_.pop_back();
      break;
    }
  }
}

}  // namespace cropsim::sim
