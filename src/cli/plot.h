#pragma once
/// Running the matplotlib scripts of tools/plot/ with the system Python (/usr/bin/python3,
/// which has matplotlib; the python3 on PATH may not).
#include <string>
#include <vector>

namespace cropsim::cli {

/// Runs tools/plot/<script> with args; throws std::runtime_error if it fails.
void RunPlotScript(const std::string& script, const std::vector<std::string>& args);

}  // namespace cropsim::cli
