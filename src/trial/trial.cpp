#include "trial/trial.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <optional>
#include <sstream>

#include "core/config.h"
#include "core/error.h"
#include "core/random.h"
#include "planning/harvest.h"
#include "planning/ik.h"
#include "sim/camera_rig.h"
#include "sim/execution.h"
#include "sim/greenhouse.h"
#include "sim/snapshot.h"
#include "sim/world.h"

namespace cropsim::trial {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

json Vec(const Eigen::Vector3d& v) { return json::array({v.x(), v.y(), v.z()}); }

/// The scenario's `planner` mapping in the planning library's layout (`name` is its `planner`).
YAML::Node PlannerNode(const Scenario& s) {
  YAML::Node out(YAML::NodeType::Map);
  if (s.planner.IsMap())
    for (const auto& kv : s.planner)
      out[kv.first.as<std::string>() == "name" ? "planner" : kv.first.as<std::string>()] =
          kv.second;
  out["planner"] = s.planner_name;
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

/// Fruits that the target selector may pick, nearest the robot first.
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

/// Direction of the stem axis near height z in W (from the simulated segments).
Eigen::Vector3d StemDirection(const sim::World& world, int plant, double z) {
  const Eigen::Vector3d d = world.StemAxisAt(plant, z + 0.03) - world.StemAxisAt(plant, z - 0.03);
  return d.norm() > 1e-9 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::UnitZ();
}

Eigen::Vector3d InjectedOffset(const Scenario& s, const Eigen::Vector3d& p_WS,
                               const Eigen::Vector3d& p_Wbase) {
  if (s.stem_estimate.mode == "oracle" || s.stem_estimate.error_m == 0)
    return Eigen::Vector3d::Zero();
  Rng rng(DeriveSeed(s.seed, "stem_estimate"));
  Eigen::Vector2d radial = (p_Wbase - p_WS).head<2>();
  radial = radial.norm() > 1e-9 ? Eigen::Vector2d(radial.normalized()) : Eigen::Vector2d::UnitX();
  Eigen::Vector2d dir;
  if (s.stem_estimate.direction == "radial") {
    dir = radial;
  } else if (s.stem_estimate.direction == "lateral") {
    dir = Eigen::Vector2d(-radial.y(), radial.x()) * (rng.Uniform() < 0.5 ? -1.0 : 1.0);
  } else {
    const double a = rng.Uniform(-std::numbers::pi, std::numbers::pi);
    dir = Eigen::Vector2d(std::cos(a), std::sin(a));
  }
  return s.stem_estimate.error_m * Eigen::Vector3d(dir.x(), dir.y(), 0);
}

struct Planned {
  int index = -1;
  FruitRef ref;
  Eigen::Vector3d p_W_fruit, stem_true, stem_estimate;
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

Planned PlanFor(const Scenario& s, const SceneSpec& scene, const sim::World& world,
                const RobotModel& robot, const Eigen::VectorXd& q0,
                const planning::PlannerConfig& config, int index) {
  Planned p;
  p.index = index;
  p.ref = scene.FruitByIndex(index);
  const Eigen::Isometry3d X_BW = scene.X_WB.inverse();
  const Eigen::Vector3d base = scene.X_WB.translation();
  p.p_W_fruit = world.FruitPose(p.ref).translation();
  p.stem_true = world.StemAxisAt(p.ref.plant, p.p_W_fruit.z());
  p.stem_estimate = p.stem_true + InjectedOffset(s, p.stem_true, base);
  p.side = FruitSide(p.p_W_fruit, p.stem_true, base);

  planning::PlanningScene& ps = p.scene;
  RobotData data(robot);
  ForwardKinematics(robot, q0, &data);
  ps.w_start = WFromPose(data.X_BT);
  ps.fruit.p_BC = X_BW * p.p_W_fruit;
  ps.fruit.radius_m = 0.5 * scene.fruit(p.ref).diameter_m;
  ps.stem.p_BA = X_BW * p.stem_estimate;
  ps.stem.direction = X_BW.linear() * StemDirection(world, p.ref.plant, p.p_W_fruit.z());
  ps.stem.radius_m = scene.plants[p.ref.plant].stem[scene.fruit(p.ref).segment].radius_m;
  for (int k = 0; k < static_cast<int>(scene.plants.size()); ++k) {
    if (k != p.ref.plant) {
      planning::CylinderObstacle c;
      c.p_BA = X_BW * world.StemAxisAt(k, p.p_W_fruit.z());
      c.direction = X_BW.linear() * StemDirection(world, k, p.p_W_fruit.z());
      c.radius_m = scene.plants[k].stem.front().radius_m;
      ps.other_stems.push_back(c);
    }
    for (int f = 0; f < static_cast<int>(scene.plants[k].fruits.size()); ++f) {
      if (k == p.ref.plant && f == p.ref.fruit) continue;
      planning::SphereObstacle o;
      o.p_BC = X_BW * world.FruitPose({k, f}).translation();
      o.radius_m = 0.5 * scene.plants[k].fruits[f].diameter_m;
      ps.other_fruits.push_back(o);
    }
  }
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

json MetricsJson(const planning::PlanMetrics& m) {
  // planning_time_s and total_time_s are wall-clock: they go to timings_s.
  return {{"path_length_m", m.path_length_m},
          {"duration_s", m.duration_s},
          {"min_stem_distance_before_grasp_m", m.min_stem_distance_before_grasp_m},
          {"min_stem_clearance_before_grasp_m", m.min_stem_clearance_before_grasp_m},
          {"min_obstacle_clearance_m", m.min_obstacle_clearance_m},
          {"tcp_swept_area_m2", m.tcp_swept_area_m2},
          {"arm_swept_area_m2", m.arm_swept_area_m2},
          {"max_tcp_speed_m_s", m.max_tcp_speed_m_s},
          {"max_joint_speed_ratio", m.max_joint_speed_ratio},
          {"time_scaling_rounds", m.time_scaling_rounds}};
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

json RunOne(const Scenario& s, const TrialOptions& options) {
  const auto t_total = Clock::now();
  json timings = json::object();
  RobotModel owned;
  const RobotModel* robot = options.robot;
  if (!robot) {
    owned = LoadTrialRobot(s);
    robot = &owned;
  }
  const planning::PlannerConfig planner = PlannerFromScenario(s);
  const Eigen::VectorXd q0 = StartConfiguration(s, *robot);

  auto t = Clock::now();
  const SceneSpec scene = sim::GenerateGreenhouse(s.crop, sim::RobotBasePose(s.robot), s.seed);
  timings["scene"] = Since(t);
  const std::vector<int> candidates = Candidates(s, scene);

  json rec;
  rec["outcome"] = "";
  rec["reason"] = "";
  rec["seed"] = s.seed;
  rec["scenario_digest"] = ScenarioDigest(s);
  rec["crop_preset"] = s.crop.preset;
  rec["planner"] = s.planner_name;
  rec["stem_estimate_mode"] = s.stem_estimate.mode;
  // Every key is present in every record (null or -1 where a stage did not run).
  for (const char* k : {"target", "fruit_center_m", "fruit_side", "stem_true_m", "stem_estimate_m",
                        "stem_error_m", "planner_status", "planner_metrics", "ik"})
    rec[k] = nullptr;
  rec["tracking_error_m"] = -1.0;
  rec["tracking_error_rms_m"] = -1.0;
  rec["grasp_position_error_m"] = -1.0;
  rec["grasp_residual_m"] = -1.0;
  rec["p_TF_grasp_m"] = nullptr;
  rec["grasp_angle_error_deg"] = -1.0;
  rec["cycle_time_s"] = 0.0;
  rec["contacts"] = ContactsJson(sim::ContactSummary{});
  rec["fruits_knocked_off"] = 0;

  t = Clock::now();
  sim::World world(scene, *robot, q0, sim::WorldOptionsFrom(s.physics));
  timings["build"] = Since(t);
  t = Clock::now();
  // The planner must see the plant as it hangs, not as it was generated: settle_s is the
  // minimum, then until every plant body is at rest (the oracle's fruit and stem positions).
  sim::SettleToRestOptions so;
  so.min_s = s.physics.settle_s;
  so.max_s = std::max(so.max_s, s.physics.settle_s);
  const sim::SettleToRestResult settle = sim::SettleToRest(world, q0, so);
  const bool settled = settle.ok;
  timings["settle"] = Since(t);
  rec["physics"] = {{"rate_hz", s.physics.rate_hz},
                    {"bodies", world.body_count()},
                    {"constraints", world.constraint_count()},
                    {"settle_s", settle.time_s},
                    {"settled_at_rest", settle.at_rest},
                    {"settle_max_stem_fruit_speed_m_s", settle.max_stem_fruit_speed_m_s}};

  auto finish = [&](json& r) {
    r["physics"]["steps"] = world.steps();
    if (options.include_timings) {
      timings["total"] = Since(t_total);
      r["timings_s"] = timings;
    }
    return r;
  };
  if (!settled) {
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kSimulationDiverged);
    rec["reason"] = "simulation diverged while the plants settled: " + *world.diverged();
    return finish(rec);
  }
  if (candidates.empty()) {
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kUnreachable);
    rec["reason"] = "no fruit on side '" + s.target.side + "' of its stem among " +
                    std::to_string(scene.FruitCount()) + " fruits";
    return finish(rec);
  }

  // Target selection: the first candidate the planner reaches ("auto"), or the given one.
  t = Clock::now();
  std::vector<Planned> tried;
  for (int index : candidates) {
    tried.push_back(PlanFor(s, scene, world, *robot, q0, planner, index));
    if (tried.back().ok()) break;
  }
  timings["plan"] = Since(t);
  const Planned& p = tried.back().ok() ? tried.back() : tried.front();
  double plan_wall = 0;
  for (const auto& c : tried) plan_wall += c.plan.metrics.total_time_s;
  timings["planner_internal"] = plan_wall;
  rec["target"] = {{"index", p.index},
                   {"plant", p.ref.plant},
                   {"fruit", p.ref.fruit},
                   {"candidates_tried", tried.size()}};
  rec["fruit_center_m"] = Vec(p.p_W_fruit);
  rec["fruit_side"] = SideName(p.side);
  rec["stem_true_m"] = Vec(p.stem_true);
  rec["stem_estimate_m"] = Vec(p.stem_estimate);
  rec["stem_error_m"] = (p.stem_estimate - p.stem_true).norm();
  rec["planner_status"] =
      p.scene_problem.empty() ? planning::PlannerStatusName(p.plan.status) : "invalid_scene";
  rec["planner_metrics"] = MetricsJson(p.plan.metrics);
  rec["ik"] = IkJson(p.plan);
  rec["contacts"] = ContactsJson(world.contacts());
  if (p.goal_ik) {
    rec["ik"]["goal_reachable"] = p.goal_ik->converged();
    rec["ik"]["goal_status"] = planning::IkStatusName(p.goal_ik->status);
    rec["ik"]["goal_position_error_m"] = p.goal_ik->position_error_m;
    rec["ik"]["goal_attempts"] = p.goal_ik->attempts;
  }
  if (p.unreachable()) {
    rec["ik"]["feasible"] = false;
    rec["ik"]["reason"] = std::string("no IK solution for the grasp pose: ") +
                          planning::IkStatusName(p.goal_ik->status);
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kUnreachable);
    std::ostringstream out;
    out << "no IK solution for the grasp pose of fruit " << p.index << " ("
        << planning::IkStatusName(p.goal_ik->status) << ", residual " << p.goal_ik->position_error_m
        << " m after " << p.goal_ik->attempts << " attempts)";
    rec["reason"] = out.str();
    return finish(rec);
  }
  if (!p.scene_problem.empty()) {
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kPlannerFailed);
    rec["reason"] = "planning scene: " + p.scene_problem;
    return finish(rec);
  }
  if (p.plan.status != planning::PlannerStatus::kSuccess) {
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kPlannerFailed);
    rec["reason"] = std::string("planner ") + planning::PlannerStatusName(p.plan.status) + ": " +
                    p.plan.message;
    return finish(rec);
  }
  if (p.plan.trajectory.empty()) {
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kPlannerFailed);
    rec["reason"] = "the planner returned an empty trajectory: " + p.plan.feasibility.reason;
    return finish(rec);
  }
  if (!p.plan.feasibility.feasible) {
    rec["outcome"] = sim::OutcomeName(sim::Outcome::kUnreachable);
    rec["reason"] = "no feasible joint trajectory to fruit " + std::to_string(p.index) + ": " +
                    p.plan.feasibility.reason;
    if (!p.plan.feasibility.within_joint_limits) {
      const std::string worst = WorstJointLimitExcess(*robot, p.plan.trajectory);
      if (!worst.empty()) rec["reason"] = rec["reason"].get<std::string>() + " (" + worst + ")";
    }
    return finish(rec);
  }

  world.SetTarget(p.ref);
  world.ResetContacts();
  sim::ExecutionOptions eo;
  eo.grasp_position_m = s.thresholds.grasp_position_m;
  eo.grasp_angle_rad = s.thresholds.grasp_angle_deg * std::numbers::pi / 180;
  eo.stem_force_N = s.thresholds.stem_force_N;
  eo.stem_impulse_Ns = s.thresholds.stem_impulse_Ns;
  eo.hold_distance_m = s.thresholds.hold_distance_m;
  eo.grasp_hold_s = s.physics.grasp_hold_s;
  const sim::ExecutionResult ex = sim::ExecuteHarvest(world, *robot, p.plan.trajectory, p.ref, eo);
  timings["approach"] = ex.approach_wall_s;
  if (ex.carry_wall_s > 0) timings["carry"] = ex.carry_wall_s;  // only when grasped
  rec["outcome"] = sim::OutcomeName(ex.outcome);
  rec["reason"] = ex.reason;
  rec["tracking_error_m"] = ex.tracking_error_max_m;
  rec["tracking_error_rms_m"] = ex.tracking_error_rms_m;
  rec["grasp_position_error_m"] = ex.grasp_position_error_m;
  rec["grasp_residual_m"] = ex.grasp_residual_m;
  if (ex.grasp_residual_m >= 0) rec["p_TF_grasp_m"] = Vec(ex.p_TF_grasp);
  rec["grasp_angle_error_deg"] =
      ex.grasp_angle_error_rad < 0 ? -1.0 : ex.grasp_angle_error_rad * 180 / std::numbers::pi;
  rec["cycle_time_s"] = ex.cycle_time_s;
  rec["contacts"] = ContactsJson(ex.contacts);
  rec["fruits_knocked_off"] = ex.fruits_knocked_off;

  if (!options.snapshot_png.empty()) {
    t = Clock::now();
    sim::SnapshotInput in;
    in.scene = &scene;
    in.robot = robot;
    const auto& traj = p.plan.trajectory;
    for (int k = 0; k <= 5; ++k)
      in.arm_configurations.push_back(traj.q[(traj.q.size() - 1) * k / 5]);
    in.p_W_tcp_path = ex.p_W_tcp;
    in.target = p.ref;
    in.p_W_stem_estimate = p.stem_estimate;
    in.title = "cropsim trial: " + s.crop.preset + ", planner " + s.planner_name + ", fruit " +
               std::to_string(p.index) + " (" + SideName(p.side) + "), outcome " +
               rec["outcome"].get<std::string>();
    sim::WriteSnapshot(in, options.snapshot_png);
    timings["snapshot"] = Since(t);
  }
  return finish(rec);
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
  n["max_position_error_m"] = c.max_position_error_m;
  n["max_orientation_error_rad"] = c.max_orientation_error_rad;
  n["start_pose_tolerance_m"] = c.start_pose_tolerance_m;
  n["start_pose_tolerance_rad"] = c.start_pose_tolerance_rad;
  full.planner = n;
  return ScenarioToYamlString(full);
}

json RunTrial(const Scenario& scenario, const TrialOptions& options) {
  if (scenario.target.index != "each") return RunOne(scenario, options);
  Scenario one = scenario;
  one.target.index = "auto";
  return RunOne(one, options);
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
    out.push_back(RunOne(one, o));
  }
  return out;
}

}  // namespace cropsim::trial
