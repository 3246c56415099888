// sim::BulletRayReference: the render geometry as Bullet shapes whose ray test is exact
// (spheres, triangle meshes, the static plane), for checking the depth camera.
#include "sim/bullet_ray_reference.h"

#include <btBulletCollisionCommon.h>

#include <BulletCollision/NarrowPhaseCollision/btRaycastCallback.h>
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace cropsim::sim {
namespace {

btVector3 Bt(const Eigen::Vector3d& v) { return btVector3(v.x(), v.y(), v.z()); }
btTransform Bt(const Eigen::Isometry3d& X) {
  const Eigen::Matrix3d& R = X.linear();
  return btTransform(
      btMatrix3x3(R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)),
      Bt(Eigen::Vector3d(X.translation())));
}

/// Triangles in a primitive's frame P, wound counter-clockwise seen from outside.
struct Mesh {
  std::vector<Eigen::Vector3d> v;
  void Add(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    if ((b - a).cross(c - a).squaredNorm() < 1e-30) return;  // degenerate (at a pole)
    v.insert(v.end(), {a, b, c});
  }
};

/// Sides of a prism inscribed in a cylinder of radius r whose sagitta r (1 − cos(π / n))
/// stays within e.
int Sides(double r, double e) {
  return std::max(8, static_cast<int>(std::ceil(M_PI / std::acos(std::max(-1.0, 1.0 - e / r)))));
}

/// The tube r, z ∈ [−h, h] about P's z axis, with its end discs if `caps`. Vertices lie on the
/// true surface; the faces are planar, so only the tube's curvature is approximated. Bullet's
/// point-in-triangle test has a tolerance of 1e-4 of the triangle's |normal|² (its doubled
/// area, squared): a sliver's plane counts as hit up to 1e-4 of its long edge beyond its short
/// ones, so a 1.5 m long facet was hit 0.15 mm past the tube's end. Each facet column is one
/// plane, so that slack matters only at the ends: the end rings are at most e / 1e-4 long.
void Tube(double r, double h, double e, bool caps, Mesh* m) {
  const int n = Sides(r, e);
  const double end = e / 1e-4;
  std::vector<double> z = {-h, h};
  if (h > end) z = {-h, -h + end, h - end, h};
  const int rings = static_cast<int>(z.size()) - 1;
  auto p = [&](int j, int i) {
    const double a = 2 * M_PI * j / n;
    return Eigen::Vector3d(r * std::cos(a), r * std::sin(a), z[i]);
  };
  const Eigen::Vector3d top(0, 0, h), bottom(0, 0, -h);
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < rings; ++i) {
      m->Add(p(j, i), p(j + 1, i), p(j + 1, i + 1));
      m->Add(p(j, i), p(j + 1, i + 1), p(j, i + 1));
    }
    if (!caps) continue;
    m->Add(top, p(j, rings), p(j + 1, rings));
    m->Add(bottom, p(j + 1, 0), p(j, 0));
  }
}

