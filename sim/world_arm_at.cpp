// sim::World's what-if queries of the arm at a configuration it is not in (World::ArmAt):
// its render primitives and Bullet's narrow phase on its own collision shapes, without moving
// the arm or stepping the world.
#include <limits>

#include "core/error.h"
#include "sim/world_impl.h"

namespace cropsim::sim {
namespace {

/// Smallest signed distance of the contact points Bullet reports (those closer than the
/// callback's threshold) [m].
struct ClosestCallback : btCollisionWorld::ContactResultCallback {
  double distance_m = std::numeric_limits<double>::infinity();
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper*, int, int,
                           const btCollisionObjectWrapper*, int, int) override {
    distance_m = std::min(distance_m, static_cast<double>(cp.getDistance()));
    return 0;
  }
};

}  // namespace

namespace {

/// The pose change of robot frame `frame` from the arm's configuration now to q, in W:
/// X_W(q) X_W(now)⁻¹ (the base frame 0 does not move).
struct FrameMotion {
  FrameMotion(const RobotModel& robot, const Eigen::Isometry3d& X_WB, const Eigen::VectorXd& now,
              const Eigen::VectorXd& q)
      : X_WB(X_WB), a(robot), b(robot) {
    if (q.size() != robot.dof() || !q.allFinite())
      throw InputError("the arm's configuration must hold " + std::to_string(robot.dof()) +
                       " finite joint positions");
    ForwardKinematics(robot, now, &a);
    ForwardKinematics(robot, q, &b);
  }
  Eigen::Isometry3d operator()(int frame) const {
    return Eigen::Isometry3d(X_WB * b.X_BF[frame] * a.X_BF[frame].inverse() * X_WB.inverse());
  }
  Eigen::Isometry3d X_WB;
  RobotData a, b;
};

}  // namespace

RenderGeometry World::ArmGeometryAt(const Eigen::VectorXd& q) const {
  const Impl& m = *impl_;
  const FrameMotion moved(m.robot, m.scene.X_WB, JointPositions(), q);
  RenderGeometry g;
  g.has_ground = false;
  for (const RenderPrimitive& p : ExportRenderGeometry().primitives) {
    const PartKind k = p.label.kind;
    if ((k != PartKind::kArm && k != PartKind::kGripper) || p.label.index < 0) continue;
    g.primitives.push_back(p);
    g.primitives.back().X_WP = moved(p.label.index) * p.X_WP;
  }
  return g;
}

double World::ArmSelfDistanceAt(const Eigen::VectorXd& q, double clearance_m,
                                std::pair<int, int>* frames) const {
  const Impl& m = *impl_;
  if (!m.arm) throw InputError("World::ArmSelfDistanceAt: the world has no arm");
  // Each collider is rigid on its robot frame (the jaws too, while they stay where they are):
  // its pose at q is the frame's motion to q applied to its pose now.
  const FrameMotion moved(m.robot, m.scene.X_WB, JointPositions(), q);
  std::vector<btCollisionObject> objects(m.colliders.size());
  for (size_t i = 0; i < m.colliders.size(); ++i) {
    const btMultiBodyLinkCollider& c = *m.colliders[i];
    objects[i].setCollisionShape(const_cast<btCollisionShape*>(c.getCollisionShape()));
    objects[i].setUserIndex(c.getUserIndex());
    objects[i].setUserIndex2(c.getUserIndex2());
    objects[i].setUserIndex3(c.getUserIndex3());
    objects[i].setWorldTransform(
        Bt(Eigen::Isometry3d(moved(c.getUserIndex3()) * Ei(c.getWorldTransform()))));
  }
  double closest = std::numeric_limits<double>::infinity();
  // The pairs the world lets collide (PartFilter: two geometry frames apart).
  for (size_t i = 0; i < objects.size(); ++i)
    for (size_t j = i + 1; j < objects.size(); ++j) {
      if (std::abs(objects[i].getUserIndex2() - objects[j].getUserIndex2()) < 2) continue;
      ClosestCallback cb;
      cb.m_closestDistanceThreshold = clearance_m;
      m.world->contactPairTest(&objects[i], &objects[j], cb);
      if (cb.distance_m < closest) {
        closest = cb.distance_m;
        if (frames) *frames = {objects[i].getUserIndex3(), objects[j].getUserIndex3()};
      }
    }
  return closest;
}

}  // namespace cropsim::sim
