#include "cli/plot.h"

#include <cstdlib>
#include <filesystem>
#include <stdexcept>

namespace cropsim::cli {
namespace {
std::string Quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') {
      out += "'\\''";
    } else {
      out.push_back(c);
    }
  }
  return out + "'";
}
}  // namespace

void RunPlotScript(const std::string& script, const std::vector<std::string>& args) {
  const std::string path = std::string(CROPSIM_SOURCE_DIR) + "/tools/plot/" + script;
  if (!std::filesystem::exists(path)) throw std::runtime_error("plot script not found: " + path);
  std::string cmd = "/usr/bin/python3 " + Quote(path);
  for (const auto& a : args) {
    cmd.push_back(' ');
    cmd += Quote(a);
  }
  if (std::system(cmd.c_str()) != 0) throw std::runtime_error("plotting failed: " + cmd);
}

}  // namespace cropsim::cli
