// The stages that sense the scene: settle the world, look (frames), estimate.
#include "trial/settle_cache.h"
#include "trial/trial_run.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/error.h"
#include "core/random.h"
#include "replay/external_detector.h"
#include "sim/camera_rig.h"
#include "sim/greenhouse.h"

namespace cropsim::trial::run {

using nlohmann::json;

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

void RecordStop(const Stop& stop, TrialRecord* rec) {
  rec->outcome = stop.outcome;
  rec->reason = stop.reason;
  // Nothing was selected: the target's errors are unknown, the detection flags say why.
  if (stop.outcome == Outcome::kFruitNotDetected || stop.outcome == Outcome::kStemNotDetected ||
      stop.outcome == Outcome::kDetectorFailed) {
    EstimateRecord& e = rec->estimate;
    e.fruit_detected = stop.outcome == Outcome::kStemNotDetected;
    e.stem_detected = e.association_correct = false;
    e.stem_error_m = e.stem_error_along_ray_m = e.stem_error_across_ray_m = NAN;
    e.stem_tilt_error_deg = e.stem_radius_error_m = NAN;
    e.fruit_center_error_m = e.fruit_radius_error_m = NAN;
  }
}

TrialSetup Setup(const Scenario& s, const TrialOptions& options) {
  TrialSetup setup;
  setup.shared = options.robot;
  if (!setup.shared) setup.owned = LoadTrialRobot(s);
  setup.planner = PlannerFromScenario(s);
  setup.q0 = TrialStartConfiguration(s, setup.robot());
  return setup;
}

void RecordIdentity(const Scenario& s, const SceneSpec& scene, TrialRecord* rec) {
  rec->seed = s.seed;
  rec->scenario_digest = ScenarioDigest(s);
  rec->scene_digest = SceneDigest(scene);
  rec->crop_preset = s.crop.preset;
  rec->planner = s.planner_name;
  rec->stem_estimate_mode = rec->estimate.mode = s.stem_estimate.mode;
  rec->contacts = ContactsJson(sim::ContactSummary{});
}

namespace {

sim::WorldOptions TrialWorldOptions(const Scenario& s) {
  const sim::WorldOptions wo = sim::WorldOptionsFrom(s.physics);
  if (std::string why; !wo.IsValid(&why)) throw InputError(s.source + ": physics: " + why);
  return wo;
}

}  // namespace

std::unique_ptr<sim::World> BuildWorld(const Scenario& s, const SceneSpec& scene,
                                       const RobotModel& robot, const Eigen::VectorXd& q0) {
  return std::make_unique<sim::World>(scene, robot, q0, TrialWorldOptions(s));
}

SettleResult Settle(const Scenario& s, const TrialOptions& options, const SceneSpec& scene,
                    const RobotModel& robot, const Eigen::VectorXd& q0, sim::World& world,
                    ViewRecorder* view) {
  const sim::WorldOptions wo = TrialWorldOptions(s);
  // The planner must see the plant as it hangs, not as it was generated: settle_s is the
  // minimum, then until every plant body is at rest.
  sim::SettleToRestOptions so;
  so.min_s = s.physics.settle_s;
  so.max_s = std::max(so.max_s, s.physics.settle_s);
  const std::string key = SettleKey(scene, robot, q0, wo, so);
  // A viewer records the settle's motion, so its trial settles again (to the same state).
  std::shared_ptr<const SettledWorld> settled =
      options.reuse_settle && !view ? SettleCache::Process().Find(key) : nullptr;
  SettleResult out;
  if (!settled) {
    auto scratch = std::make_unique<sim::World>(scene, robot, q0, wo);
    if (view) so.on_step = [view](const sim::World& w) { view->OnStep(w); };
    out.settle = sim::SettleToRest(*scratch, q0, so);
    if (!out.settle.ok) {
      out.diverged = std::move(scratch);
      return out;
    }
    settled = std::make_shared<const SettledWorld>(SettledWorld{scratch->SaveState(), out.settle});
    if (options.reuse_settle) SettleCache::Process().Put(key, settled);
  }
  world.RestoreState(settled->state);
  world.SetJointTargets(q0, Eigen::VectorXd::Zero(q0.size()));
  out.settle = settled->result;
  return out;
}

nlohmann::json PhysicsJson(const Scenario& s, const sim::World& world,
                           const sim::SettleToRestResult& settle) {
  return {{"rate_hz", s.physics.rate_hz},
          {"bodies", world.body_count()},
          {"constraints", world.constraint_count()},
          {"settle_s", settle.time_s},
          {"settled_at_rest", settle.at_rest},
          {"settle_max_stem_fruit_speed_m_s", settle.max_stem_fruit_speed_m_s}};
}

int ChooseTrueTarget(const Scenario& s, const SceneSpec& scene, const sim::World& world,
                     const RobotModel& robot, const Eigen::VectorXd& q0,
                     const planning::IkOptions& ik) {
  if (s.target.from != "truth" || s.target.index != "auto") return -1;
  // A harvester picks ripe fruit: an unripe one (green like the leaves) is no candidate,
  // though it stays in the scene as an obstacle.
  SceneEstimate truth = OracleEstimate(scene, world);
  for (int i = 0; i < scene.FruitCount(); ++i)
    if (FruitRipenessOf(scene, scene.FruitByIndex(i)).unripe) truth.fruits[i].stem = -1;
  return TrueTarget(s, truth, scene.X_WB, robot, q0, ik);
}

std::unique_ptr<sim::TrialVideo> StartVideo(const Scenario& s, const TrialOptions& options) {
  if (options.video_file.empty()) return nullptr;
  return std::make_unique<sim::TrialVideo>(options.video_file, sim::ObserverCamera(s), 20.0);
}

namespace {

/// The video's title and what it marks during the look: the looked-at point and the cameras.
void WatchLook(sim::TrialVideo& video, const Scenario& s, const SceneSpec& scene,
               const Eigen::Vector3d& p_W_target) {
  const CameraConfig camera = sim::FindCamera(s, s.look.camera);
  video.SetTitle("cropsim trial: " + s.crop.preset + ", planner " + s.planner_name + ", " +
                 EstimateModeName(s.stem_estimate.mode) + ": looking with '" + camera.name + "' (" +
                 camera.noise + ")");
  std::vector<Eigen::Vector3d> cameras;
  if (camera.mount == "eye_in_hand")
    for (const auto& X_WC : ViewingPoses(s.look, p_W_target, scene.X_WB.translation()))
      cameras.push_back(X_WC.translation());
  video.SetLookTarget(p_W_target, cameras);
}

}  // namespace

LookResult TakeLook(const Scenario& s, const SceneSpec& scene, const RobotModel& robot,
                    const planning::IkOptions& ik, const Eigen::VectorXd& q0, int true_target,
                    sim::World& world, const Watchers& watch) {
  // A chosen true target is looked at (its stem at the fruit's height), as a numbered target
  // is the experimenter's choice; else the plant nearest the robot.
  std::optional<Eigen::Vector3d> p_W_look_at;
  if (true_target >= 0) {
    const FruitRef ref = scene.FruitByIndex(true_target);
    const double z = world.FruitPose(ref).translation().z();
    p_W_look_at = world.StemAxisAt(ref.plant, z);
  }
  if (watch.video)
    WatchLook(*watch.video, s, scene, p_W_look_at ? *p_W_look_at : LookTarget(s, scene));
  LookWatch on;
  if (watch.video || watch.view) {
    on.on_step = [watch](const sim::World& w, const std::string& phase) {
      if (watch.video) watch.video->SetStage(phase), watch.video->OnStep(w);
      if (watch.view) watch.view->SetStage(phase), watch.view->OnStep(w);
    };
    on.on_frame = [watch](const DepthFrame& f, int view) {
      if (watch.video) watch.video->AddCameraFrame(f, "view " + std::to_string(view));
      if (watch.view) watch.view->AddCameraFrame(f, view);
    };
  }
  return Look(s, scene, robot, ik, q0, &world, on, p_W_look_at ? &*p_W_look_at : nullptr);
}

void RecordLook(const LookResult& look, TrialRecord* rec) {
  rec->look = look.ToJson();
  rec->look["contacts"] = ContactsJson(look.contacts);
  rec->view_time_s = look.motion_s;
  rec->estimate.views = look.views_reached;
  rec->estimate.frames = static_cast<int>(look.frames.size());
}

std::optional<Stop> LookFailure(const LookResult& look) {
  if (look.failure) return Stop{*look.failure, look.reason};
  if (look.frames.empty()) return Stop{Outcome::kViewUnreachable, look.reason};
  return std::nullopt;
}

/// Perception's options for this crop and the look's camera (trial::PerceptionOptions).
perception::PipelineOptions PerceptionOptions(const Scenario& s) {
  return trial::PerceptionOptions(s, sim::FindCamera(s, s.look.camera).noise);
}

}  // namespace cropsim::trial::run

