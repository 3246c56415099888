#pragma once
/// The Bullet world of one trial (double precision, Bullet types kept inside world.cpp):
/// compliant plants built from a SceneSpec (rigid stem segments, leaves and fruits on sprung,
/// damped btGeneric6DofSpring2Constraint joints, the stem pinned to its support wire), and
/// the arm as a fixed-base btMultiBody built from a RobotModel with one joint servo per joint.
///
/// One owner per world; a World is not shared between threads, but many Worlds may run at
/// once on different threads (each owns its solver, broadphase and dispatcher).
#include <Eigen/Geometry>
#include <array>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "core/enum_names.h"
#include "core/render_geometry.h"
#include "core/robot_model.h"
#include "core/scenario.h"
#include "core/scene.h"

namespace cropsim::sim {

struct WorldOptions {
  double rate_hz = 240;        // physics step rate [Hz]
  int solver_iterations = 10;  // contacts and the arm's servos
  /// Plant joints are solved exactly each step (PlantTreeSolver); a plant touched in the step
  /// (arm, probe, ground, another plant) also keeps its rows in Bullet's sequential impulses for
  /// what contacts change, with these sweeps. false: Bullet's sequential impulses alone (20 sweeps
  /// leave the stem ~20 % softer than its springs; PlantSolverConvergence measures it).
  bool exact_plant_joints = true;
  int plant_solver_iterations = 8;  // stem, fruit and clip rows of a touched plant
  int leaf_solver_iterations = 4;   // a light leaf on its heavier stem segment converges in a
                                    // few sweeps
  /// Rotational inertia of stem segments ×this ("armature"): a 10 g segment carrying 200 g
  /// fruits makes the solver ring; its own rotational inertia is negligible in the plant's
  /// dynamics, so raising it keeps the iterations converging without visible cost.
  double stem_inertia_scale = 10;
  double motor_kp = 0.3;              // servo: fraction of the position error removed per step [-]
  double grip_force_N = 60;           // holding constraint's force limit [N]
  double max_speed_m_s = 20;          // divergence: any body faster than this [m/s]
  double max_kinetic_energy_J = 50;   // divergence: plants' kinetic energy above this [J]
  bool implicit_springs = true;       // false: every spring explicit (unstable for stiff
                                      // stems: only to test divergence detection)
  bool with_arm = true;               // false: plants only (tests)
  double sleep_linear_m_s = 0.02;     // a plant island at rest below these speeds for 2 s
  double sleep_angular_rad_s = 0.05;  // sleeps (Bullet's deactivation) until touched
  bool allow_sleeping = true;         // resting plant parts sleep until touched (Bullet islands)
  double plant_friction = 0.6;        // Coulomb coefficient of plant parts [-]
  bool plant_contacts = true;         // false: plant parts never meet each other (tests of the
                                      // joint solver alone)
  /// Convex pairs whose cores are provably further apart than a contact point could be are
  /// left out of GJK (SeparatedPairAlgorithm, sim/plant_collision.h); the steps are the same
  /// bit for bit. false: GJK for every pair whose boxes overlap, as Bullet (the comparison).
  bool skip_separated_pairs = true;
  /// Compound–compound pairs through CompoundPairAlgorithm (sim/plant_collision.h), Bullet's
  /// algorithm without its per-call overhead; the steps are the same bit for bit. false:
  /// Bullet's btCompoundCompoundCollisionAlgorithm (the comparison).
  bool lean_compound_pairs = true;
  /// False with the first bad field and its value in *why (e.g. rate_hz 0 would divide by 0).
  bool IsValid(std::string* why) const;
};

/// World options from a scenario's `physics` section (the rest keep their defaults).
WorldOptions WorldOptionsFrom(const PhysicsConfig& physics);

/// Categories of arm contacts (docs/parameters.md harvest outcome).
enum class ContactCategory {
  kTargetStem,
  kOtherStems,
  kLeaves,
  kTargetFruit,
  kOtherFruits,
  kSelf,
  kGround,
};
inline constexpr int kContactCategoryCount = 7;
inline constexpr EnumName<ContactCategory> kContactCategoryNames[] = {
    {ContactCategory::kTargetStem, "target_stem"},
    {ContactCategory::kOtherStems, "other_stems"},
    {ContactCategory::kLeaves, "leaves"},
    {ContactCategory::kTargetFruit, "target_fruit"},
    {ContactCategory::kOtherFruits, "other_fruits"},
    {ContactCategory::kSelf, "self"},
    {ContactCategory::kGround, "ground"},
};
static_assert(std::size(kContactCategoryNames) == kContactCategoryCount);
const char* ContactCategoryName(ContactCategory c);

/// A contact episode is a run of steps in contact, gaps shorter than kContactEpisodeGap_s
/// included (Bullet's manifolds flicker for a step or two during a graze).
inline constexpr double kContactEpisodeGap_s = 0.05;

struct ContactStats {
  int steps = 0;                       // physics steps with at least one contact
  double peak_force_N = 0;             // largest per-step total normal force
  double impulse_Ns = 0;               // accumulated normal impulse, over all episodes
  int episodes = 0;                    // separate contacts (runs of contact steps)
  double peak_episode_impulse_Ns = 0;  // largest normal impulse of one episode
  int peak_frame = -1;          // arm frame (RobotModel: 0 base, i after joint i) of the peak force
  bool peak_on_finger = false;  // the peak was on a jaw finger (peak_frame: the gripper's)
  // The last step alone: its total normal force and the arm part taking most of it (for
  // criteria over time, sim::SustainedLoad).
  double step_force_N = 0;
  int step_frame = -1;
  bool step_on_finger = false;
  // Bookkeeping of the running episode.
  double episode_impulse_Ns = 0;
  int steps_since_contact = 0;
};
using ContactSummary = std::array<ContactStats, kContactCategoryCount>;

/// One touch of the arm during the last step, as plain data (the viewer's contact markers):
/// one per pair of bodies in contact, at the impulse-weighted mean of its points.
struct ArmContact {
  Eigen::Vector3d p_W = Eigen::Vector3d::Zero();  // where [m]
  double force_N = 0;                             // normal force over the step [N]
  ContactCategory category = ContactCategory::kLeaves;
  int arm_frame = 0;  // RobotModel frame of the arm's part (0 base, i after joint i)
};

/// What a world's steps changed, restorable into another world built from the same scene,
/// robot and options (the trial's settle, computed once per repetition and reused by every
/// cell of it). Plain data in the world's own order; only World reads it.
struct WorldState {
  int steps = 0;
  std::vector<double> bodies;           // per rigid body: origin, basis (row-major), v, ω
  std::vector<int> activation;          // per rigid body: Bullet's activation state
  std::vector<double> deactivation_s;   // per rigid body: Bullet's deactivation timer [s]
  std::vector<char> joints_enabled;     // per plant joint (a peduncle that broke: 0)
  std::vector<double> arm_q, arm_qdot;  // the multibody's joints, jaws included [m or rad]
  ContactSummary contacts{};
  std::vector<double> touched_leaves;  // per leaf: body index, area, first centre, displacement
  /// Memory held [bytes] (for a cache's budget).
  size_t bytes() const;
};

class World {
 public:
  /// Builds the plants and (unless options.with_arm is false) the arm at configuration q0.
  /// Throws InputError if q0 has the wrong size.
  World(const SceneSpec& scene, const RobotModel& robot, const Eigen::VectorXd& q0,
        const WorldOptions& options = {});
  ~World();
  World(const World&) = delete;
  World& operator=(const World&) = delete;

