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
#include "core/process.h"
#include "core/random.h"
#include "datasets/dataset.h"
#include "datasets/external_detector.h"
#include "perception/io.h"
#include "perception/pipeline.h"
#include "planning/harvest.h"
#include "planning/ik.h"
#include "sim/camera_rig.h"
#include "sim/execution.h"
#include "sim/frame_io.h"
#include "sim/greenhouse.h"
#include "sim/snapshot.h"
#include "sim/video.h"
#include "sim/world.h"
#include "trial/look.h"
#include "trial/scene_estimate.h"
#include "trial/stages.h"

namespace cropsim::trial {
namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

double Since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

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
  perception::PerceivedScene perceived;  // perceived mode: what perception reported
  SceneEstimate truth_at_estimate;       // recording: the settled plants when estimated
  Selection selection;
  std::vector<int> candidates;  // estimated fruits the selector may pick, in order
  std::vector<Planned> tried;
  const Planned* chosen = nullptr;
  FruitRef target_truth;  // the real fruit the chosen estimate shows
  sim::ExecutionResult executed;
  std::unique_ptr<sim::TrialVideo> video;  // options.video_file: watching the look and harvest

  TrialRun(const Scenario& scenario, const TrialOptions& o) : s(scenario), options(o) {}
  void Time(const char* stage, Clock::time_point t0) { rec.timings_s[stage] += Since(t0); }
  bool Fail(sim::Outcome outcome, const std::string& reason) {
    return Fail(sim::OutcomeName(outcome), reason);
  }
  bool Fail(const std::string& outcome, const std::string& reason) {
    rec.outcome = outcome;
    rec.reason = reason;
    // Nothing was selected: the target's errors are unknown, the detection flags say why.
    if (outcome == "fruit_not_detected" || outcome == "stem_not_detected" ||
        outcome == "detector_failed") {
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
  r.q0 = TrialStartConfiguration(s, *r.robot);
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

/// Perceived and external modes: the viewing poses and their frames (the world moves as it does).
bool StageLook(TrialRun& r) {
  if (!r.options.video_file.empty())
    r.video =
        std::make_unique<sim::TrialVideo>(r.options.video_file, sim::ObserverCamera(r.s), 20.0);
  if (r.s.stem_estimate.mode != "perceived" && r.s.stem_estimate.mode != "external") return true;
  const auto t = Clock::now();
  LookWatch watch;
  if (r.video) {
    const CameraConfig camera = sim::FindCamera(r.s, r.s.look.camera);
    r.video->SetTitle("cropsim trial: " + r.s.crop.preset + ", planner " + r.s.planner_name + ", " +
                      r.s.stem_estimate.mode + ": looking with '" + camera.name + "' (" +
                      camera.noise + ")");
    const Eigen::Vector3d p_W_target = LookTarget(r.s, r.scene);
    std::vector<Eigen::Vector3d> cameras;
    if (camera.mount == "eye_in_hand")
      for (const auto& X_WC : ViewingPoses(r.s.look, p_W_target, r.scene.X_WB.translation()))
        cameras.push_back(X_WC.translation());
    r.video->SetLookTarget(p_W_target, cameras);
    watch.on_step = [&r](const sim::World& w, const std::string& phase) {
      r.video->SetStage(phase);
      r.video->OnStep(w);
    };
    watch.on_frame = [&r](const DepthFrame& f, int view) {
      r.video->AddCameraFrame(f, "view " + std::to_string(view));
    };
  }
  r.look = Look(r.s, r.scene, *r.robot, r.planner.ik, r.q0, r.world.get(), watch);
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

/// The external detector's run for this trial: its frames folder is options.detector_dir,
/// else DIR/detector of a recording, else a temporary folder (removed afterwards).
datasets::DetectorOptions DetectorOptionsFor(const TrialRun& r) {
  datasets::DetectorOptions o;
  o.command = r.s.stem_estimate.command;
  o.timeout_s = r.s.stem_estimate.timeout_s;
  o.dir = !r.options.detector_dir.empty() ? r.options.detector_dir
          : !r.options.record_dir.empty() ? r.options.record_dir + "/detector"
                                          : "";
  o.provenance = {{"source", "cropsim trial (frames for an external detector)"},
                  {"seed", r.s.seed},
                  {"scenario_digest", r.rec.scenario_digest},
                  {"crop_preset", r.s.crop.preset}};
  return o;
}

/// What the planner will know. Oracle and injected read the settled world (the injected
/// error is drawn per target in StagePlan: it depends on which fruit is the target);
/// perceived runs perception on the frames and nothing else.
bool StageEstimate(TrialRun& r) {
  const auto t = Clock::now();
  if (r.s.stem_estimate.mode == "perceived") {
    const perception::Pipeline pipeline(PerceptionOptions(r.s));
    r.perceived = pipeline.Run(r.look.frames);
    r.estimate = EstimateFromPerception(r.perceived);
  } else if (r.s.stem_estimate.mode == "external") {
    const datasets::DetectorOptions o = DetectorOptionsFor(r);
    const datasets::DetectorResult d = datasets::RunExternalDetector(r.look.frames, o);
    r.rec.detector = d.ToJson(o);
    r.rec.timings_s["detector"] = d.wall_s;
    if (!d.ok()) return r.Fail("detector_failed", d.reason);
    r.perceived = d.scene;
    r.estimate = ExternalEstimate(r.perceived);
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
  if (!r.options.record_dir.empty()) r.truth_at_estimate = OracleEstimate(r.scene, *r.world);
  return true;
}

/// Candidate targets from the estimate: the given fruit, or every estimated fruit on the
/// requested side (against its estimated stem), nearest the robot first (trial/stages.h).
bool StageSelectCandidates(TrialRun& r) {
  const Scenario& s = r.s;
  std::optional<Eigen::Vector3d> p_W_numbered;
  if (s.target.index != "auto" && s.target.index != "each") {
    // A numbered target names a real fruit (the experimenter's choice).
    const int index = std::stoi(s.target.index);
    const int count = r.scene.FruitCount();
    if (index >= count)
      throw InputError(s.source + ": key 'target.index': value " + s.target.index +
                       " does not exist; the scene has " + std::to_string(count) + " fruits (0.." +
                       std::to_string(count - 1) + ")");
    p_W_numbered = r.world->FruitPose(r.scene.FruitByIndex(index)).translation();
  }
  r.selection = SelectCandidates(s, r.estimate, r.scene.X_WB.translation(), p_W_numbered);
  r.candidates = r.selection.candidates;
  if (r.candidates.empty()) return r.Fail(r.selection.outcome, r.selection.reason);
  return true;
}

/// Target selection and planning: the first candidate the planner reaches ("auto"), or the
/// given one. The injected error is drawn for each candidate's stem.
bool StagePlan(TrialRun& r) {
  const auto t = Clock::now();
  std::function<void(int, SceneEstimate*)> perturb;
  if (r.s.stem_estimate.mode == "injected")
    perturb = [&r](int index, SceneEstimate* e) {
      InjectError(r.s.stem_estimate, r.s.seed, index, r.p_W_view, e);
    };
  r.tried =
      PlanCandidates(r.candidates, r.estimate, r.scene.X_WB, *r.robot, r.q0, r.planner, perturb);
  r.Time("plan", t);
  r.chosen = &ChosenPlan(r.tried);
  double plan_wall = 0;
  for (const auto& c : r.tried) plan_wall += c.plan.metrics.total_time_s;
  r.rec.timings_s["planner_internal"] = plan_wall;
  const Planned& p = *r.chosen;
  TrialRecord& rec = r.rec;
  // Scoring against the truth (never read before this point).
  r.target_truth = r.estimate.mode == "perceived" || r.estimate.mode == "external"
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
  rec.planner_metrics = MetricsJson(p.plan.metrics, *r.robot);
  rec.ik = IkJson(p);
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

/// The video's harvest overlay: the target, the planner's stem estimate, the title.
void WatchHarvest(TrialRun& r) {
  const Planned& p = *r.chosen;
  r.video->SetOverlay(r.target_truth, r.rec.stem_estimate_m,
                      "cropsim trial: " + r.s.crop.preset + ", planner " + r.s.planner_name + ", " +
                          r.s.stem_estimate.mode + ", fruit " + std::to_string(p.index) + " (" +
                          SideName(p.side) + ")");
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
  if (!r.options.snapshot_png.empty() || !r.options.record_dir.empty())
    eo.record_every = 12;  // the arm as simulated, drawn or recorded
  if (r.video) {
    WatchHarvest(r);
    eo.on_step = [&r](const sim::World& w) { r.video->OnStep(w); };
  }
  r.executed = sim::ExecuteHarvest(world, *r.robot, r.chosen->plan.trajectory, r.target_truth, eo);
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

/// The trial as a dataset (datasets/README.md): what replay needs to rerun the stages after
/// the frames, and what it compares against.
void RecordTrial(const TrialRun& r, bool estimated) {
  const Scenario& s = r.s;
  datasets::Dataset d;
  d.provenance = {{"source", "cropsim trial"},
                  {"seed", s.seed},
                  {"scenario_digest", r.rec.scenario_digest},
                  {"scene_digest", r.rec.scene_digest},
                  {"crop_preset", s.crop.preset},
                  {"stem_estimate_mode", s.stem_estimate.mode}};
  d.scenario_yaml = ScenarioToYamlString(s);
  d.effective_scenario = EffectiveScenarioYaml(s);
  if (s.stem_estimate.mode == "perceived") {
    const perception::PipelineOptions o = PerceptionOptions(s);
    d.perception = {{"stem_radius_min_m", o.stem_radius_min_m},
                    {"stem_radius_max_m", o.stem_radius_max_m},
                    {"depth_sigma_per_m2", o.depth_sigma_per_m2},
                    {"seed", o.seed}};
  }
  d.X_WB = r.scene.X_WB;
  d.frames = r.look.frames;
  if (estimated) {
    json truth = EstimateToJson(r.truth_at_estimate);
    for (int i = 0; i < r.scene.FruitCount(); ++i) {
      const FruitRef ref = r.scene.FruitByIndex(i);
      truth["fruits"][i]["plant"] = ref.plant;
      truth["fruits"][i]["fruit"] = ref.fruit;
      truth["fruits"][i]["diameter_m"] = r.scene.fruit(ref).diameter_m;
    }
    json leaves = json::array();
    for (int p = 0; p < static_cast<int>(r.scene.plants.size()); ++p)
      for (const LeafSpec& l : r.scene.plants[p].leaves)
        leaves.push_back({{"plant", p},
                          {"attach_m", {l.p_W_attach.x(), l.p_W_attach.y(), l.p_W_attach.z()}},
                          {"azimuth_rad", l.azimuth_rad},
                          {"pitch_down_rad", l.pitch_down_rad},
                          {"blade_length_m", l.blade_length_m},
                          {"blade_width_m", l.blade_width_m}});
    truth["leaves_as_generated"] = leaves;
    truth["mode"] = "truth";
    truth["note"] = "settled stems and fruits when the estimate was made; leaves as generated";
    truth["X_WB"] = datasets::PoseToJson(r.scene.X_WB);
    d.ground_truth = truth;
    d.outputs = PlanOutputsJson(r.estimate, r.selection, r.tried, *r.robot);
    if (s.stem_estimate.mode == "perceived" || s.stem_estimate.mode == "external") {
      json p = perception::SceneToJson(r.perceived);
      p.erase("timings_ms");
      d.outputs["perceived_scene"] = p;
    }
    if (s.stem_estimate.mode == "external") d.outputs["detector"] = r.rec.detector;
  }
  d.record = r.rec.ToJson();
  json q = json::array(), tcp = json::array();
  for (const auto& qk : r.executed.q_executed)
    q.push_back(std::vector<double>(qk.data(), qk.data() + qk.size()));
  for (size_t k = 0; k < r.executed.p_W_tcp.size(); k += 12) {
    const Eigen::Vector3d& p = r.executed.p_W_tcp[k];
    tcp.push_back({p.x(), p.y(), p.z()});
  }
  d.executed = {{"q_every_12_steps", q},
                {"p_W_tcp_every_12_steps", tcp},
                {"outcome", r.rec.outcome},
                {"reason", r.rec.reason}};
  datasets::WriteOptions wo;
  if (r.options.record_pcd)
    wo.write_cloud = [](const DepthFrame& f, const std::string& file) {
      sim::WritePcd(FrameToCloud(f, true), f.X_WC, file);
    };
  datasets::WriteDataset(r.options.record_dir, d, wo);
}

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
