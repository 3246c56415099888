#pragma once
/// Experiments: a base scenario and factors with levels, crossed into cells of repeated
/// trials. Every trial's scenario and seed follow from the experiment file and the trial's
/// index alone, so any trial can be rerun by itself. The design is paired by default:
/// repetition k of every cell grows the same plants (common random numbers).
#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace cropsim::experiment {

/// One factor: a dotted scenario path and its levels (YAML values, usually scalars).
struct Factor {
  std::string path;                // e.g. "stem_estimate.error_m"; "a+b" for several paths
  std::vector<std::string> paths;  // the paths a level sets: {path}, or several together
  std::string label;               // for tables and plots; defaults to the path
  std::vector<YAML::Node> levels;  // at least one; a list of values per level for several paths
  /// true (default): every level sees the same plants and random draws (the trial seed does
  /// not depend on this factor's level); false: each level draws its own.
  bool paired = true;
};

/// The most trials an experiment may hold (trial indices are ints).
inline constexpr long long kMaxTrials = 2147483647;

struct Experiment {
  std::string name;
  std::string source;           // file it came from, or "<built-in NAME>"
  std::string scenario_source;  // file of the base scenario (scenario_file), else `source`
  uint64_t seed = 1;
  int trials_per_cell = 10;     // repetitions of each cell, each with its own seed
  YAML::Node base_scenario;     // a scenario document (mapping)
  std::vector<Factor> factors;  // crossed; the last factor varies fastest
  /// Combinations left out of the cross product (`exclude:`): each entry maps factor
  /// indices to the level index it matches; a combination matching every pair of an entry
  /// is not run (fewer cells, e.g. a costly condition measured on one crop only).
  std::vector<std::vector<std::pair<int, int>>> exclude;
  /// The cross-product index of each cell that is run, ascending (all of them without
  /// `exclude`); cell c of the sweep is combination cells[c].
  std::vector<int> cells;
  std::string canonical_text;  // the experiment re-emitted canonically (for the digest)
  std::string digest;          // 16 hex digits of FNV-1a over canonical_text

  int num_cells() const;
  int num_trials() const { return num_cells() * trials_per_cell; }
};

/// Loads and validates an experiment file strictly (unknown keys, empty level lists, bad
/// counts are InputErrors naming the file and key). Factor paths are validated later by
/// ValidateScenarios, which needs the scenario loader.
Experiment LoadExperimentFile(const std::string& file);
Experiment LoadExperimentString(const std::string& text, const std::string& source_name);
/// A built-in experiment by name ("stem-error", "smoke"), or nullopt-like empty name list.
bool IsBuiltInExperiment(const std::string& name);
std::vector<std::string> BuiltInExperimentNames();
Experiment LoadBuiltInExperiment(const std::string& name);
/// A path that names a built-in experiment or a file.
Experiment LoadExperiment(const std::string& name_or_file);

struct TrialSpec {
  int index = 0;           // global trial index, 0 .. num_trials − 1
  int cell = 0;            // cell index
  int repetition = 0;      // within the cell
  uint64_t seed = 0;       // from the experiment seed, the repetition and unpaired levels
  nlohmann::json factors;  // {path: level} of the cell
  YAML::Node scenario;     // the base scenario with the cell's levels and "seed" applied
};

/// Trial `index` of the experiment. Its scenario is a deep copy of the base (safe to use on any
/// thread); with keep_lines it shares the base's nodes instead, so messages about them name
/// their lines, but it must then stay on the thread that owns the experiment (yaml-cpp nodes
/// that share memory are not thread-safe): for validation and single trials.
TrialSpec MakeTrial(const Experiment& e, int index, bool keep_lines = false);
/// The factor levels of cell `cell` as {path: level}.
nlohmann::json CellFactors(const Experiment& e, int cell);

/// Sets a dotted path in a YAML document, creating intermediate mappings.
void SetPath(YAML::Node doc, const std::string& dotted_path, const YAML::Node& value);
/// YAML value → JSON (numbers stay numbers, true/false booleans, the rest strings).
nlohmann::json YamlToJson(const YAML::Node& node);

}  // namespace cropsim::experiment