  /// The fruit whose plant's stem and which fruit count as "target" in contacts.
  void SetTarget(const FruitRef& target);

  /// Servo targets for the next steps: position [m or rad] and velocity per joint.
  void SetJointTargets(const Eigen::VectorXd& q_d, const Eigen::VectorXd& qdot_d);
  /// One physics step of 1/rate_hz; records contacts; false once the world has diverged.
  bool Step();
  double time_s() const;
  double dt_s() const;
  int steps() const;

  /// Largest linear speed of any stem segment or fruit [m/s] (leaves left out: the light
  /// blades keep swaying long after the fruits hang still, and the planner does not use them).
  double MaxStemFruitSpeed() const;

  /// Why the world diverged (NaN, runaway speed or energy), or nullopt while it is sane.
  const std::optional<std::string>& diverged() const;

  Eigen::VectorXd JointPositions() const;
  Eigen::VectorXd JointVelocities() const;
  /// TCP pose in W from the simulated joint positions.
  Eigen::Isometry3d TcpPose() const;
  /// TCP pose in W at configuration q (forward kinematics from the robot base).
  Eigen::Isometry3d TcpPoseAt(const Eigen::VectorXd& q) const;

  /// Current poses of plant parts in W.
  Eigen::Isometry3d FruitPose(const FruitRef& fruit) const;
  /// The fruit's horizontal diameter [m] (from the scene).
  double FruitDiameter(const FruitRef& fruit) const;
  Eigen::Isometry3d LeafPose(int plant, int leaf) const;  // frame at the hinge, x along the petiole
  Eigen::Isometry3d StemSegmentPose(int plant, int segment) const;  // centre, z along the axis
  /// Stem axis point at height z (on the simulated segments).
  Eigen::Vector3d StemAxisAt(int plant, double z) const;

  bool PeduncleIntact(const FruitRef& fruit) const;
  /// Distance from p_W to the fruit's peduncle as it is now: the segment from the fruit's top
  /// to its node on the stem (both carried by the fruit's pose) [m].
  double PeduncleDistance(const FruitRef& fruit, const Eigen::Vector3d& p_W) const;
  void CutPeduncle(const FruitRef& fruit);
  /// Closes the gripper: a force-limited fixed constraint from the TCP link to the fruit.
  void Grasp(const FruitRef& fruit);
  bool Holding() const;
  /// True if the gripper has a jaw pair (two fingers on the TCP's frame, one to each side of
  /// the approach axis): Grasp closes them as prismatic joints of the arm with the force limit
  /// options.grip_force_N, and the fruit is held by friction. Otherwise Grasp is a weld
  /// capped at that force.
  bool HasJaws() const;
  /// Free width between the open fingers across y_T, from the URDF (0: no jaws) [m].
  double JawOpening() const;

