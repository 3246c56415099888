#include "trial/trial.h"

#include <algorithm>
#include <filesystem>

#include "core/error.h"
#include "core/process.h"
#include "planning/ik.h"
#include "sim/camera_rig.h"
#include "sim/greenhouse.h"
#include "trial/trial_run.h"

namespace cropsim::trial {
namespace {

using nlohmann::json;
using namespace run;  // the stages (trial_run.h)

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

/// The stages in order (trial_run.h): each returns false when the record is final.
TrialRecord RunOne(const Scenario& s, const TrialOptions& options) {
  TrialRun r(s, options);
  const bool executed = StageSettle(r) && StageLook(r) && StageEstimate(r) &&
                        StageSelectCandidates(r) && StagePlan(r) && StageExecute(r);
  if (executed) {
    StageEvaluate(r);
    if (!options.snapshot_png.empty()) WriteTrialSnapshot(r);
  }
  if (r.video && r.world) {  // the last frame says how the trial ended, wherever it did
    if (!executed && r.chosen) WatchHarvest(r);
    r.video->Finish(*r.world, r.rec.outcome, r.rec.reason);
  }
  if (r.world) {
    if (!executed) r.rec.contacts = ContactsJson(r.world->contacts());
    r.rec.physics["steps"] = r.world->steps();
  }
  if (options.include_timings)
    r.rec.timings_s["total"] = Since(r.t_total);
  else
    r.rec.timings_s.clear();
  if (!options.record_dir.empty()) RecordTrial(r, !r.tried.empty() || !r.selection.outcome.empty());
  return r.rec;
}

}  // namespace

void ValidateScenario(const Scenario& s, const RobotModel& robot) {
  PlannerFromScenario(s);
  TrialStartConfiguration(s, robot);
  for (const CameraConfig& c : s.cameras) sim::ValidateCamera(c, robot, s.source);
  const std::vector<std::string>& command = s.stem_estimate.command;
  if (s.stem_estimate.mode == "external" && command.empty())
    throw InputError(s.source +
                     ": key 'stem_estimate.command' is empty; mode external needs "
                     "the detector's argument vector");
  if (s.stem_estimate.mode == "external" && FindProgram(command[0]).empty())
    throw InputError(s.source + ": key 'stem_estimate.command': program '" + command[0] +
                     "' not found (" +
                     (command[0].find('/') == std::string::npos
                          ? "no executable file of that name on PATH"
                          : "not an executable file; relative paths are from the working "
                            "folder") +
                     ")");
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
    if (!o.record_dir.empty()) o.record_dir += "/target_" + std::to_string(index);
    if (!o.detector_dir.empty()) o.detector_dir += "/target_" + std::to_string(index);
    out.push_back(RunOne(one, o).ToJson());
  }
  return out;
}

}  // namespace cropsim::trial