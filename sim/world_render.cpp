// sim::World's render export: the current Bullet state as plain RenderGeometry, and the
// per-ray Bullet query the camera benchmark compares against.
#include <cmath>

#include "core/error.h"
#include "sim/world_impl.h"

namespace cropsim::sim {
namespace {

constexpr double kWireRadius_m = 0.0015;  // the twine the plant is trained up

// Linear-RGB albedos: greens close enough that colour alone does not separate stem from
// leaf, fruits red to orange by ripeness, a grey arm and a darker gripper.
Material Mat(float r, float g, float b, float specular = 0) {
  Material m;
  m.rgb = Eigen::Vector3f(r, g, b);
  m.specular = specular;
  return m;
}
const Material kStemMat = Mat(0.18f, 0.40f, 0.10f), kLeafMat = Mat(0.14f, 0.42f, 0.09f),
               kPetioleMat = Mat(0.20f, 0.45f, 0.12f), kPeduncleMat = Mat(0.22f, 0.38f, 0.10f),
               kWireMat = Mat(0.75f, 0.75f, 0.70f), kArmMat = Mat(0.55f, 0.56f, 0.58f, 0.3f),
               kGripperMat = Mat(0.22f, 0.22f, 0.24f, 0.3f), kGroundMat = Mat(0.30f, 0.24f, 0.17f);

/// Ripeness in [0, 1] from the fruit's place (deterministic): red (1) to orange-yellow (0).
Material FruitMaterial(int plant, int fruit) {
  const uint32_t h = static_cast<uint32_t>(plant * 7919 + fruit * 104729) * 2654435761u;
  const float ripe = 0.55f + 0.45f * static_cast<float>(h >> 24) / 255.0f;
  return Mat(0.80f, 0.08f + 0.45f * (1 - ripe), 0.03f, 0.5f);
}

/// z axis of a primitive along x of the Bullet frame (btCylinderShapeX and friends).
Eigen::Isometry3d ZAlongX() {
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  return X;
}

/// A Bullet convex child shape as a primitive in its body frame; false for other shapes.
bool FromBulletShape(const btCollisionShape* shape, RenderPrimitive* out) {
  switch (shape->getShapeType()) {
    case BOX_SHAPE_PROXYTYPE: {
      out->shape = PrimitiveShape::kBox;
      out->half_extents_m = Ei(static_cast<const btBoxShape*>(shape)->getHalfExtentsWithMargin());
      return true;
    }
    case CYLINDER_SHAPE_PROXYTYPE: {
      const auto* c = static_cast<const btCylinderShape*>(shape);
      const btVector3 h = c->getHalfExtentsWithMargin();
      const int axis = c->getUpAxis();
      out->shape = PrimitiveShape::kCylinder;
      out->radius_m = h[(axis + 1) % 3];
      out->length_m = 2 * h[axis];
      if (axis == 0) out->X_WP = out->X_WP * ZAlongX();
      if (axis == 1)
        out->X_WP.linear() =
            out->X_WP.linear() *
            Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
      return true;
    }
    case CAPSULE_SHAPE_PROXYTYPE: {
      const auto* c = static_cast<const btCapsuleShape*>(shape);
      out->shape = PrimitiveShape::kCapsule;
      out->radius_m = c->getRadius();
      out->length_m = 2 * c->getHalfHeight();
      if (c->getUpAxis() == 0) out->X_WP = out->X_WP * ZAlongX();
      if (c->getUpAxis() == 1)
        out->X_WP.linear() =
            out->X_WP.linear() *
            Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
      return true;
    }
    case SPHERE_SHAPE_PROXYTYPE: {
      out->shape = PrimitiveShape::kSphere;
      out->radius_m = static_cast<const btSphereShape*>(shape)->getRadius();
      return true;
    }
    default:
      return false;
  }
}

}  // namespace

RenderGeometry World::ExportRenderGeometry() const {
  const Impl& m = *impl_;
  RenderGeometry g;
  g.has_ground = true;
  g.ground_z_m = m.scene.ground_z_m;
  g.ground_material = kGroundMat;
  auto add = [&](const RenderPrimitive& prim) { g.primitives.push_back(prim); };
  for (int p = 0; p < static_cast<int>(m.plants.size()); ++p) {
    const Impl::PlantBodies& pb = m.plants[p];
    const PlantSpec& spec = m.scene.plants[p];
    for (int i = 0; i < static_cast<int>(pb.stem.size()); ++i) {
      RenderPrimitive prim;
      prim.X_WP = Ei(pb.stem[i]->getWorldTransform());
      FromBulletShape(pb.stem[i]->getCollisionShape(), &prim);
      prim.label = {p, PartKind::kStem, i};
      prim.material = kStemMat;
      add(prim);
    }
    for (int l = 0; l < static_cast<int>(pb.leaves.size()); ++l) {
      const Eigen::Isometry3d X_WL = Ei(pb.leaves[l]->getWorldTransform());
      const auto* compound = static_cast<const btCompoundShape*>(pb.leaves[l]->getCollisionShape());
      RenderPrimitive petiole;
      petiole.X_WP = X_WL * Ei(compound->getChildTransform(0));
      FromBulletShape(compound->getChildShape(0), &petiole);
      petiole.label = {p, PartKind::kPetiole, l};
      petiole.material = kPetioleMat;
      add(petiole);
      // The blade: Bullet's box (length along x, width along y), drawn as a flat lanceolate
      // outline in its mid-plane from the petiole end.
      const auto* box = static_cast<const btBoxShape*>(compound->getChildShape(1));
      const Eigen::Vector3d half = Ei(box->getHalfExtentsWithMargin());
      RenderPrimitive blade;
      blade.shape = PrimitiveShape::kLeafBlade;
      blade.X_WP = X_WL * Ei(compound->getChildTransform(1));
      blade.X_WP.translation() -= half.x() * blade.X_WP.linear().col(0);
      blade.length_m = 2 * half.x();
      blade.width_m = 2 * half.y();
      blade.label = {p, PartKind::kLeaf, l};
      blade.material = kLeafMat;
      add(blade);
    }
    for (int f = 0; f < static_cast<int>(pb.fruits.size()); ++f) {
      const Eigen::Isometry3d X_WF = Ei(pb.fruits[f]->getWorldTransform());
      const auto* compound = static_cast<const btCompoundShape*>(pb.fruits[f]->getCollisionShape());
      RenderPrimitive body;
      body.shape = PrimitiveShape::kEllipsoid;
      body.X_WP = X_WF * Ei(compound->getChildTransform(0));
      body.semi_axes_m = Ei(compound->getChildShape(0)->getLocalScaling());
      body.label = {p, PartKind::kFruit, f};
      body.material = FruitMaterial(p, f);
      add(body);
      if (compound->getNumChildShapes() > 1) {
        RenderPrimitive peduncle;
        peduncle.X_WP = X_WF * Ei(compound->getChildTransform(1));
        FromBulletShape(compound->getChildShape(1), &peduncle);
        peduncle.label = {p, PartKind::kPeduncle, f};
        peduncle.material = kPeduncleMat;
        add(peduncle);
      }
    }
    // The support wire (static; not a Bullet body): through the clips the stem is tied at,
    // then straight up 0.3 m above the head towards the overhead wire.
    std::vector<Eigen::Vector3d> pts;
    for (double z : spec.wire_pin_z_m) pts.push_back(m.scene.StemAxisAt(p, z));
    if (!pts.empty()) pts.push_back(pts.back() + Eigen::Vector3d(0, 0, 0.3));
    for (size_t i = 0; i + 1 < pts.size(); ++i) {
      const Eigen::Vector3d axis = pts[i + 1] - pts[i];
      if (axis.norm() < 1e-6) continue;
      RenderPrimitive wire;
      wire.shape = PrimitiveShape::kCylinder;
      wire.X_WP.translation() = 0.5 * (pts[i] + pts[i + 1]);
      wire.X_WP.linear() =
          Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), axis).toRotationMatrix();
      wire.radius_m = kWireRadius_m;
      wire.length_m = axis.norm();
      wire.label = {-1, PartKind::kWire, p};
      wire.material = kWireMat;
      add(wire);
    }
  }
  const int last_frame = m.robot.dof();
  for (const auto& col : m.colliders) {
    const Eigen::Isometry3d X_WC = Ei(col->getWorldTransform());
    const auto* compound = static_cast<const btCompoundShape*>(col->getCollisionShape());
    const int frame = col->getUserIndex3();
    for (int c = 0; c < compound->getNumChildShapes(); ++c) {
      RenderPrimitive prim;
      prim.X_WP = X_WC * Ei(compound->getChildTransform(c));
      if (!FromBulletShape(compound->getChildShape(c), &prim)) continue;
      const bool gripper = frame == last_frame;
      prim.label = {-1, gripper ? PartKind::kGripper : PartKind::kArm, frame};
      prim.material = gripper ? kGripperMat : kArmMat;
      add(prim);
    }
  }
  if (m.probe) {
    RenderPrimitive prim;
    prim.X_WP = Ei(m.probe->getWorldTransform());
    FromBulletShape(m.probe->getCollisionShape(), &prim);
    prim.label = {-1, PartKind::kArm, -1};
    prim.material = kArmMat;
    add(prim);
  }
  return g;
}