Mesh MeshOf(const RenderPrimitive& p, double e) {
  Mesh m;
  switch (p.shape) {
    case PrimitiveShape::kBox: {
      const Eigen::Vector3d h = p.half_extents_m;
      auto c = [&](int i) {  // corner i: bit 0 → +x, bit 1 → +y, bit 2 → +z
        return Eigen::Vector3d(i & 1 ? h.x() : -h.x(), i & 2 ? h.y() : -h.y(),
                               i & 4 ? h.z() : -h.z());
      };
      // Each face's corners counter-clockwise seen from outside.
      for (auto [a, b, cc, d] : {std::array{0, 2, 3, 1}, std::array{4, 5, 7, 6},   // −z, +z
                                 std::array{0, 1, 5, 4}, std::array{2, 6, 7, 3},   // −y, +y
                                 std::array{0, 4, 6, 2}, std::array{1, 3, 7, 5}})  // −x, +x
      {
        m.Add(c(a), c(b), c(cc));
        m.Add(c(a), c(cc), c(d));
      }
      break;
    }
    case PrimitiveShape::kCylinder:
      Tube(p.radius_m, 0.5 * p.length_m, e, true, &m);
      break;
    case PrimitiveShape::kCapsule:  // the tube here; its end spheres are btSphereShape
      Tube(p.radius_m, 0.5 * p.length_m, e, false, &m);
      break;
    case PrimitiveShape::kLeafBlade: {
      constexpr int kStations = 256;  // the outline is a polygon; depth inside it is exact
      for (int i = 0; i < kStations; ++i) {
        auto at = [&](int k, double side) {
          const double t = static_cast<double>(k) / kStations;
          return Eigen::Vector3d(t * p.length_m,
                                 side * 0.5 * p.width_m * LeafBladeHalfWidthFraction(t), 0);
        };
        const Eigen::Vector3d a = at(i, -1), b = at(i + 1, -1), c = at(i + 1, 1), d = at(i, 1);
        for (bool up : {true, false}) {  // both windings: two-sided under back-face culling
          if (up) {
            m.Add(a, b, c);
            m.Add(a, c, d);
          } else {
            m.Add(a, c, b);
            m.Add(a, d, c);
          }
        }
      }
      break;
    }
    case PrimitiveShape::kSphere:
    case PrimitiveShape::kEllipsoid:
      break;  // btSphereShape
  }
  return m;
}

}  // namespace

struct BulletRayReference::Impl {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btCollisionWorld world{&dispatcher, &broadphase, &config};
  std::vector<std::unique_ptr<btTriangleMesh>> meshes;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::vector<std::unique_ptr<btCollisionObject>> objects;
  std::vector<InstanceLabel> labels;  // per primitive
  /// An ellipsoid is the unit sphere under X_WP · diag(semi-axes): its ray is mapped into that
  /// frame, where the hit fraction along the ray is the same (the map is affine).
  struct Ellipsoid {
    Eigen::Isometry3d X_PW;
    Eigen::Vector3d inv_semi_axes;
    btCollisionObject object;  // carries the primitive index for the callback
  };
  std::vector<std::unique_ptr<Ellipsoid>> ellipsoids;
  btSphereShape unit_sphere{1.0};

  void Add(btCollisionShape* shape, const btTransform& X, int index) {
    auto o = std::make_unique<btCollisionObject>();
    o->setCollisionShape(shape);
    o->setWorldTransform(X);
    o->setUserIndex(index);
    world.addCollisionObject(o.get());
    objects.push_back(std::move(o));
  }
  void AddSphere(double r, const btTransform& X, int index) {
    shapes.push_back(std::make_unique<btSphereShape>(r));
    Add(shapes.back().get(), X, index);
  }
  ~Impl() {
    for (auto& o : objects) world.removeCollisionObject(o.get());
  }
};

