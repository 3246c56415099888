#pragma once
/// Running helper programs (the matplotlib scripts) without a shell: an argument vector goes
/// straight to posix_spawn, so no file or folder name is ever parsed as shell code.
#include <string>
#include <vector>

namespace cropsim {

struct ProcessResult {
  int exit_code = -1;  // the program's exit status; 128 + signal when killed; -1: not started
  std::string output;  // its stdout and stderr, interleaved
  std::string error;   // why it could not be started (empty when it ran)
};

/// Runs argv[0] (an absolute path, or a name looked up on PATH) with argv[1..]; waits for it.
ProcessResult RunProcess(const std::vector<std::string>& argv);

/// The folder of the running cropsim binary (/proc/self/exe), or "" if unknown.
std::string ExecutableDir();

/// A file cropsim ships, e.g. DataFile("plot/report.py"): looked up in $CROPSIM_DATA_DIR, then
/// <binary>/../share/cropsim/ (an installed cropsim), then the source tree's tools/ (a build
/// tree). Throws InputError listing the places tried when none has it.
std::string DataFile(const std::string& relative);

/// The Python that has matplotlib: /usr/bin/python3 (the python3 on PATH may not).
inline constexpr const char* kSystemPython = "/usr/bin/python3";

}  // namespace cropsim
