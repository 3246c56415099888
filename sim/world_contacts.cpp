#include <numbers>
#include <sstream>

#include "sim/world_impl.h"

namespace cropsim::sim {

const char* ContactCategoryName(ContactCategory c) { return NameOf(kContactCategoryNames, c); }

int World::Impl::Category(const btCollisionObject* other, const btCollisionObject* self_arm) const {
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

void World::Impl::RecordContacts() {
  std::array<double, kContactCategoryCount> impulse{}, strongest{};
  std::array<int, kContactCategoryCount> strongest_frame{};
  std::array<bool, kContactCategoryCount> strongest_finger{};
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
    if (cat == static_cast<int>(ContactCategory::kLeaves)) {
      const auto* leaf = static_cast<const btRigidBody*>(a->getUserIndex() == kLeaf ? a : b);
      const bool known = std::any_of(touched_leaves.begin(), touched_leaves.end(),
                                     [&](const TouchedLeaf& t) { return t.body == leaf; });
      if (!known) {
        const LeafSpec& spec = scene.plants[leaf->getUserIndex2()].leaves[leaf->getUserIndex3()];
        touched_leaves.push_back({leaf,
                                  std::numbers::pi / 4 * spec.blade_length_m * spec.blade_width_m,
                                  leaf->getCenterOfMassPosition(), 0.0});
      }
    }
    impulse[cat] += sum;
    if (sum > strongest[cat]) {
      strongest[cat] = sum;
      strongest_frame[cat] = arm_part->getUserIndex3();
      const auto* link = btMultiBodyLinkCollider::upcast(arm_part);
      strongest_finger[cat] = link && link->m_link >= robot.dof();  // the jaws follow the chain
    }
  }
  for (auto& t : touched_leaves)  // the blade's centre is the leaf body's centre of mass
    t.displacement_m =
        std::max(t.displacement_m,
                 static_cast<double>((t.body->getCenterOfMassPosition() - t.p_W_first).length()));
  const int gap_steps = std::max(1, static_cast<int>(std::lround(kContactEpisodeGap_s / dt)));
  for (int c = 0; c < kContactCategoryCount; ++c) {
    ContactStats& s = contacts[c];
    s.step_force_N = impulse[c] / dt;
    s.step_frame = impulse[c] > 0 ? strongest_frame[c] : -1;
    s.step_on_finger = impulse[c] > 0 && strongest_finger[c];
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
      s.peak_on_finger = strongest_finger[c];
    }
  }
}

std::vector<ArmContact> World::ArmContacts() const {
  const Impl& m = *impl_;
  std::vector<ArmContact> out;
  for (int i = 0; i < m.dispatcher.getNumManifolds(); ++i) {
    const btPersistentManifold* pm = m.dispatcher.getManifoldByIndexInternal(i);
    const btCollisionObject* a = pm->getBody0();
    const btCollisionObject* b = pm->getBody1();
    const bool a_arm = a->getUserIndex() == kArm;
    if (!a_arm && b->getUserIndex() != kArm) continue;
    const int cat = a_arm ? m.Category(b, a) : m.Category(a, b);
    if (cat < 0) continue;
    double sum = 0;
    btVector3 p(0, 0, 0);
    for (int k = 0; k < pm->getNumContacts(); ++k) {
      const btManifoldPoint& pt = pm->getContactPoint(k);
      sum += pt.getAppliedImpulse();
      p += pt.getPositionWorldOnB() * pt.getAppliedImpulse();
    }
    if (sum <= 0) continue;
    out.push_back({Ei(btTransform(btQuaternion::getIdentity(), p / sum)).translation(), sum / m.dt,
                   static_cast<ContactCategory>(cat), (a_arm ? a : b)->getUserIndex3()});
  }
  return out;
}

std::pair<long, long> World::NarrowphaseCounts() const {
  const NarrowphaseTally& c = impl_->narrowphase.counts;
  return {c.gjk_runs, c.skipped};
}

bool World::Impl::MarkJointPath(int p, const btCollisionObject* a, const btCollisionObject* b,
                                std::vector<PlantJoint*>* on) const {
  const PlantBodies& pb = plants[p];
  const PlantSpec& spec = scene.plants[p];
  // Only a leaf's contacts: a light sprung blade on a fruit changes the joints little. A
  // fruit against its stem or a sibling fruit puts its weight on a light segment whose
  // torque needs the stem's joints (such a fruit never came to rest on the path alone).
  if (a->getUserIndex() != kLeaf && b->getUserIndex() != kLeaf) return false;
  int lo = static_cast<int>(pb.stem.size()), hi = -1;
  for (const btCollisionObject* o : {a, b}) {
    const int i = o->getUserIndex3();
    int segment = i;
    if (o->getUserIndex() == kLeaf) {
      segment = spec.leaves[i].segment;
      on->push_back(pb.leaf_joints[i]);
    } else if (o->getUserIndex() == kFruit) {
      PlantJoint* peduncle = pb.peduncles[i];
      if (!peduncle || !peduncle->isEnabled()) return false;
      segment = spec.fruits[i].segment;
      on->push_back(peduncle);
    }
    lo = std::min(lo, segment);
    hi = std::max(hi, segment);
  }
  // Stem joint s holds segment s on segment s − 1.
  for (int s = lo + 1; s <= hi; ++s) on->push_back(pb.stem_joints[s]);
  return true;
}