  /// Contacts of the arm with the world since construction (or the last reset).
  const ContactSummary& contacts() const;
  /// The arm's contacts during the last step (world_contacts.cpp; the same categories).
  std::vector<ArmContact> ArmContacts() const;
  void ResetContacts();
  /// Foliage the arm pushed aside since construction (or the last reset) [m³]: for every
  /// leaf the arm touched, its blade area times the largest displacement of the blade's
  /// centre from where it was at the first touch. Recorded, never a failure.
  double SweptFoliageVolume() const;
  /// Number of fruits whose peduncle broke (not cut).
  int FruitsKnockedOff() const;

  /// The world as the camera sees it now (world_render.cpp): stem segments (cylinders), leaf
  /// blades (flat lanceolate outlines in the mid-plane of Bullet's blade box) and petioles,
  /// fruits (ellipsoids) and peduncles, the support wires (from the scene's clips up to the
  /// head), the ground, the arm's and gripper's collision shapes and the probe, each at its
  /// current Bullet pose with an instance label and a material.
  RenderGeometry ExportRenderGeometry() const;
  /// What-ifs of the arm at configuration q, without moving it (world_arm_at.cpp); both
  /// throw InputError for a q of the wrong size or not finite.
  /// Its render primitives: the arm's and gripper's part of ExportRenderGeometry, re-posed
  /// (no ground, no plants).
  RenderGeometry ArmGeometryAt(const Eigen::VectorXd& q) const;
  /// The smallest signed distance between its own collision shapes on frames two apart (the
  /// pairs that touch in the simulation), by Bullet's narrow phase, among the pairs closer
  /// than clearance_m: +∞ if none is, negative when penetrating [m]; `frames` (may be null)
  /// gets the robot frames of the closest pair.
  double ArmSelfDistanceAt(const Eigen::VectorXd& q, double clearance_m,
                           std::pair<int, int>* frames = nullptr) const;
  /// Pose in W of a link of the robot (URDF name) at the simulated joint positions; throws
  /// InputError for an unknown link.
  Eigen::Isometry3d LinkPoseW(const std::string& link) const;
  /// What WorldProbe::RayTest (sim/world_testing.h) found.
  struct RayHit {
    bool hit = false;
    Eigen::Vector3d p_W = Eigen::Vector3d::Zero();
    InstanceLabel label;
    /// Bullet's collision margin on the hit object's convex shapes [m]: a box or cylinder is
    /// the true one shrunk by it and rounded by a sphere of it (a sphere or capsule is exact).
    double margin_m = 0;
  };

  /// The state after the steps so far (see WorldState).
  WorldState SaveState() const;
  /// Puts this world, freshly built from the scene, robot and options of the world that saved
  /// `state`, into that state; its next steps start with no contact cache and no factored
  /// plant, as after a build. Throws InputError if the state's counts do not match.
  void RestoreState(const WorldState& state);

  /// Physics step wall time statistics are measured by the caller; these count bodies.
  int body_count() const;
  int constraint_count() const;
  int awake_body_count() const;  // plant bodies not asleep (Bullet's deactivation)

 private:
  // Test and benchmark hooks, reached through WorldProbe (sim/world_testing.h) only, so that
  // the trial's surface of World stays what a trial does.
  friend class WorldProbe;
  /// A steady external force on a fruit's centre from the next step on (tests: pull it out
  /// of the jaws); zero removes it.
  void SetFruitPull(const FruitRef& fruit, const Eigen::Vector3d& force_W);
  /// A kinematic probe sphere (tests): created on first use, moved each call; the force
  /// [N] plant parts pushed back on it during the last step.
  void SetProbe(const Eigen::Vector3d& p_W, double radius_m);
  Eigen::Vector3d ProbeForce() const;
  /// Each jaw's closing stroke from open [m] (empty without jaws).
  std::vector<double> JawStrokes() const;
  /// The first object along the segment from_W → to_W by Bullet's btCollisionWorld::rayTest.
  RayHit RayTest(const Eigen::Vector3d& from_W, const Eigen::Vector3d& to_W) const;
  /// From the next step on, every servo row checks its response (ArmResponse) against
  /// Bullet's articulated-body pass; ArmResponseError is the largest difference so far,
  /// relative to the column's diagonal entry (−1: none checked).
  void CheckArmResponse();
  double ArmResponseError() const;
  /// Narrowphase runs of the convex pairs SeparatedPairAlgorithm handles since the world was
  /// built: {GJK runs, runs left out as provably apart}.
  std::pair<long, long> NarrowphaseCounts() const;

  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace cropsim::sim
