#pragma once
/// The bridge from the experiment runner to the trial pipeline: the only place the CLI
/// ties `experiment/` (which knows no simulator) to `trial/`.
#include "experiment/runner.h"

namespace cropsim::cli {

/// A worker per thread, each owning its own simulator state. With record_every K > 0, every
/// K-th trial (index % K == 0) is also recorded as a dataset into record_dir/INDEX.
experiment::WorkerFactory TrialWorkerFactory(const std::string& record_dir = "",
                                             int record_every = 0);
/// Loads a scenario document strictly; throws InputError naming the key on bad input.
experiment::ScenarioValidator TrialScenarioValidator();

}  // namespace cropsim::cli