void World::Impl::PredictPlantJoints() {
  std::vector<char> engaged(plants.size(), 0);
  // This step's contact points (the narrowphase has run) with the ground, the arm, the probe
  // or another plant engage the whole plant, and so does one within the plant with a part
  // off its tree (a cut fruit); then the other contacts within a plant not engaged keep
  // their paths. A plant the arm is only near needs no rows: a touch is seen in its step.
  path_joints.clear();
  const int n = dispatcher.getNumManifolds();
  for (int i = 0; i < n; ++i) {
    const btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
    if (m->getNumContacts() == 0) continue;
    const int pa = PlantOf(m->getBody0()), pb = PlantOf(m->getBody1());
    if (pa >= 0 && pa == pb) {
      if (!engaged[pa] && !MarkJointPath(pa, m->getBody0(), m->getBody1(), &path_joints))
        engaged[pa] = 1;
      continue;
    }
    if (pa >= 0) engaged[pa] = 1;
    if (pb >= 0) engaged[pb] = 1;
  }
  path_joints.clear();
  for (int i = 0; i < n; ++i) {
    const btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
    if (m->getNumContacts() == 0) continue;
    const int p = PlantOf(m->getBody0());
    if (p >= 0 && p == PlantOf(m->getBody1()) && !engaged[p])
      MarkJointPath(p, m->getBody0(), m->getBody1(), &path_joints);
  }
  const btScalar erp = world->getSolverInfo().m_erp;
  for (size_t p = 0; p < plants.size(); ++p) {
    const bool predicted = tree_solvers[p].Predict(dt, erp);
    for (PlantJoint* j : plants[p].joints) j->SetSolverRows(!predicted || engaged[p]);
  }
  for (PlantJoint* j : path_joints) j->SetSolverRows(true);
}

void World::Impl::SleepRestingPlants() {
  auto resting = [](const btRigidBody* b) {
    return b->getActivationState() == WANTS_DEACTIVATION &&
           b->getDeactivationTime() > gDeactivationTime;
  };
  // A fruit cut or broken off is no longer a part of its plant: it neither keeps the plant
  // awake by moving (a harvested fruit carried in the jaws kept the lab plant awake through
  // the carry) nor sleeps with it, and a contact of the plant with it is a contact with
  // something else.
  auto attached = [&](const PlantBodies& pb, size_t f) {
    return pb.peduncles[f] && pb.peduncles[f]->isEnabled();
  };
  auto detached = [&](const btCollisionObject* o) {
    return o->getUserIndex() == kFruit && !attached(plants[o->getUserIndex2()], o->getUserIndex3());
  };
  std::vector<char> candidate(plants.size(), 0);
  bool any = false;
  for (size_t p = 0; p < plants.size(); ++p) {
    const PlantBodies& pb = plants[p];
    if (!pb.stem[0]->isActive() || pb.stem[0]->getActivationState() == DISABLE_DEACTIVATION)
      continue;
    bool rest = std::all_of(pb.stem.begin(), pb.stem.end(), resting);
    for (size_t f = 0; f < pb.fruits.size() && rest; ++f)
      rest = !attached(pb, f) || resting(pb.fruits[f]);
    const bool pulled = pull_fruit.valid() && pull_fruit.plant == static_cast<int>(p) &&
                        pull_force.squaredNorm() > 0 &&
                        attached(pb, static_cast<size_t>(pull_fruit.fruit));
    const bool held = grasped.valid() && grasped.plant == static_cast<int>(p) &&
                      attached(pb, static_cast<size_t>(grasped.fruit));
    if (pulled || held) rest = false;
    candidate[p] = rest;
    any = any || rest;
  }
  if (!any) return;
  for (int i = 0; i < dispatcher.getNumManifolds(); ++i) {
    const btPersistentManifold* m = dispatcher.getManifoldByIndexInternal(i);
    if (m->getNumContacts() == 0) continue;
    const btCollisionObject* a = m->getBody0();
    const btCollisionObject* b = m->getBody1();
    const int pa = PlantOf(a), pb = PlantOf(b);
    const bool foreign = pa != pb || detached(a) != detached(b);
    if (!foreign) continue;  // within the plant (or neither is a plant part)
    if (a->getUserIndex() == kGround || b->getUserIndex() == kGround) continue;  // it never moves
    if (pa >= 0 && !detached(a)) candidate[pa] = 0;
    if (pb >= 0 && !detached(b)) candidate[pb] = 0;
  }
  for (size_t p = 0; p < plants.size(); ++p) {
    if (!candidate[p]) continue;
    const PlantBodies& pb = plants[p];
    auto sleep = [](btRigidBody* b) {
      b->setLinearVelocity(btVector3(0, 0, 0));
      b->setAngularVelocity(btVector3(0, 0, 0));
      b->setActivationState(ISLAND_SLEEPING);
    };
    for (const auto* list : {&pb.stem, &pb.leaves})
      for (btRigidBody* b : *list) sleep(b);
    for (size_t f = 0; f < pb.fruits.size(); ++f)
      if (attached(pb, f)) sleep(pb.fruits[f]);
  }
}

void World::Impl::BreakOverloadedPeduncles() {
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

void World::Impl::CheckDivergence() {
  double kinetic = 0;
  for (const auto& b : bodies) {
    // A sleeping body has zero velocity and the pose it had when it was last checked.
    if (b->getInvMass() == 0 || !b->isActive()) continue;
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
        diverged =
            "NaN in arm joint " +
            (i < robot.dof() ? robot.joints[i].name : "jaw " + std::to_string(i - robot.dof()));
        return;
      }
    }
  }
}

const char* World::Impl::PartName(int part) {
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

}  // namespace cropsim::sim