BulletRayReference::BulletRayReference(const RenderGeometry& g, double chord_error_m)
    : impl_(std::make_unique<Impl>()), chord_error_m_(chord_error_m) {
  if (!(chord_error_m > 0 && chord_error_m <= 1e-3))
    throw std::invalid_argument("BulletRayReference: chord_error_m = " +
                                std::to_string(chord_error_m) + ", expected in (0, 1e-3] m");
  Impl& m = *impl_;
  for (int i = 0; i < static_cast<int>(g.primitives.size()); ++i) {
    const RenderPrimitive& p = g.primitives[i];
    m.labels.push_back(p.label);
    const btTransform X = Bt(p.X_WP);
    if (p.shape == PrimitiveShape::kSphere) m.AddSphere(p.radius_m, X, i);
    if (p.shape == PrimitiveShape::kCapsule)
      for (double s : {-0.5, 0.5})
        m.AddSphere(p.radius_m,
                    X * btTransform(btMatrix3x3::getIdentity(), btVector3(0, 0, s * p.length_m)),
                    i);
    if (p.shape == PrimitiveShape::kEllipsoid) {
      auto e = std::make_unique<Impl::Ellipsoid>();
      e->X_PW = p.X_WP.inverse();
      e->inv_semi_axes = p.semi_axes_m.cwiseInverse();
      e->object.setCollisionShape(&m.unit_sphere);
      e->object.setUserIndex(i);
      m.ellipsoids.push_back(std::move(e));
    }
    const Mesh mesh = MeshOf(p, chord_error_m);
    if (mesh.v.empty()) continue;
    auto tm = std::make_unique<btTriangleMesh>();  // 32-bit indices, double vertices
    for (size_t k = 0; k < mesh.v.size(); k += 3)
      tm->addTriangle(Bt(mesh.v[k]), Bt(mesh.v[k + 1]), Bt(mesh.v[k + 2]), false);
    triangles_ += static_cast<long>(mesh.v.size() / 3);
    auto shape = std::make_unique<btBvhTriangleMeshShape>(tm.get(), true);
    shape->setMargin(0);
    m.Add(shape.get(), X, i);
    m.meshes.push_back(std::move(tm));
    m.shapes.push_back(std::move(shape));
  }
  if (g.has_ground) {  // a square 2 km wide, facing up (Bullet culls btStaticPlaneShape as a back
                       // face from above)
    const double w = 1e3, z = g.ground_z_m;
    auto tm = std::make_unique<btTriangleMesh>();
    tm->addTriangle(btVector3(-w, -w, z), btVector3(w, -w, z), btVector3(w, w, z), false);
    tm->addTriangle(btVector3(-w, -w, z), btVector3(w, w, z), btVector3(-w, w, z), false);
    auto shape = std::make_unique<btBvhTriangleMeshShape>(tm.get(), true);
    shape->setMargin(0);
    m.Add(shape.get(), btTransform::getIdentity(), -2);
    m.meshes.push_back(std::move(tm));
    m.shapes.push_back(std::move(shape));
  }
  m.world.updateAabbs();
}

BulletRayReference::~BulletRayReference() = default;

BulletRayReference::Hit BulletRayReference::RayTest(const Eigen::Vector3d& from_W,
                                                    const Eigen::Vector3d& to_W) const {
  Impl& m = *impl_;
  btCollisionWorld::ClosestRayResultCallback cb(Bt(from_W), Bt(to_W));
  cb.m_flags |= btTriangleRaycastCallback::kF_FilterBackfaces;
  m.world.rayTest(Bt(from_W), Bt(to_W), cb);
  const btCollisionObject* closest = cb.hasHit() ? cb.m_collisionObject : nullptr;
  double fraction = cb.hasHit() ? cb.m_closestHitFraction : 1.0;
  for (const auto& e : m.ellipsoids) {
    const Eigen::Vector3d a = (e->X_PW * from_W).cwiseProduct(e->inv_semi_axes);
    const Eigen::Vector3d b = (e->X_PW * to_W).cwiseProduct(e->inv_semi_axes);
    // Skip what cannot be hit: the segment's line passes outside the unit sphere, or the
    // sphere lies wholly behind or beyond it (a conservative test; Bullet decides the rest).
    const Eigen::Vector3d d = b - a;
    const double s = std::clamp(-a.dot(d) / d.squaredNorm(), 0.0, 1.0);
    if ((a + s * d).squaredNorm() > 1.0001) continue;
    btCollisionWorld::ClosestRayResultCallback ecb(Bt(a), Bt(b));
    ecb.m_closestHitFraction = fraction;
    btCollisionWorld::rayTestSingle(btTransform(btMatrix3x3::getIdentity(), Bt(a)),
                                    btTransform(btMatrix3x3::getIdentity(), Bt(b)), &e->object,
                                    &m.unit_sphere, btTransform::getIdentity(), ecb);
    if (ecb.hasHit() && ecb.m_closestHitFraction < fraction) {
      fraction = ecb.m_closestHitFraction;
      closest = &e->object;
    }
  }
  Hit hit;
  if (closest == nullptr) return hit;
  hit.hit = true;
  hit.p_W = from_W + fraction * (to_W - from_W);
  hit.primitive = closest->getUserIndex();
  hit.label =
      hit.primitive >= 0 ? m.labels[hit.primitive] : InstanceLabel{-1, PartKind::kGround, -1};
  return hit;
}

}  // namespace cropsim::sim
