#pragma once
/// Test and benchmark access to a sim::World, kept out of world.h: a kinematic probe sphere
/// that pushes plant parts and reports their force, a steady pull on a fruit, and Bullet's own
/// btCollisionWorld::rayTest (the naive per-pixel baseline of `cropsim bench render`). A trial
/// never needs these.
#include <Eigen/Core>

#include "sim/world.h"

namespace cropsim::sim {

class WorldProbe {
 public:
  /// The probe: created on first use, moved each call (kinematic).
  static void SetProbe(World& w, const Eigen::Vector3d& p_W, double radius_m) {
    w.SetProbe(p_W, radius_m);
  }
  /// The force [N] plant parts pushed back on the probe during the last step.
  static Eigen::Vector3d ProbeForce(const World& w) { return w.ProbeForce(); }
  /// A steady external force on a fruit's centre from the next step on (e.g. to pull it out
  /// of the jaws); zero removes it.
  static void SetFruitPull(World& w, const FruitRef& fruit, const Eigen::Vector3d& force_W) {
    w.SetFruitPull(fruit, force_W);
  }
  /// Each jaw's closing stroke from open [m] (empty without jaws).
  static std::vector<double> JawStrokes(const World& w) { return w.JawStrokes(); }
  /// The servos' inverse mass matrix against Bullet's response, checked in every step after
  /// CheckArmResponse (World::ArmResponseError).
  static void CheckArmResponse(World& w) { w.CheckArmResponse(); }
  static double ArmResponseError(const World& w) { return w.ArmResponseError(); }
  /// {GJK runs, runs left out as provably apart} of the world's convex pairs so far.
  static std::pair<long, long> NarrowphaseCounts(const World& w) { return w.NarrowphaseCounts(); }
  static World::RayHit RayTest(const World& w, const Eigen::Vector3d& from_W,
                               const Eigen::Vector3d& to_W) {
    return w.RayTest(from_W, to_W);
  }
};

}  // namespace cropsim::sim
