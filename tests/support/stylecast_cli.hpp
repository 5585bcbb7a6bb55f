#pragma once
// Runs build/bin/stylecast from a unit test and captures what it printed.
#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <string>

namespace stylecast::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

/// Runs a shell command line; stdout and stderr captured.
inline CommandResult run_shell(const std::string& command_line) {
  const std::string command = "{ " + command_line + "; } 2>&1";
  CommandResult result;
  std::FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return result;
  std::array<char, 4096> buffer;
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.output.append(buffer.data(), n);
  const int status = pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return result;
}

/// The stylecast binary's path, for command lines.
inline std::string stylecast_binary() { return std::string(STYLECAST_BIN_DIR) + "/stylecast"; }

/// `args` go to the shell as written (quote paths yourself).
inline CommandResult run_stylecast(const std::string& args) { return run_shell(stylecast_binary() + " " + args); }

}  // namespace stylecast::test
