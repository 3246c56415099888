#include "trial/trial.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>

#include "core/config.h"
#include "core/error.h"
#include "core/random.h"
#include "perception/pipeline.h"
#include "planning/harvest.h"
#include "planning/ik.h"
#include "sim/camera_rig.h"
#include "sim/execution.h"
#include "sim/greenhouse.h"
#include "sim/snapshot.h"
#include "sim/video.h"
#include "sim/world.h"
#include "trial/look.h"
#include "trial/scene_estimate.h"

namespace cropsim::trial {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// The scenario's `planner` mapping in the planning library's layout (`name` is its `planner`).
YAML::Node PlannerNode(const Scenario& s) {
  YAML::Node out(YAML::NodeType::Map);
  if (s.planner.IsMap())  // the user's key nodes, so that messages name their lines
    for (const auto& kv : s.planner) {
      const std::string key = kv.first.as<std::string>();
      if (key == "name") continue;
      // The maps that get trial defaults below are fresh copies (their children are the
      // user's nodes, so messages still name their lines); the rest is the user's node.
      if ((key == "heuristic" || key == "navfn") && kv.second.IsMap()) {
        YAML::Node m(YAML::NodeType::Map);
        for (const auto& c : kv.second) m[c.first] = c.second;
        out[kv.first] = m;
      } else {
        out[kv.first] = kv.second;
      }
    }
  out["planner"] = s.planner_name;
  // Trials plan with the gripper (planning/gripper.h) unless the scenario says otherwise; a
  // scenario that fixes heuristic.entry_radius_m keeps that r_e.
  if (!out["heuristic"]) out["heuristic"] = YAML::Node(YAML::NodeType::Map);
  if (!out["heuristic"]["entry_radius"])
    out["heuristic"]["entry_radius"] = out["heuristic"]["entry_radius_m"] ? "fixed" : "gripper";
  if (!out["navfn"]) out["navfn"] = YAML::Node(YAML::NodeType::Map);
  if (!out["navfn"]["footprint"]) out["navfn"]["footprint"] = "gripper";
  // The executor interpolates the joint trajectory to the physics rate; 120 Hz samples keep
  // the planner's IK (half its cost) accurate: same outcomes as 240 Hz on the lab seeds.
  if (!out["sample_rate_hz"]) out["sample_rate_hz"] = std::min(s.physics.rate_hz, 120.0);
  return out;
}

planning::PlannerConfig PlannerFromScenario(const Scenario& s) {
  YamlMap map(PlannerNode(s), s.source, "planner");
  return planning::LoadPlannerConfig(map);
}

Eigen::VectorXd StartConfiguration(const Scenario& s, const RobotModel& robot) {
  if (s.robot.start_q.empty())
    return s.robot.urdf.empty() ? BuiltInReadyPose() : robot.MidConfiguration();
  const Eigen::VectorXd q =
      Eigen::Map<const Eigen::VectorXd>(s.robot.start_q.data(), s.robot.start_q.size());
  std::ostringstream out;
  out << s.source << ": key 'robot.start_q': ";
  if (q.size() != robot.dof()) {
    out << "has " << q.size() << " values; robot '" << robot.name << "' has " << robot.dof()
        << " joints";
    throw InputError(out.str());
  }
  if (!robot.WithinLimits(q, 1e-9)) {
    for (int i = 0; i < robot.dof(); ++i)
      if (q[i] < robot.joints[i].lower || q[i] > robot.joints[i].upper) {
        out << "value " << q[i] << " of joint " << robot.joints[i].name
            << " is outside its limits [" << robot.joints[i].lower << ", " << robot.joints[i].upper
            << "]";
        break;
      }
    throw InputError(out.str());
  }
  return q;
}

enum class Side { kFront, kBehind };

/// Front: the fruit is on the robot's side of its stem (horizontally).
Side FruitSide(const Eigen::Vector3d& p_WF, const Eigen::Vector3d& p_WS,
               const Eigen::Vector3d& p_Wbase) {
  const Eigen::Vector2d to_fruit = (p_WF - p_WS).head<2>(), to_robot = (p_Wbase - p_WS).head<2>();
  return to_fruit.dot(to_robot) > 0 ? Side::kFront : Side::kBehind;
}

const char* SideName(Side s) { return s == Side::kFront ? "front" : "behind"; }

/// Every real fruit on the requested side, nearest the robot first (target.index = each).
std::vector<int> Candidates(const Scenario& s, const SceneSpec& scene) {
  const int n = scene.FruitCount();
  if (s.target.index != "auto" && s.target.index != "each") {
    const int index = std::stoi(s.target.index);
    if (index >= n)
      throw InputError(s.source + ": key 'target.index': value " + s.target.index +
                       " does not exist; the scene has " + std::to_string(n) + " fruits (0.." +
                       std::to_string(n - 1) + ")");
    return {index};
  }
  const Eigen::Vector3d base = scene.X_WB.translation();
  std::vector<std::pair<double, int>> order;
  for (int i = 0; i < n; ++i) {
    const FruitRef ref = scene.FruitByIndex(i);
    const FruitSpec& f = scene.fruit(ref);
    const Side side = FruitSide(f.p_W_center, scene.StemAxisAt(ref.plant, f.p_W_center.z()), base);
    if (s.target.side != "any" && s.target.side != SideName(side)) continue;
    order.emplace_back((f.p_W_center - base).head<2>().norm(), i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<int> out;
  for (const auto& o : order) out.push_back(o.second);
  return out;
}

/// Side of the fruit seen from the robot, against the stem it hangs from (as estimated).
Side EstimatedSide(const SceneEstimate& e, int fruit, const Eigen::Vector3d& base) {
  const EstimatedFruit& f = e.fruits[fruit];
  if (f.stem < 0) return Side::kFront;
  return FruitSide(f.p_W_center, e.stems[f.stem].AxisAt(f.p_W_center.z()), base);
}

struct Planned {
  int index = -1;          // estimated fruit
  SceneEstimate estimate;  // what the planner was given (injected errors drawn for this target)
  Side side = Side::kFront;
  planning::PlanningScene scene;
  planning::PlanResult plan;
  std::string scene_problem;  // non-empty: the planner could not be given a valid scene
  std::optional<planning::IkResult> goal_ik;  // the reachability check of the grasp pose
  bool unreachable() const { return goal_ik && !goal_ik->converged(); }
  bool ok() const {
    return scene_problem.empty() && !unreachable() &&
           plan.status == planning::PlannerStatus::kSuccess && plan.feasibility.feasible &&
           !plan.trajectory.empty();
  }
};

planning::CylinderObstacle CylinderAt(const EstimatedStem& stem, double z,
                                      const Eigen::Isometry3d& X_BW) {
  planning::CylinderObstacle c;
  c.p_BA = X_BW * stem.AxisAt(z);
  c.direction = X_BW.linear() * stem.DirectionAt(z);
  c.radius_m = stem.RadiusAt(z);
  return c;
}

/// The planning scene of one estimated fruit, built from the estimate alone.
planning::PlanningScene PlanningSceneFor(const SceneEstimate& e, int index,
                                         const Eigen::Isometry3d& X_WB, const Vector6d& w_start) {
  const Eigen::Isometry3d X_BW = X_WB.inverse();
  const EstimatedFruit& f = e.fruits[index];
  const double z = f.p_W_center.z();
  planning::PlanningScene ps;
  ps.w_start = w_start;
  ps.fruit.p_BC = X_BW * f.p_W_center;
  ps.fruit.radius_m = f.radius_m;
  ps.stem = CylinderAt(e.stems[f.stem], z, X_BW);
  for (int k = 0; k < static_cast<int>(e.stems.size()); ++k)
    if (k != f.stem) ps.other_stems.push_back(CylinderAt(e.stems[k], z, X_BW));
  for (int k = 0; k < static_cast<int>(e.fruits.size()); ++k) {
    if (k == index) continue;
    planning::SphereObstacle o;
    o.p_BC = X_BW * e.fruits[k].p_W_center;
    o.radius_m = e.fruits[k].radius_m;
    ps.other_fruits.push_back(o);
  }
  return ps;
}

Planned PlanFor(const SceneEstimate& estimate, int index, const Eigen::Isometry3d& X_WB,
                const RobotModel& robot, const Eigen::VectorXd& q0,
                const planning::PlannerConfig& config) {
  Planned p;
  p.index = index;
  p.estimate = estimate;
  p.side = EstimatedSide(estimate, index, X_WB.translation());
  RobotData data(robot);
  ForwardKinematics(robot, q0, &data);
  planning::PlanningScene& ps = p.scene;
  ps = PlanningSceneFor(estimate, index, X_WB, WFromPose(data.X_BT));
  p.scene_problem = planning::ValidatePlanningScene(ps);
  // Reachability first ("no IK" = unreachable), with the goal heading the planner will end
  // on: radial towards the stem (heuristic) or along the straight line; navfn's final
  // tangent is only known after planning.
  if (p.scene_problem.empty() && config.planner != planning::PlannerKind::kNavigationFunction) {
    const Eigen::Vector2d to =
        config.planner == planning::PlannerKind::kHeuristic
            ? Eigen::Vector2d((ps.StemCenter() - ps.fruit.p_BC).head<2>())
            : Eigen::Vector2d((ps.fruit.p_BC - ps.w_start.head<3>()).head<2>());
    Vector6d w_goal;
    w_goal << ps.fruit.p_BC, 0, 0, std::atan2(to.y(), to.x());
    p.goal_ik = planning::SolvePoseIk(robot, PoseFromW(w_goal), q0, config.ik);
    if (!p.goal_ik->converged()) return p;
  }
  if (p.scene_problem.empty()) {
    try {
      p.plan = planning::PlanHarvest(robot, q0, ps, config);
    } catch (const InputError& e) {
      // The scene is ours, not the user's: a planner that rejects it has failed.
      p.scene_problem = std::string("the planner rejected it: ") + e.what();
    }
  }
  return p;
}

/// The joint that leaves its limits furthest along a planned trajectory, e.g.
/// "q5 by 0.12 at t = 2.3 s"; empty if none does.
std::string WorstJointLimitExcess(const RobotModel& robot, const JointTrajectory& traj) {
  double worst = 0, t_worst = 0;
  int joint = -1;
  for (size_t k = 0; k < traj.q.size(); ++k)
    for (int i = 0; i < robot.dof(); ++i) {
      const double excess =
          std::max(robot.joints[i].lower - traj.q[k][i], traj.q[k][i] - robot.joints[i].upper);
      if (excess > worst) {
        worst = excess;
        joint = i;
        t_worst = traj.t_s[k];
      }
    }
  if (joint < 0) return {};
  std::ostringstream out;
  out.precision(3);
  out << robot.joints[joint].name << " by " << worst << " at t = " << t_worst << " s";
  return out.str();
}

json ContactsJson(const sim::ContactSummary& c) {
  json out = json::object();
  for (int i = 0; i < sim::kContactCategoryCount; ++i)
    out[sim::ContactCategoryName(static_cast<sim::ContactCategory>(i))] = {
        {"steps", c[i].steps},
        {"peak_force_N", c[i].peak_force_N},
        {"impulse_Ns", c[i].impulse_Ns},
        {"episodes", c[i].episodes},
        {"peak_episode_impulse_Ns", c[i].peak_episode_impulse_Ns},
        {"peak_frame", c[i].peak_frame}};
  return out;
}

json IkJson(const planning::PlanResult& plan) {
  const auto& f = plan.feasibility;
  return {{"feasible", f.feasible},
          {"within_joint_limits", f.within_joint_limits},
          {"self_collision_free", f.self_collision_free},
          {"ik_residual_ok", f.ik_residual_ok},
          {"joint_speeds_ok", f.joint_speeds_ok},
          {"max_position_error_m", plan.metrics.max_position_error_m},
          {"max_orientation_error_rad", plan.metrics.max_orientation_error_rad},
          {"min_self_distance_m", plan.metrics.min_self_distance_m},
          {"reason", f.reason}};
}

/// The state one trial carries from stage to stage. The stages run in order; each returns
/// false when the trial's record is final (an outcome was decided).
struct TrialRun {
  const Scenario& s;
  const TrialOptions& options;
  Clock::time_point t_total = Clock::now();
  RobotModel owned;
  const RobotModel* robot = nullptr;
  planning::PlannerConfig planner;
  Eigen::VectorXd q0;
  SceneSpec scene;  // the truth: physics and scoring only
  std::unique_ptr<sim::World> world;
  TrialRecord rec;
  /// Where the estimate was seen from: the camera of the frontal view, or the robot base.
  Eigen::Vector3d p_W_view = Eigen::Vector3d::Zero();
  LookResult look;  // perceived: the frames and how they were taken
  SceneEstimate estimate;
  std::vector<int> candidates;  // estimated fruits the selector may pick, in order
  std::vector<Planned> tried;
  const Planned* chosen = nullptr;
  FruitRef target_truth;  // the real fruit the chosen estimate shows
  sim::ExecutionResult executed;

  TrialRun(const Scenario& scenario, const TrialOptions& o) : s(scenario), options(o) {}
  void Time(const char* stage, Clock::time_point t0) { rec.timings_s[stage] += Since(t0); }
  bool Fail(sim::Outcome outcome, const std::string& reason) {
    return Fail(sim::OutcomeName(outcome), reason);
  }
  bool Fail(const std::string& outcome, const std::string& reason) {
    rec.outcome = outcome;
    rec.reason = reason;
    // Nothing was selected: the target's errors are unknown, the detection flags say why.
    if (outcome == "fruit_not_detected" || outcome == "stem_not_detected") {
      EstimateRecord& e = rec.estimate;
      e.fruit_detected = outcome == "stem_not_detected";
      e.stem_detected = e.association_correct = false;
      e.stem_error_m = e.stem_error_along_ray_m = e.stem_error_across_ray_m = NAN;
      e.stem_tilt_error_deg = e.stem_radius_error_m = NAN;
      e.fruit_center_error_m = e.fruit_radius_error_m = NAN;
    }
    return false;
  }
};

/// Scene generation, the world, and settling until the plants hang at rest.
bool StageSettle(TrialRun& r) {
  const Scenario& s = r.s;
  if (!(r.robot = r.options.robot)) {
    r.owned = LoadTrialRobot(s);
    r.robot = &r.owned;
  }
  r.planner = PlannerFromScenario(s);
  r.q0 = StartConfiguration(s, *r.robot);
  auto t = Clock::now();
  r.scene = sim::GenerateGreenhouse(s.crop, sim::RobotBasePose(s.robot), s.seed);
  r.Time("scene", t);
  TrialRecord& rec = r.rec;
  rec.seed = s.seed;
  rec.scenario_digest = ScenarioDigest(s);
  rec.scene_digest = SceneDigest(r.scene);
  rec.crop_preset = s.crop.preset;
  rec.planner = s.planner_name;
  rec.stem_estimate_mode = s.stem_estimate.mode;
  rec.estimate.mode = s.stem_estimate.mode;
  rec.contacts = ContactsJson(sim::ContactSummary{});
  r.p_W_view = r.scene.X_WB.translation();

  t = Clock::now();
  const sim::WorldOptions wo = sim::WorldOptionsFrom(s.physics);
  if (std::string why; !wo.IsValid(&why)) throw InputError(s.source + ": physics: " + why);
  r.world = std::make_unique<sim::World>(r.scene, *r.robot, r.q0, wo);
  r.Time("build", t);
  t = Clock::now();
  // The planner must see the plant as it hangs, not as it was generated: settle_s is the
  // minimum, then until every plant body is at rest.
  sim::SettleToRestOptions so;
  so.min_s = s.physics.settle_s;
  so.max_s = std::max(so.max_s, s.physics.settle_s);
  const sim::SettleToRestResult settle = sim::SettleToRest(*r.world, r.q0, so);
  r.Time("settle", t);
  rec.physics = {{"rate_hz", s.physics.rate_hz},
                 {"bodies", r.world->body_count()},
                 {"constraints", r.world->constraint_count()},
                 {"settle_s", settle.time_s},
                 {"settled_at_rest", settle.at_rest},
                 {"settle_max_stem_fruit_speed_m_s", settle.max_stem_fruit_speed_m_s}};
  if (!settle.ok)
    return r.Fail(sim::Outcome::kSimulationDiverged,
                  "simulation diverged while the plants settled: " + *r.world->diverged());
  return true;
}

/// Perceived mode: the viewing poses and their frames (the world moves as it does).
bool StageLook(TrialRun& r) {
  if (r.s.stem_estimate.mode != "perceived") return true;
  const auto t = Clock::now();
  r.look = Look(r.s, r.scene, *r.robot, r.planner.ik, r.q0, r.world.get());
  r.Time("look", t);
  r.rec.look = r.look.ToJson();
  r.rec.look["contacts"] = ContactsJson(r.look.contacts);
  r.rec.view_time_s = r.look.motion_s;
  r.rec.estimate.views = r.look.views_reached;
  r.rec.estimate.frames = static_cast<int>(r.look.frames.size());
  if (r.options.after_look) r.options.after_look(&r.scene);
  if (!r.look.failure.empty()) return r.Fail(r.look.failure, r.look.reason);
  if (r.look.frames.empty()) return r.Fail("view_unreachable", r.look.reason);
  r.p_W_view = r.look.p_W_first_camera;
  return true;
}

/// Perception's options for this crop and camera: the stem radius range from the crop, the
/// depth noise the radius-bias correction assumes from the camera's model.
perception::PipelineOptions PerceptionOptions(const Scenario& s) {
  perception::PipelineOptions o;
  o.stem_radius_min_m = std::max(0.002, 0.5 * 0.6 * s.crop.stem_head_diameter_m);
  o.stem_radius_max_m =
      std::max(o.stem_radius_min_m + 0.002, 0.5 * 1.4 * s.crop.stem_diameter_m.hi);
  const CameraConfig camera = sim::FindCamera(s, s.look.camera);
  const sim::NoiseParams noise = sim::NoiseFromName(camera.noise);
  o.depth_sigma_per_m2 =
      noise.model == sim::NoiseModel::kNone ? 0.0 : noise.AxialSigma(0.5, 0) / 0.25;
  o.seed = DeriveSeed(s.seed, "perception");
  return o;
}

/// What the planner will know. Oracle and injected read the settled world (the injected
/// error is drawn per target in StagePlan: it depends on which fruit is the target);
/// perceived runs perception on the frames and nothing else.
bool StageEstimate(TrialRun& r) {
  const auto t = Clock::now();
  if (r.s.stem_estimate.mode == "perceived") {
    const perception::Pipeline pipeline(PerceptionOptions(r.s));
    r.estimate = EstimateFromPerception(pipeline.Run(r.look.frames));
  } else {
    r.estimate = OracleEstimate(r.scene, *r.world);
    r.estimate.mode = r.s.stem_estimate.mode;
  }
  r.Time("estimate", t);
  EstimateRecord& rec = r.rec.estimate;
  rec.note = r.estimate.note;
  rec.stems_found = static_cast<int>(r.estimate.stems.size());
  rec.fruits_found = static_cast<int>(r.estimate.fruits.size());
  rec.stems_matched = rec.fruits_matched = 0;
  for (const EstimatedStem& stem : r.estimate.stems) {
    const double z = 0.5 * (stem.axis_W.front().z() + stem.axis_W.back().z());
    rec.stems_matched += MatchStemToTruth(stem, z, r.scene, *r.world) >= 0;
  }
  for (const EstimatedFruit& fruit : r.estimate.fruits)
    rec.fruits_matched += MatchFruitToTruth(fruit, r.scene, *r.world).valid();
  return true;
}

/// Candidate targets from the estimate: the given fruit, or every estimated fruit on the
/// requested side (against its estimated stem), nearest the robot first.
bool StageSelectCandidates(TrialRun& r) {
  const Scenario& s = r.s;
  const SceneEstimate& e = r.estimate;
  const Eigen::Vector3d base = r.scene.X_WB.translation();
  const int n = static_cast<int>(e.fruits.size());
  if (s.target.index != "auto" && s.target.index != "each") {
    // A numbered target names a real fruit (the experimenter's choice); the oracle and
    // injected estimates list the scene's fruits in the same order.
    const int index = std::stoi(s.target.index);
    const int count = r.scene.FruitCount();
    if (index >= count)
      throw InputError(s.source + ": key 'target.index': value " + s.target.index +
                       " does not exist; the scene has " + std::to_string(count) + " fruits (0.." +
                       std::to_string(count - 1) + ")");
    if (e.mode != "perceived") {
      r.candidates = {index};
      return true;
    }
    // Perceived: the estimated fruit that shows it, if perception found one.
    const FruitRef ref = r.scene.FruitByIndex(index);
    const Eigen::Vector3d p = r.world->FruitPose(ref).translation();
    int best = -1;
    double best_d = 0.05;
    for (int i = 0; i < n; ++i)
      if ((e.fruits[i].p_W_center - p).norm() < best_d) {
        best_d = (e.fruits[i].p_W_center - p).norm();
        best = i;
      }
    if (best < 0)
      return r.Fail("fruit_not_detected", "perception found no fruit within 5 cm of fruit " +
                                              s.target.index + " (" + e.note + ")");
    if (e.fruits[best].stem < 0)
      return r.Fail("stem_not_detected",
                    "perception tied fruit " + s.target.index + " to no stem (" + e.note + ")");
    r.candidates = {best};
    return true;
  }
  if (n == 0) return r.Fail("fruit_not_detected", "the estimate has no fruit (" + e.note + ")");
  std::vector<std::pair<double, int>> order;
  for (int i = 0; i < n; ++i) {
    if (e.fruits[i].stem < 0) continue;
    const Side side = EstimatedSide(e, i, base);
    if (s.target.side != "any" && s.target.side != SideName(side)) continue;
    order.emplace_back((e.fruits[i].p_W_center - base).head<2>().norm(), i);
  }
  std::stable_sort(order.begin(), order.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& o : order) r.candidates.push_back(o.second);
  if (r.candidates.empty() && std::none_of(e.fruits.begin(), e.fruits.end(),
                                           [](const EstimatedFruit& f) { return f.stem >= 0; }))
    return r.Fail("stem_not_detected", "no estimated fruit is tied to a stem among " +
                                           std::to_string(n) + " fruits (" + e.note + ")");
  if (r.candidates.empty())
    return r.Fail(sim::Outcome::kUnreachable, "no fruit on side '" + s.target.side +
                                                  "' of its stem among " + std::to_string(n) +
                                                  " fruits");
  return true;
}

/// Target selection and planning: the first candidate the planner reaches ("auto"), or the
/// given one. The injected error is drawn for each candidate's stem.
bool StagePlan(TrialRun& r) {
  const auto t = Clock::now();
  for (int index : r.candidates) {
    SceneEstimate e = r.estimate;
    if (r.s.stem_estimate.mode == "injected")
      InjectError(r.s.stem_estimate, r.s.seed, index, r.p_W_view, &e);
    r.tried.push_back(PlanFor(e, index, r.scene.X_WB, *r.robot, r.q0, r.planner));
    if (r.tried.back().ok()) break;
  }
  r.Time("plan", t);
  r.chosen = r.tried.back().ok() ? &r.tried.back() : &r.tried.front();
  double plan_wall = 0;
  for (const auto& c : r.tried) plan_wall += c.plan.metrics.total_time_s;
  r.rec.timings_s["planner_internal"] = plan_wall;
  const Planned& p = *r.chosen;
  TrialRecord& rec = r.rec;
  // Scoring against the truth (never read before this point).
  r.target_truth = r.estimate.mode == "perceived"
                       ? MatchFruitToTruth(p.estimate.fruits[p.index], r.scene, *r.world)
                       : r.scene.FruitByIndex(p.index);
  const int views = rec.estimate.views, frames = rec.estimate.frames;
  {
    const EstimateRecord counts = rec.estimate;  // the whole-estimate counts of StageEstimate
    rec.estimate =
        ScoreEstimate(p.estimate, p.index, r.target_truth, r.scene, *r.world, r.p_W_view);
    rec.estimate.stems_found = counts.stems_found;
    rec.estimate.stems_matched = counts.stems_matched;
    rec.estimate.fruits_found = counts.fruits_found;
    rec.estimate.fruits_matched = counts.fruits_matched;
  }
  rec.estimate.views = views;
  rec.estimate.frames = frames;
  rec.target_index = p.index;
  rec.candidates_tried = static_cast<int>(r.tried.size());
  rec.fruit_side = SideName(p.side);
  if (r.target_truth.valid()) {
    rec.target_plant = r.target_truth.plant;
    rec.target_fruit = r.target_truth.fruit;
    const Eigen::Vector3d p_WF = r.world->FruitPose(r.target_truth).translation();
    rec.fruit_center_m = p_WF;
    rec.stem_true_m = r.world->StemAxisAt(r.target_truth.plant, p_WF.z());
    const EstimatedFruit& f = p.estimate.fruits[p.index];
    if (f.stem >= 0) rec.stem_estimate_m = p.estimate.stems[f.stem].AxisAt(p_WF.z());
    rec.stem_error_m = rec.estimate.stem_error_m;
  }
  rec.planner_status =
      p.scene_problem.empty() ? planning::PlannerStatusName(p.plan.status) : "invalid_scene";
  rec.planner_metrics = planning::PlanMetricsToJson(p.plan.metrics, *r.robot, false);
  rec.ik = IkJson(p.plan);
  if (p.goal_ik) {
    rec.ik["goal_reachable"] = p.goal_ik->converged();
    rec.ik["goal_status"] = planning::IkStatusName(p.goal_ik->status);
    rec.ik["goal_position_error_m"] = p.goal_ik->position_error_m;
    rec.ik["goal_attempts"] = p.goal_ik->attempts;
  }
  if (!r.target_truth.valid())
    return r.Fail("fruit_not_detected", "the selected fruit " + std::to_string(p.index) +
                                            " of the estimate matches no real fruit within 5 cm");
  if (p.unreachable()) {
    rec.ik["feasible"] = false;
    rec.ik["reason"] = std::string("no IK solution for the grasp pose: ") +
                       planning::IkStatusName(p.goal_ik->status);
    std::ostringstream out;
    out << "no IK solution for the grasp pose of fruit " << p.index << " ("
        << planning::IkStatusName(p.goal_ik->status) << ", residual " << p.goal_ik->position_error_m
        << " m after " << p.goal_ik->attempts << " attempts)";
    return r.Fail(sim::Outcome::kUnreachable, out.str());
  }
  if (!p.scene_problem.empty())
    return r.Fail(sim::Outcome::kPlannerFailed, "planning scene: " + p.scene_problem);
  if (p.plan.status != planning::PlannerStatus::kSuccess)
    return r.Fail(sim::Outcome::kPlannerFailed, std::string("planner ") +
                                                    planning::PlannerStatusName(p.plan.status) +
                                                    ": " + p.plan.message);
  if (p.plan.trajectory.empty())
    return r.Fail(sim::Outcome::kPlannerFailed,
                  "the planner returned an empty trajectory: " + p.plan.feasibility.reason);
  if (!p.plan.feasibility.feasible) {
    std::string reason = "no feasible joint trajectory to fruit " + std::to_string(p.index) + ": " +
                         p.plan.feasibility.reason;
    if (!p.plan.feasibility.within_joint_limits) {
      const std::string worst = WorstJointLimitExcess(*r.robot, p.plan.trajectory);
      if (!worst.empty()) reason += " (" + worst + ")";
    }
    return r.Fail(sim::Outcome::kUnreachable, reason);
  }
  return true;
}

/// Approach, grasp, cut and carry in Bullet, on the real fruit the estimate showed.
bool StageExecute(TrialRun& r) {
  const Scenario& s = r.s;
  sim::World& world = *r.world;
  world.SetTarget(r.target_truth);
  world.ResetContacts();
  sim::ExecutionOptions eo;
  eo.grasp_position_m = s.thresholds.grasp_position_m;
  eo.grasp_angle_rad = s.thresholds.grasp_angle_deg * std::numbers::pi / 180;
  eo.stem_damage_force_N = s.thresholds.stem_damage_force_N;
  eo.hold_distance_m = s.thresholds.hold_distance_m;
  eo.cut_reach_m = s.thresholds.cut_reach_m;
  eo.grasp_hold_s = s.physics.grasp_hold_s;
  if (!r.options.snapshot_png.empty()) eo.record_every = 12;  // the arm as simulated, drawn
  const Planned& p = *r.chosen;
  std::unique_ptr<sim::TrialVideo> video;
  if (!r.options.video_file.empty()) {
    video = std::make_unique<sim::TrialVideo>(r.options.video_file, sim::ObserverCamera(s), 20.0);
    video->SetOverlay(r.target_truth, r.rec.stem_estimate_m,
                      "cropsim trial: " + s.crop.preset + ", planner " + s.planner_name +
                          ", fruit " + std::to_string(p.index) + " (" + SideName(p.side) + ")");
    eo.on_step = [&video](const sim::World& w) { video->OnStep(w); };
  }
  r.executed = sim::ExecuteHarvest(world, *r.robot, p.plan.trajectory, r.target_truth, eo);
  if (video) video->Finish(world, sim::OutcomeName(r.executed.outcome), r.executed.reason);
  r.rec.timings_s["approach"] = r.executed.approach_wall_s;
  if (r.executed.carry_wall_s > 0) r.rec.timings_s["carry"] = r.executed.carry_wall_s;
  return true;
}

/// The harvest outcome and its metrics.
void StageEvaluate(TrialRun& r) {
  const sim::ExecutionResult& ex = r.executed;
  TrialRecord& rec = r.rec;
  rec.outcome = sim::OutcomeName(ex.outcome);
  rec.reason = ex.reason;
  rec.tracking_error_m = ex.tracking_error_max_m;
  rec.tracking_error_rms_m = ex.tracking_error_rms_m;
  rec.grasp_position_error_m = ex.grasp_position_error_m;
  rec.grasp_residual_m = ex.grasp_residual_m;
  if (ex.grasp_residual_m >= 0) rec.p_TF_grasp_m = ex.p_TF_grasp;
  rec.grasp_angle_error_deg =
      ex.grasp_angle_error_rad < 0 ? -1.0 : ex.grasp_angle_error_rad * 180 / std::numbers::pi;
  rec.cycle_time_s = rec.view_time_s + ex.cycle_time_s;
  rec.contacts = ContactsJson(ex.contacts);
  rec.fruits_knocked_off = ex.fruits_knocked_off;
  rec.cut_distance_m = ex.cut_distance_m;
  rec.swept_foliage_m3 = ex.swept_foliage_m3;
}

void WriteTrialSnapshot(TrialRun& r) {
  const auto t = Clock::now();
  const Planned& p = *r.chosen;
  sim::SnapshotInput in;
  in.scene = &r.scene;
  in.robot = r.robot;
  // The arm as it moved in the simulation (the plan where nothing was executed).
  const auto& qs = r.executed.q_executed.empty() ? p.plan.trajectory.q : r.executed.q_executed;
  for (int k = 0; k <= 5; ++k) in.arm_configurations.push_back(qs[(qs.size() - 1) * k / 5]);
  in.world = r.world.get();
  in.perspective = sim::ObserverCamera(r.s);
  in.p_W_tcp_path = r.executed.p_W_tcp;
  in.target = r.target_truth;
  if (r.rec.stem_estimate_m) in.p_W_stem_estimate = *r.rec.stem_estimate_m;
  in.title = "cropsim trial: " + r.s.crop.preset + ", planner " + r.s.planner_name + ", fruit " +
             std::to_string(p.index) + " (" + SideName(p.side) + "), outcome " + r.rec.outcome;
  sim::WriteSnapshot(in, r.options.snapshot_png);
  r.Time("snapshot", t);
}

TrialRecord RunOne(const Scenario& s, const TrialOptions& options) {
  TrialRun r(s, options);
  const bool executed = StageSettle(r) && StageLook(r) && StageEstimate(r) &&
                        StageSelectCandidates(r) && StagePlan(r) && StageExecute(r);
  if (executed) {
    StageEvaluate(r);
    if (!options.snapshot_png.empty()) WriteTrialSnapshot(r);
  }
  if (r.world) {
    if (!executed) r.rec.contacts = ContactsJson(r.world->contacts());
    r.rec.physics["steps"] = r.world->steps();
  }
  if (options.include_timings)
    r.rec.timings_s["total"] = Since(r.t_total);
  else
    r.rec.timings_s.clear();
  return r.rec;
}

}  // namespace

Eigen::VectorXd BuiltInReadyPose() {
  Eigen::VectorXd q(9);
  q << 0.9887, -1.1521, -0.3677, -0.4183, 2.0617, -1.4514, -0.7456, -0.1784, -1.2115;
  return q;
}

RobotModel LoadTrialRobot(const Scenario& s) {
  if (s.robot.urdf.empty()) return BuiltInArm();
  try {
    return LoadRobotModel(s.robot.urdf, s.robot.base_link, s.robot.tip_link);
  } catch (const InputError& e) {
    throw InputError(s.source + ": key 'robot.urdf': value '" + s.robot.urdf + "': " + e.what());
  }
}

void ValidateScenario(const Scenario& s, const RobotModel& robot) {
  PlannerFromScenario(s);
  StartConfiguration(s, robot);
  for (const CameraConfig& c : s.cameras) sim::ValidateCamera(c, robot, s.source);
}

Eigen::VectorXd TrialStartConfiguration(const Scenario& s, const RobotModel& robot) {
  return StartConfiguration(s, robot);
}

std::string EffectiveScenarioYaml(const Scenario& s) {
  Scenario full = s;
  const planning::PlannerConfig c = PlannerFromScenario(s);
  YAML::Node n(YAML::NodeType::Map);
  n["name"] = s.planner_name;
  n["heuristic"]["entry_radius_m"] = c.heuristic.entry_radius_m;
  n["heuristic"]["s_a"] = c.heuristic.s_a;
  n["heuristic"]["s_e"] = c.heuristic.s_e;
  n["heuristic"]["length_scale_m"] = c.heuristic.length_scale_m;
  n["heuristic"]["entry_radius"] = c.heuristic_entry_from_gripper ? "gripper" : "fixed";
  n["heuristic"]["entry_margin_m"] = c.heuristic_entry_margin_m;
  const auto& d = c.navfn.descent;
  n["navfn"]["kappa"] = d.kappa;
  n["navfn"]["goal_tolerance_m"] = d.goal_tolerance_m;
  n["navfn"]["max_step_m"] = d.max_step_m;
  n["navfn"]["clearance_step_fraction"] = d.clearance_step_fraction;
  n["navfn"]["stall_step_m"] = d.stall_step_m;
  n["navfn"]["max_iterations"] = d.max_iterations;
  n["navfn"]["stem_margin_m"] = c.navfn.stem_margin_m;
  n["navfn"]["obstacle_margin_m"] = c.navfn.obstacle_margin_m;
  n["navfn"]["include_other_obstacles"] = c.navfn.include_other_obstacles;
  n["navfn"]["resample_spacing_m"] = c.navfn.resample_spacing_m;
  n["navfn"]["footprint"] = c.navfn_gripper_footprint ? "gripper" : "tcp";
  n["navfn"]["approach_extra_m"] = c.navfn.approach_extra_m;
  n["navfn"]["jaw_margin_m"] = c.navfn.jaw_margin_m;
  n["gripper_check"] = c.gripper_check;
  n["limits"]["tcp_speed_max_m_s"] = c.limits.tcp_speed_max_m_s;
  n["limits"]["tcp_angular_speed_max_rad_s"] = c.limits.tcp_angular_speed_max_rad_s;
  n["limits"]["min_duration_s"] = c.limits.min_duration_s;
  const planning::IkOptions& o = c.ik;
  n["ik"]["damping_max"] = o.damping_max;
  n["ik"]["singular_threshold"] = o.singular_threshold;
  n["ik"]["gain_position"] = o.gain_position;
  n["ik"]["gain_orientation"] = o.gain_orientation;
  n["ik"]["null_space_gain"] = o.null_space_gain;
  n["ik"]["weight_joint_limits"] = o.weight_joint_limits;
  n["ik"]["weight_self_collision"] = o.weight_self_collision;
  n["ik"]["self_collision_margin_m"] = o.self_collision_margin_m;
  n["ik"]["weight_obstacles"] = o.weight_obstacles;
  n["ik"]["obstacle_margin_m"] = o.obstacle_margin_m;
  n["ik"]["integrator"] = o.integrator == planning::IkIntegrator::kEuler ? "euler" : "rk4";
  n["ik"]["saturate_joint_limits"] = o.saturate_joint_limits;
  n["ik"]["max_restarts"] = o.max_restarts;
  n["ik"]["seed"] = o.seed;
  n["sample_rate_hz"] = c.sample_rate_hz;
  n["max_time_scaling_rounds"] = c.max_time_scaling_rounds;
  n["joint_speed_margin"] = c.joint_speed_margin;
  n["max_duration_s"] = c.max_duration_s;
  n["max_trajectory_samples"] = c.max_trajectory_samples;
  n["time_scaling_min_gain"] = c.time_scaling_min_gain;
  n["max_position_error_m"] = c.max_position_error_m;
  n["max_orientation_error_rad"] = c.max_orientation_error_rad;
  n["start_pose_tolerance_m"] = c.start_pose_tolerance_m;
  n["start_pose_tolerance_rad"] = c.start_pose_tolerance_rad;
  full.planner = n;
  return ScenarioToYamlString(full);
}

json InternalErrorRecord(const Scenario& scenario, const std::string& message) {
  TrialRecord rec =
      TrialRecord::InternalError("internal error (a bug in cropsim, please report it): " + message);
  rec.seed = scenario.seed;
  rec.scenario_digest = ScenarioDigest(scenario);
  rec.crop_preset = scenario.crop.preset;
  rec.planner = scenario.planner_name;
  rec.stem_estimate_mode = scenario.stem_estimate.mode;
  rec.estimate.mode = scenario.stem_estimate.mode;
  return rec.ToJson();
}

bool TrialOptions::IsValid(std::string* why) const {
  std::string out;
  const std::string snapshot_ext = std::filesystem::path(snapshot_png).extension().string();
  const std::string video_ext = std::filesystem::path(video_file).extension().string();
  if (!snapshot_png.empty() && snapshot_ext != ".png")
    out = "snapshot_png = '" + snapshot_png + "'; expected a file ending in .png";
  else if (!video_file.empty() && video_file.back() != '/' && video_ext != ".mp4" &&
           video_ext != ".avi")
    out = "video_file = '" + video_file + "'; expected .mp4, .avi or a folder ending in /";
  if (why) *why = out;
  return out.empty();
}

TrialRecord RunTrialRecord(const Scenario& scenario, const TrialOptions& options) {
  std::string why;
  if (!options.IsValid(&why)) throw InputError("trial options: " + why);
  if (scenario.target.index != "each") return RunOne(scenario, options);
  Scenario one = scenario;
  one.target.index = "auto";
  return RunOne(one, options);
}

json RunTrial(const Scenario& scenario, const TrialOptions& options) {
  return RunTrialRecord(scenario, options).ToJson();
}

std::vector<json> RunTrials(const Scenario& scenario, const TrialOptions& options) {
  if (scenario.target.index != "each") return {RunTrial(scenario, options)};
  const SceneSpec scene =
      sim::GenerateGreenhouse(scenario.crop, sim::RobotBasePose(scenario.robot), scenario.seed);
  std::vector<json> out;
  for (int index : Candidates(scenario, scene)) {
    Scenario one = scenario;
    one.target.index = std::to_string(index);
    TrialOptions o = options;
    if (!o.snapshot_png.empty()) o.snapshot_png.clear();
    o.video_file.clear();  // one trial per file
    out.push_back(RunOne(one, o).ToJson());
  }
  return out;
}

}  // namespace cropsim::trial
