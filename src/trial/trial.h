#pragma once
/// One trial end to end (docs/architecture.md "One trial, as data"), as named stages: settle
/// (scene → Bullet world → plants at rest), look (perceived mode: viewing poses, frames),
/// estimate (SceneEstimate: oracle, injected error or perception), select (candidates from
/// the estimate only), plan (PlanHarvest on the estimate), execute (Bullet) and evaluate
/// (outcome) → one TrialRecord. The truth is read only to run physics and to score the
/// estimate. The only module that knows both sim and planning.
///
/// Thread safety: RunTrial may be called concurrently from several threads; each call owns
/// its Bullet world; a RobotModel passed in TrialOptions is only read.
///
/// Determinism: the record is byte-identical for the same scenario (seed included), except
/// the `timings_s` object (wall-clock seconds per stage), which is the only non-deterministic
/// key and is left out with TrialOptions::include_timings = false.
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/depth_frame.h"
#include "core/robot_model.h"
#include "core/scenario.h"
#include "core/scene.h"
#include "core/trial_record.h"
#include "perception/pipeline.h"
#include "trial/trial_robot.h"

namespace cropsim::trial {

struct TrialOptions {
  bool include_timings = true;  // add the wall-clock `timings_s` object
  std::string snapshot_png;     // non-empty: draw the trial into this PNG
  std::string video_file;       // non-empty: a video of the motion (.mp4, .avi, dir/)
  /// Non-empty: a self-contained 3-D viewer of the trial, one HTML file (docs/viewer.md).
  std::string view_html;
  bool view_embed_paths = false;      // with view_html: the scenario file's path in the page
  bool view_is_rerun = false;         // with view_html: the page says it was drawn from a rerun
  const RobotModel* robot = nullptr;  // shared model; null: loaded from the scenario
  /// Take the settled plants of an identical world from this process's cache (records are
  /// the same either way: every trial restores its settle into a fresh world).
  bool reuse_settle = true;
  /// Non-empty: write the trial as a dataset (datasets/README.md) into this new folder:
  /// frames, ground truth at planning time, outputs, record, executed motion and the 3-D
  /// viewer's timeline (view.json), so `cropsim view` reads the recording back.
  std::string record_dir;
  bool record_pcd = false;  // with record_dir: a binary PCD per frame too (≈ 6 MB at VGA)
  /// stem_estimate.mode external: the new folder the detector's frames are written to (kept);
  /// empty: DIR/detector of record_dir, else a temporary folder removed after the trial.
  std::string detector_dir;
  /// Tests only: called with the true scene right after the frames are taken (perceived), to
  /// show that nothing after looking reads the truth.
  std::function<void(SceneSpec*)> after_look;
  /// False (with the field, its value and what was expected in *why) for a snapshot that is
  /// not a .png, a video that is not .mp4, .avi or a folder ending in /, or a view that is
  /// not .html; checked by
  /// RunTrialRecord before the trial starts.
  bool IsValid(std::string* why) const;
};

/// The most a trial's frames may take in memory [bytes]; ValidateScenario refuses a camera
/// size and view count beyond it before anything is rendered.
inline constexpr size_t kMaxTrialFrameBytes = size_t{2} << 30;

/// Checks what LoadScenario cannot (it lives in core): the planner's parameters, the start
/// configuration against the robot. Throws InputError naming the key.
void ValidateScenario(const Scenario& scenario, const RobotModel& robot);

/// The full effective scenario as YAML, with the planner's defaults written out too.
std::string EffectiveScenarioYaml(const Scenario& scenario);

/// Runs one trial. For target.index = "each" it runs the first fruit on the requested side;
/// use RunTrials for all of them. Expected failures are the record's `outcome`; bad input
/// throws InputError.
TrialRecord RunTrialRecord(const Scenario& scenario, const TrialOptions& options = {});
/// RunTrialRecord as its JSON line.
nlohmann::json RunTrial(const Scenario& scenario, const TrialOptions& options = {});

/// Empties the process's cache of settled worlds (TrialOptions::reuse_settle), e.g. between
/// timed runs of the same trials.
void ClearSettleCache();

/// The record of a trial that threw: outcome "internal_error", the message in `reason`, every
/// other key at its "stage not run" value.
TrialRecord InternalErrorRecord(const Scenario& scenario, const std::string& message);

/// One record per target: for target.index = "each", every fruit on `side` (nearest the
/// robot first); otherwise the single trial of RunTrial.
std::vector<nlohmann::json> RunTrials(const Scenario& scenario, const TrialOptions& options = {});

/// `cropsim view` of a recording: the viewer's page (docs/viewer.md) from what the recording
/// holds, without rerunning: `view` is its view.json (the timeline `--record` kept: the world's
/// pose keys, joints, stages, contacts, estimate, planned path, caption), `frames` its recorded
/// camera frames (their clouds drawn as a trial's page draws them). `where` names view.json in
/// errors (data of another viewer format, frames that do not match); `scenario_file`, when
/// non-empty, goes into the page (--embed-paths). Returns the page's size [bytes].
size_t WriteRecordedView(const nlohmann::json& view, const std::vector<DepthFrame>& frames,
                         const std::string& html, const std::string& where,
                         const std::string& scenario_file = "");

/// Perception's options of a trial of `scenario` whose camera has the noise model
/// `camera_noise` (a trial's own: its look camera's): the stem radius range from the crop, the
/// depth noise the checks assume from the model. For benches that run the pipeline as trials do.
perception::PipelineOptions PerceptionOptions(const Scenario& scenario,
                                              const std::string& camera_noise);

}  // namespace cropsim::trial
