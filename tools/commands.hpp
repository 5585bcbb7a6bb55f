#pragma once
// Each command family adds its subcommands to the `stylecast` app.
#include <CLI/CLI.hpp>

namespace stylecast::tools {

/// Thrown by a command to exit with a specific code after printing its message.
struct ExitRequest {
  int code;
};

void add_bvh_commands(CLI::App& app);   // stylecast bvh info|convert
void add_eval_commands(CLI::App& app);  // stylecast eval h36m ...

}  // namespace stylecast::tools