namespace cropsim::trial {

perception::PipelineOptions PerceptionOptions(const Scenario& s, const std::string& camera_noise) {
  perception::PipelineOptions o;
  o.stem_radius_min_m = std::max(0.002, 0.5 * 0.6 * s.crop.stem_head_diameter_m);
  o.stem_radius_max_m =
      std::max(o.stem_radius_min_m + 0.002, 0.5 * 1.4 * s.crop.stem_diameter_m.hi);
  const sim::NoiseParams noise = sim::NoiseFromName(camera_noise);
  o.depth_sigma_per_m2 =
      noise.model == sim::NoiseModel::kNone ? 0.0 : noise.AxialSigma(0.5, 0) / 0.25;
  o.seed = DeriveSeed(s.seed, "perception");
  o.method = perception::MethodFromName(s.perception.method, "perception.method");
  return o;
}

}  // namespace cropsim::trial

namespace cropsim::trial::run {

namespace {

/// The external detector's run for this trial: its frames folder is options.detector_dir,
/// else DIR/detector of a recording, else a temporary folder (removed afterwards).
datasets::DetectorOptions DetectorOptionsFor(const Scenario& s, const TrialOptions& options,
                                             const std::string& scenario_digest) {
  datasets::DetectorOptions o;
  o.command = s.stem_estimate.command;
  o.timeout_s = s.stem_estimate.timeout_s;
  o.dir = !options.detector_dir.empty() ? options.detector_dir
          : !options.record_dir.empty() ? options.record_dir + "/detector"
                                        : "";
  o.provenance = {{"source", "cropsim trial (frames for an external detector)"},
                  {"seed", s.seed},
                  {"scenario_digest", scenario_digest},
                  {"crop_preset", s.crop.preset}};
  return o;
}

}  // namespace

EstimateResult Estimate(const Scenario& s, const TrialOptions& options,
                        const std::vector<DepthFrame>& frames, const SceneSpec& scene,
                        const sim::World& world, const std::string& scenario_digest) {
  EstimateResult out;
  if (s.stem_estimate.mode == EstimateMode::kPerceived) {
    const perception::Pipeline pipeline(PerceptionOptions(s));
    out.perceived = pipeline.Run(frames);
    out.estimate = EstimateFromPerception(out.perceived);
  } else if (s.stem_estimate.mode == EstimateMode::kExternal) {
    const datasets::DetectorOptions o = DetectorOptionsFor(s, options, scenario_digest);
    const datasets::DetectorResult d = datasets::RunExternalDetector(frames, o);
    out.detector = d.ToJson(o);
    out.detector_s = d.wall_s;
    if (!d.ok()) {
      out.detector_failure = d.reason;
      return out;
    }
    out.perceived = d.scene;
    out.estimate = ExternalEstimate(out.perceived);
  } else {
    // oracle_after_look: the plants as the look left them, known exactly.
    out.estimate = OracleEstimate(scene, world);
    out.estimate.mode = s.stem_estimate.mode;
  }
  out.stems_found = static_cast<int>(out.estimate.stems.size());
  out.fruits_found = static_cast<int>(out.estimate.fruits.size());
  for (const EstimatedStem& stem : out.estimate.stems) {
    const double z = 0.5 * (stem.axis_W.front().z() + stem.axis_W.back().z());
    out.stems_matched += MatchStemToTruth(stem, z, scene, world) >= 0;
  }
  for (const EstimatedFruit& fruit : out.estimate.fruits)
    out.fruits_matched += MatchFruitToTruth(fruit, scene, world).valid();
  return out;
}

void RecordEstimate(const EstimateResult& e, EstimateRecord* rec) {
  rec->note = e.estimate.note;
  rec->stems_found = e.stems_found;
  rec->fruits_found = e.fruits_found;
  rec->stems_matched = e.stems_matched;
  rec->fruits_matched = e.fruits_matched;
}

}  // namespace cropsim::trial::run