Eigen::Isometry3d World::LinkPoseW(const std::string& link) const {
  ForwardKinematics(impl_->robot, JointPositions(), &impl_->data);
  return impl_->scene.X_WB * LinkPose(impl_->robot, impl_->data, link);
}

World::RayHit World::RayTest(const Eigen::Vector3d& from_W, const Eigen::Vector3d& to_W) const {
  btCollisionWorld::ClosestRayResultCallback cb(Bt(from_W), Bt(to_W));
  impl_->world->rayTest(Bt(from_W), Bt(to_W), cb);
  RayHit hit;
  if (!cb.hasHit()) return hit;
  hit.hit = true;
  hit.p_W = Ei(cb.m_hitPointWorld);
  const btCollisionObject* o = cb.m_collisionObject;
  const int i2 = o->getUserIndex2(), i3 = o->getUserIndex3();
  hit.margin_m = o->getUserIndex() == kGround ? 0.0
                 : o->getUserIndex() == kArm  ? kArmMargin_m
                                              : kPlantMargin_m;
  switch (o->getUserIndex()) {
    case kGround:
      hit.label = {-1, PartKind::kGround, -1};
      break;
    case kStem:
      hit.label = {i2, PartKind::kStem, i3};
      break;
    case kLeaf:
      hit.label = {i2, PartKind::kLeaf, i3};
      break;
    case kFruit:
      hit.label = {i2, PartKind::kFruit, i3};
      break;
    case kArm:
      hit.label = {-1, i3 == impl_->robot.dof() ? PartKind::kGripper : PartKind::kArm, i3};
      break;
    default:
      hit.label = {-1, PartKind::kArm, -1};
  }
  return hit;
}

}  // namespace cropsim::sim
