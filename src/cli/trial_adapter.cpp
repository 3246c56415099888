#include "cli/trial_adapter.h"

#include <map>
#include <memory>

#include "core/scenario.h"
#include "trial/trial.h"

namespace cropsim::cli {
namespace {

// One per worker thread: the robot models it has loaded are reused across its trials (a
// model is an immutable description); every trial builds its own Bullet world.
class PipelineWorker : public experiment::TrialWorker {
 public:
  nlohmann::json Run(const experiment::TrialSpec& t) override {
    // Every cell's scenario was validated before the sweep began, so whatever throws here
    // is a bug: recorded as internal_error with every key, and retried when resumed.
    Scenario scenario = DefaultScenario();
    try {
      scenario =
          LoadScenario(t.scenario, "trial " + std::to_string(t.index) + " of the experiment");
      return RunLoaded(scenario);
    } catch (const std::exception& e) {
      return trial::InternalErrorRecord(scenario, e.what());
    }
  }

 private:
  nlohmann::json RunLoaded(const Scenario& scenario) {
    const std::string key =
        scenario.robot.urdf + "|" + scenario.robot.base_link + "|" + scenario.robot.tip_link;
    auto it = robots_.find(key);
    if (it == robots_.end()) it = robots_.emplace(key, trial::LoadTrialRobot(scenario)).first;
    trial::TrialOptions options;
    options.robot = &it->second;
    return trial::RunTrial(scenario, options);
  }

  std::map<std::string, RobotModel> robots_;
};

}  // namespace

experiment::WorkerFactory TrialWorkerFactory() {
  return [] { return std::make_unique<PipelineWorker>(); };
}

experiment::ScenarioValidator TrialScenarioValidator() {
  return [](const YAML::Node& doc, const std::string& source) {
    const Scenario s = LoadScenario(doc, source);
    trial::ValidateScenario(s, trial::LoadTrialRobot(s));
  };
}

}  // namespace cropsim::cli
