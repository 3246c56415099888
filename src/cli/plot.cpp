#include "cli/plot.h"

#include <stdexcept>

#include "core/process.h"

namespace cropsim::cli {

void RunPlotScript(const std::string& script, const std::vector<std::string>& args) {
  std::vector<std::string> argv = {kSystemPython, DataFile("plot/" + script)};
  argv.insert(argv.end(), args.begin(), args.end());
  const ProcessResult r = RunProcess(argv);
  if (!r.error.empty()) throw std::runtime_error("plotting failed: " + r.error);
  if (r.exit_code != 0)
    throw std::runtime_error("plotting failed: " + argv[1] + " exited with " +
                             std::to_string(r.exit_code) + ":\n" + r.output);
}

}  // namespace cropsim::cli
