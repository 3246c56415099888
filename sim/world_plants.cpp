#include <sstream>

#include "sim/world_impl.h"

namespace cropsim::sim {

PlantJoint* World::Impl::AddSpringJoint(btRigidBody* part, btRigidBody* base,
                                        const Eigen::Isometry3d& X_WC, double k, double c,
                                        int iterations) {
  const btTransform T_WC = Bt(X_WC);
  auto j = std::make_unique<PlantJoint>(*part, base, *anchor, T_WC);
  std::array<bool, 3> implicit{false, false, false};
  if (options.implicit_springs) implicit = j->SetImplicitSpring(k, c, dt);
  if (!implicit[0] || !implicit[1] || !implicit[2]) {
    PlantSpring spring;
    for (int i = 0; i < 3; ++i) spring.axes[i] = !implicit[i];
    spring.a = base;
    spring.b = part;
    spring.q_AC = base ? base->getOrientation().inverse() * T_WC.getRotation() : T_WC.getRotation();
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

void World::Impl::BuildPlant(int p) {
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
    pb.stem_joints.push_back(AddSpringJoint(
        body, i == 0 ? nullptr : pb.stem.back(), X_WJ, plant.stem_stiffness_Nm_per_rad,
        Damping(plant.stem_damping_ratio, plant.stem_stiffness_Nm_per_rad, inertia),
        options.plant_solver_iterations));
    pb.stem.push_back(body);
  }
  // Clips to the support wire: the plant hangs from them (a point lock each).
  for (double z : plant.wire_pin_z_m) {
    int i = 0;
    while (i + 1 < n_seg && plant.stem[i].p_W_top.z() < z) ++i;
    btTransform T_WP = btTransform::getIdentity();
    T_WP.setOrigin(Bt(scene.StemAxisAt(p, z)));
    auto pin = std::make_unique<PlantJoint>(*pb.stem[i], nullptr, *anchor, T_WP);
    if (plant.wire_stiffness_N_per_m > 0) {
      // Damping from the plant's mass shared out over its clips.
      double m = 0;
      for (const auto& s : plant.stem) m += s.mass_kg;
      for (const auto& f : plant.fruits) m += f.mass_kg;
      for (const auto& l : plant.leaves) m += l.mass_kg;
      m /= static_cast<double>(plant.wire_pin_z_m.size());
      const double k = plant.wire_stiffness_N_per_m;
      pin->SetHorizontalPointSpring(k, 2 * plant.wire_damping_ratio * std::sqrt(k * m), dt);
    }
    pin->setOverrideNumSolverIterations(options.plant_solver_iterations);
    world->addConstraint(pin.get(), true);
    joints.push_back(std::move(pin));
  }
  for (int l = 0; l < static_cast<int>(plant.leaves.size()); ++l)
    pb.leaves.push_back(BuildLeaf(p, l, &pb));
  for (int f = 0; f < static_cast<int>(plant.fruits.size()); ++f) BuildFruit(p, f, &pb);
  for (size_t j = first_joint; j < joints.size(); ++j) pb.joints.push_back(joints[j].get());
  std::vector<btRigidBody*> parts = pb.stem;
  parts.insert(parts.end(), pb.leaves.begin(), pb.leaves.end());
  parts.insert(parts.end(), pb.fruits.begin(), pb.fruits.end());
  tree_solvers.emplace_back(parts, pb.joints);
  plants.push_back(std::move(pb));
}

btRigidBody* World::Impl::BuildLeaf(int p, int l, PlantBodies* pb) {
  const LeafSpec& leaf = scene.plants[p].leaves[l];
  const Eigen::Isometry3d X_WH = LeafRestFrame(leaf);  // hinge frame, x along the petiole
  const double s_com = leaf.petiole_length_m + 0.5 * leaf.blade_length_m;
  auto* compound = MakeShape<btCompoundShape>(kPlantMargin_m);
  auto* petiole = MakeShape<btCylinderShapeX>(
      kPlantMargin_m,
      btVector3(0.5 * leaf.petiole_length_m, leaf.petiole_radius_m, leaf.petiole_radius_m));
  auto* blade = MakeShape<btBoxShape>(
      kPlantMargin_m,
      btVector3(0.5 * leaf.blade_length_m, 0.5 * leaf.blade_width_m, 0.5 * leaf.blade_thickness_m));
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
  pb->leaf_joints.push_back(
      AddSpringJoint(body, pb->stem[leaf.segment], X_WH, k,
                     Damping(leaf.damping_ratio, k, inertia.y() + m * s_com * s_com),
                     options.leaf_solver_iterations));
  return body;
}

void World::Impl::BuildFruit(int p, int f, PlantBodies* pb) {
  const FruitSpec& fruit = scene.plants[p].fruits[f];
  auto* compound = MakeShape<btCompoundShape>(kPlantMargin_m);
  const btVector3 origin(0, 0, 0);
  const btScalar unit_radius = 1.0;
  auto* body_shape = MakeShape<SingleSphereShape>(kPlantMargin_m, &origin, &unit_radius, 1);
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
        kPlantMargin_m, btVector3(0.5 * fruit.peduncle_diameter_m, 0.5 * fruit.peduncle_diameter_m,
                                  0.5 * ped.norm()));
    Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
    X.translation() = top + 0.5 * ped;
    X.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), ped).toRotationMatrix();
    peduncle->setUserIndex(kShapePeduncle);
    compound->addChildShape(Bt(X), peduncle);
  }
  const double m = fruit.mass_kg;
  const Eigen::Vector3d inertia(m * (a * a + c * c) / 5, m * (a * a + c * c) / 5,
                                2 * m * a * a / 5);
  Eigen::Isometry3d X_WF = Eigen::Isometry3d::Identity();
  X_WF.translation() = fruit.p_W_center;
  btRigidBody* body = AddBody(m, inertia, compound, X_WF, kFruit, p, f);
  body->setSpinningFriction(kFruitSpinningFriction);  // meets only the jaws' (others have 0)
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

Eigen::Isometry3d World::Impl::LeafRestFrame(const LeafSpec& leaf) {
  const Eigen::Vector3d u(std::cos(leaf.azimuth_rad), std::sin(leaf.azimuth_rad), 0);
  const Eigen::Vector3d x =
      std::cos(leaf.pitch_down_rad) * u - std::sin(leaf.pitch_down_rad) * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d y(-u.y(), u.x(), 0);
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear().col(0) = x;
  X.linear().col(1) = y;
  X.linear().col(2) = x.cross(y);
  X.translation() = leaf.p_W_attach;
  return X;
}

}  // namespace cropsim::sim
