#pragma once
#include <string>
#include <vector>

namespace cropsim::experiment {

struct BuiltInExperiment {
  std::string name;
  std::string yaml;
};
/// The experiments compiled in from src/experiment/experiments/*.yaml.
const std::vector<BuiltInExperiment>& BuiltInExperiments();

}  // namespace cropsim::experiment
