// sim::World's render export: the current Bullet state as plain RenderGeometry, and the
// per-ray Bullet query the camera benchmark compares against.
#include <cmath>

#include <algorithm>

#include "core/error.h"
#include "core/random.h"
#include "sim/world_impl.h"

namespace cropsim::sim {
namespace {

constexpr double kWireRadius_m = 0.0015;  // the twine the plant is trained up

// Linear-RGB albedos: greens close enough that colour alone does not separate stem from
// leaf, fruits red to orange by ripeness, a grey arm and a darker gripper.
// The 850 nm albedo (what the D4xx sees): green tissue reflects about half of the near
// infrared (the "red edge": leaves ~0.5, stems a little less), pepper skin more, white twine
// most; a grey arm, a black gripper and soil little (docs/sensors.md; typical values, not
// measured on these crops).
Material Mat(float r, float g, float b, float specular, float ir_albedo) {
  Material m;
  m.rgb = Eigen::Vector3f(r, g, b);
  m.specular = specular;
  m.ir_albedo = ir_albedo;
  return m;
}
const Material kStemMat = Mat(0.18f, 0.40f, 0.10f, 0, 0.42f),
               kLeafMat = Mat(0.14f, 0.42f, 0.09f, 0, 0.50f),
               kPetioleMat = Mat(0.20f, 0.45f, 0.12f, 0, 0.45f),
               kPeduncleMat = Mat(0.22f, 0.38f, 0.10f, 0, 0.42f),
               kWireMat = Mat(0.75f, 0.75f, 0.70f, 0, 0.70f),
               kArmMat = Mat(0.55f, 0.56f, 0.58f, 0.3f, 0.45f),
               kGripperMat = Mat(0.22f, 0.22f, 0.24f, 0.3f, 0.10f),
               kGroundMat = Mat(0.30f, 0.24f, 0.17f, 0, 0.30f);

/// Ripeness in [0, 1] from the fruit's place (deterministic): red (1) to orange-yellow (0).
Material FruitMaterial(int plant, int fruit) {
  const uint32_t h = static_cast<uint32_t>(plant * 7919 + fruit * 104729) * 2654435761u;
  const float ripe = 0.55f + 0.45f * static_cast<float>(h >> 24) / 255.0f;
  return Mat(0.80f, 0.08f + 0.45f * (1 - ripe), 0.03f, 0.5f, 0.60f);
}

/// One plant's look, drawn from the scene's appearance seed (docs/sensors.md "Appearance"):
/// greens of ±15 % per channel and brightness, a texture per part (amplitude 0.1–0.35,
/// lattice 2–8 mm), fruit red, orange or yellow with a shine of 0.2–0.8, and unripe green
/// fruit above the lowest two (peppers ripen from the bottom up). Seed 0: the fixed look.
struct PlantLook {
  Material stem = kStemMat, leaf = kLeafMat, petiole = kPetioleMat, peduncle = kPeduncleMat;
  uint64_t seed = 0;
};

Material Varied(const Material& base, Rng& rng) {
  Material m = base;
  const float bright = static_cast<float>(rng.Uniform(0.8, 1.2));
  for (int c = 0; c < 3; ++c)
    m.rgb[c] =
        std::clamp(base.rgb[c] * bright * static_cast<float>(rng.Uniform(0.85, 1.15)), 0.0f, 1.0f);
  m.ir_albedo = std::clamp(base.ir_albedo * static_cast<float>(rng.Uniform(0.85, 1.15)), 0.f, 1.f);
  m.texture_amplitude = static_cast<float>(rng.Uniform(0.1, 0.35));
  m.texture_scale_m = static_cast<float>(rng.Uniform(0.002, 0.008));
  m.texture_seed = static_cast<uint32_t>(rng.NextU64());
  return m;
}

PlantLook LookOf(uint64_t appearance_seed, int plant) {
  PlantLook look;
  if (appearance_seed == 0) return look;
  look.seed = DeriveSeed(appearance_seed, "plant", static_cast<uint64_t>(plant));
  Rng rng(look.seed);
  look.stem = Varied(kStemMat, rng);
  look.leaf = Varied(kLeafMat, rng);
  look.petiole = Varied(kPetioleMat, rng);
  look.peduncle = Varied(kPeduncleMat, rng);
  return look;
}

Material VariedFruit(const SceneSpec& scene, const PlantLook& look, int plant, int fruit) {
  if (look.seed == 0) return FruitMaterial(plant, fruit);
  // The ripeness comes first in the fruit's draw (core: the target choice reads it too); the
  // rest of the draw continues after it.
  const FruitRipeness ripeness = FruitRipenessOf(scene, {plant, fruit});
  Rng rng(DeriveSeed(look.seed, "fruit", static_cast<uint64_t>(fruit)));
  for (int k = 0; k < (fruit >= 2 ? 2 : 1); ++k) rng.Uniform(0, 1);
  Material m;
  if (ripeness.unripe)
    m = Mat(0.12f, 0.38f, 0.07f, 0, 0.55f);  // unripe: green like the leaves, as in the field
  else
    m = Mat(0.80f, static_cast<float>(0.06 + 0.55 * (1 - ripeness.shade)), 0.03f, 0, 0.60f);
  m.specular = static_cast<float>(rng.Uniform(0.2, 0.8));
  m.texture_amplitude = static_cast<float>(rng.Uniform(0.03, 0.12));  // smooth, waxy skin
  m.texture_scale_m = 0.01f;
  m.texture_seed = static_cast<uint32_t>(rng.NextU64());
  return m;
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

/// The sun: 25–70° high from any side, 0.3–0.8 strong, drawn from the appearance seed (0: the
/// fixed default of RenderGeometry).
void DrawSun(uint64_t appearance_seed, RenderGeometry* g) {
  if (appearance_seed == 0) return;
  Rng sun(DeriveSeed(appearance_seed, "sun"));
  const double elevation = sun.Uniform(25, 70) * M_PI / 180, azimuth = sun.Uniform(0, 2 * M_PI);
  g->sun_direction_W =
      Eigen::Vector3d(std::cos(elevation) * std::cos(azimuth),
                      std::cos(elevation) * std::sin(azimuth), std::sin(elevation));
  g->sun_level = sun.Uniform(0.3, 0.8);
}

/// Plant p's stem segments.
void AddStems(const std::vector<btRigidBody*>& stem, int p, const PlantLook& look,
              std::vector<RenderPrimitive>* out) {
  for (int i = 0; i < static_cast<int>(stem.size()); ++i) {
    RenderPrimitive prim;
    prim.X_WP = Ei(stem[i]->getWorldTransform());
    FromBulletShape(stem[i]->getCollisionShape(), &prim);
    prim.label = {p, PartKind::kStem, i};
    prim.material = look.stem;
    out->push_back(prim);
  }
}

/// Plant p's leaves: petiole and blade of each.
void AddLeaves(const std::vector<btRigidBody*>& leaves, int p, const PlantLook& look,
               std::vector<RenderPrimitive>* out) {
  for (int l = 0; l < static_cast<int>(leaves.size()); ++l) {
    const Eigen::Isometry3d X_WL = Ei(leaves[l]->getWorldTransform());
    const auto* compound = static_cast<const btCompoundShape*>(leaves[l]->getCollisionShape());
    RenderPrimitive petiole;
    petiole.X_WP = X_WL * Ei(compound->getChildTransform(0));
    FromBulletShape(compound->getChildShape(0), &petiole);
    petiole.label = {p, PartKind::kPetiole, l};
    petiole.material = look.petiole;
    out->push_back(petiole);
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
    blade.material = look.leaf;
    out->push_back(blade);
  }
}

/// Plant p's fruits: the body and, while attached, the peduncle.
void AddFruits(const SceneSpec& scene, const std::vector<btRigidBody*>& fruits, int p,
               const PlantLook& look, std::vector<RenderPrimitive>* out) {
  for (int f = 0; f < static_cast<int>(fruits.size()); ++f) {
    const Eigen::Isometry3d X_WF = Ei(fruits[f]->getWorldTransform());
    const auto* compound = static_cast<const btCompoundShape*>(fruits[f]->getCollisionShape());
    RenderPrimitive body;
    body.shape = PrimitiveShape::kEllipsoid;
    body.X_WP = X_WF * Ei(compound->getChildTransform(0));
    body.semi_axes_m = Ei(compound->getChildShape(0)->getLocalScaling());
    body.label = {p, PartKind::kFruit, f};
    body.material = VariedFruit(scene, look, p, f);
    out->push_back(body);
    if (compound->getNumChildShapes() > 1) {
      RenderPrimitive peduncle;
      peduncle.X_WP = X_WF * Ei(compound->getChildTransform(1));
      FromBulletShape(compound->getChildShape(1), &peduncle);
      peduncle.label = {p, PartKind::kPeduncle, f};
      peduncle.material = look.peduncle;
      out->push_back(peduncle);
    }
  }
}

/// Plant p's support wire (static; not a Bullet body): through the clips the stem is tied
/// at, then straight up 0.3 m above the head towards the overhead wire.
void AddSupportWire(const SceneSpec& scene, int p, std::vector<RenderPrimitive>* out) {
  std::vector<Eigen::Vector3d> pts;
  for (double z : scene.plants[p].wire_pin_z_m) pts.push_back(scene.StemAxisAt(p, z));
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
    out->push_back(wire);
  }
}

/// The arm's link colliders' shapes; the frame last_frame's are the gripper.
void AddArm(const std::vector<std::unique_ptr<btMultiBodyLinkCollider>>& colliders, int last_frame,
            std::vector<RenderPrimitive>* out) {
  for (const auto& col : colliders) {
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
      out->push_back(prim);
    }
  }
}

}  // namespace

RenderGeometry World::ExportRenderGeometry() const {
  const Impl& m = *impl_;
  RenderGeometry g;
  g.has_ground = true;
  g.ground_z_m = m.scene.ground_z_m;
  g.ground_material = kGroundMat;
  DrawSun(m.scene.appearance_seed, &g);
  for (int p = 0; p < static_cast<int>(m.plants.size()); ++p) {
    const Impl::PlantBodies& pb = m.plants[p];
    const PlantLook look = LookOf(m.scene.appearance_seed, p);
    AddStems(pb.stem, p, look, &g.primitives);
    AddLeaves(pb.leaves, p, look, &g.primitives);
    AddFruits(m.scene, pb.fruits, p, look, &g.primitives);
    AddSupportWire(m.scene, p, &g.primitives);
  }
  AddArm(m.colliders, m.robot.dof(), &g.primitives);
  if (m.probe) {
    RenderPrimitive prim;
    prim.X_WP = Ei(m.probe->getWorldTransform());
    FromBulletShape(m.probe->getCollisionShape(), &prim);
    prim.label = {-1, PartKind::kArm, -1};
    prim.material = kArmMat;
    g.primitives.push_back(prim);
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
