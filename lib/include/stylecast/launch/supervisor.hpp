#pragma once
// Starts the processes of a launch file and supervises them, as `stylecast launch` does:
//  - each process runs in its own process group (so a terminal's Ctrl-C reaches only the
//    launcher, which forwards it), with stdin from /dev/null and its stdout/stderr piped
//    back and written, line by line, prefixed with "[name] ", to the launcher's stdout/stderr;
//  - SIGINT and SIGTERM to the launcher are forwarded to every group; a second one kills;
//  - when a required process ends, or `duration` passes, every group gets SIGTERM, and
//    SIGKILL after `grace`; the launcher's own lines start with "launch: ";
//  - on the way out every group gets SIGKILL (grandchildren a process left behind), so
//    nothing outlives the launch. PR_SET_PDEATHSIG stops direct children if the launcher
//    itself is killed.
//
// One Supervisor at a time per process (it owns the SIGINT/SIGTERM/SIGCHLD handlers while
// run() executes, and restores the previous ones after). Not thread-safe.
#include <sys/types.h>

#include <chrono>
#include <optional>
#include <string>
#include <vector>

#include "stylecast/launch/launch_file.hpp"

namespace stylecast::launch {

/// Exit codes of a launch (stated in `stylecast launch --help` and docs/launch.md).
enum LaunchExit : int {
  kLaunchOk = 0,               ///< --duration reached, SIGINT/SIGTERM, or every process ended with 0
  kLaunchBadFile = 1,          ///< bad launch file, or a process could not be started
  kLaunchRequiredFailed = 3,   ///< a required process exited non-zero or was killed by a signal
  kLaunchMissingData = 4,      ///< requires_data not found
};

struct SupervisorOptions {
  /// Stop everything after this long (nullopt: until a required process ends or a signal).
  std::optional<std::chrono::milliseconds> duration;
  /// From SIGTERM (or the forwarded SIGINT) to SIGKILL.
  std::chrono::milliseconds grace{5000};
  /// Where prefixed output and the launcher's own lines go.
  int stdout_fd = 1;
  int stderr_fd = 2;
  /// Launcher lines ("launch: started ...") on stderr; false: only errors and the reason for stopping.
  bool verbose = true;
};

/// What became of one process.
struct ProcessOutcome {
  std::string name;
  pid_t pid = -1;
  bool started = false;
  /// Exit status (128 + signal when a signal ended it); nullopt if it never started.
  std::optional<int> exit_code;
  std::optional<int> signal;  ///< the signal that ended it
  bool killed_after_grace = false;
};

struct LaunchOutcome {
  int exit_code = kLaunchOk;
  /// "duration", "signal", "required" (a required process ended), "finished" (all ended), "start" (failed to start).
  std::string reason;
  std::vector<ProcessOutcome> processes;
};

class Supervisor {
 public:
  /// @param processes  with executables resolved (resolve_executable) in `executables`.
  Supervisor(std::vector<ProcessSpec> processes, std::vector<std::string> executables, SupervisorOptions options);

  /// Starts everything in order, supervises until the end (see the file comment), returns.
  LaunchOutcome run();

 private:
  struct Child;
  std::vector<ProcessSpec> processes_;
  std::vector<std::string> executables_;
  SupervisorOptions options_;
};

/// "exited with 1", "was killed by signal 9 (SIGKILL)".
std::string describe_exit(const ProcessOutcome& outcome);

}  // namespace stylecast::launch
