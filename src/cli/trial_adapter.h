#pragma once
/// The bridge from the experiment runner to the trial pipeline: the only place the CLI
/// ties `experiment/` (which knows no simulator) to `trial/`.
#include "experiment/runner.h"

namespace cropsim::cli {

/// A worker per thread, each owning its own simulator state.
experiment::WorkerFactory TrialWorkerFactory();
/// Loads a scenario document strictly; throws InputError naming the key on bad input.
experiment::ScenarioValidator TrialScenarioValidator();

}  // namespace cropsim::cli
