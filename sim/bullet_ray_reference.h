#pragma once
/// sim::BulletRayReference: a btCollisionWorld built from RenderGeometry, so that the depth
/// camera can be checked against Bullet's own ray test on exactly the geometry it renders
/// (the simulation's world differs in shape: rounded margins, a scaled multi-sphere for the
/// fruit, a 2 mm box for the leaf; see World::RayTest).
///
/// Bullet's ray test against a convex shape is a GJK cast. Measured here (margin 0, 20 000
/// random rays each): btSphereShape within 1e-5 m of the sphere; but capsules, cylinders and
/// boxes get hits centimetres to metres off the surface (the subsimplex cast, Bullet's
/// default), or 1 mm (capsules) to 2 cm off with most boxes missed (kF_UseGjkConvexCastRaytest).
/// Its ray test against a triangle mesh is an exact ray–plane intersection (in double precision
/// here). So each primitive becomes what Bullet intersects exactly:
///   sphere     btSphereShape;
///   ellipsoid  the unit btSphereShape, the ray mapped into the ellipsoid's scaled frame (an
///              affine map keeps the hit's fraction along the ray);
///   capsule    two btSphereShape ends and a tube mesh;
///   cylinder   a tube mesh with its end discs;
///   box        12 triangles; leaf blade: its outline at 256 stations, both windings;
///   ground     a 2 km square of two triangles.
/// Tubes are prisms inscribed in the cylinder with sagitta ≤ `chord_error_m`: the only
/// approximation of depth (an error ≤ chord_error_m / cos θ at incidence θ); the polygonal
/// outlines of discs and blades move silhouettes within their plane, never depth. Back faces are
/// filtered, as the renderer counts entering hits only.
#include <Eigen/Geometry>
#include <memory>

#include "core/render_geometry.h"

namespace cropsim::sim {

class BulletRayReference {
 public:
  /// Throws std::invalid_argument if chord_error_m is not in (0, 1e-3].
  explicit BulletRayReference(const RenderGeometry& geometry, double chord_error_m = 1e-6);
  ~BulletRayReference();
  BulletRayReference(const BulletRayReference&) = delete;
  BulletRayReference& operator=(const BulletRayReference&) = delete;

  struct Hit {
    bool hit = false;
    Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
    /// The primitive hit (index into geometry.primitives), −2 for the ground, −1 for none.
    int primitive = -1;
    InstanceLabel label;
  };
  /// Bullet's btCollisionWorld::rayTest (closest hit) from from_W to to_W.
  Hit RayTest(const Eigen::Vector3d& from_W, const Eigen::Vector3d& to_W) const;

  /// The bound on the distance between a tube mesh and its cylinder [m].
  double chord_error_m() const { return chord_error_m_; }
  /// Triangles in all meshes.
  long triangles() const { return triangles_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  double chord_error_m_;
  long triangles_ = 0;
};

}  // namespace cropsim::sim
