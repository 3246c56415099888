#pragma once
/// Each `cropsim` subcommand registers itself on the top-level app; one file per command.
#include <CLI/CLI.hpp>

namespace cropsim::cli {

void AddRobotCommand(CLI::App& app);

}  // namespace cropsim::cli
