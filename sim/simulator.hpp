#pragma once
// The simulator: replays subjects as live pose streams on one PUB socket, from one thread.
//
// Topics per subject: skeleton/<subject> (latched: re-sent every latch_period), pose/<subject>
// (one PoseFrame per frame, at absolute deadlines, through the fault injector) and
// style/<subject> (latched StyleDemo, when a style event has happened).
//
// One loop serves every subject: it sleeps until the earliest of the subjects' next
// deadlines, the next style event, the next delayed message, the next latched re-send and
// the next status line, handles what is due, and sleeps again.
#include <atomic>
#include <chrono>
#include <filesystem>
#include <iosfwd>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "faults.hpp"
#include "replay.hpp"
#include "scenario.hpp"
#include "stylecast/transport/socket.hpp"

namespace stylecast::sim {

struct SimOptions {
  std::vector<SubjectConfig> subjects;
  std::vector<StyleEvent> events;  ///< any order; sorted by time when the run starts
  /// PUB endpoint to bind; tcp://127.0.0.1:* picks a free port (see endpoint_file).
  std::string endpoint = "tcp://127.0.0.1:5555";
  /// Written (atomically: temp file + rename) with the bound endpoint once bound. Empty: none.
  std::filesystem::path endpoint_file;
  double rate = 1.0;
  /// Stop after this many wall-clock seconds (none: until every subject ends, or a signal).
  std::optional<double> duration_s;
  FaultOptions faults;
  /// For the H3.6M text files of style demonstrations.
  ClipOptions clip_options;
  std::string publisher_id = "sim";
  /// CURVE on the PUB socket (docs/security.md): the simulator is a client of the node.
  transport::CurveOptions curve;
  std::chrono::milliseconds latch_period{250};
  double status_period_s = 5.0;
  /// No start-up or status lines (errors and the final summary line are still printed).
  bool quiet = false;
  std::filesystem::path summary_json;  ///< empty: none
  std::filesystem::path fault_log;     ///< JSON lines, one per injected fault; empty: none
};

struct SubjectSummary {
  std::string name;
  std::uint64_t frames = 0;          ///< frames produced (dropped ones included, skipped ones not)
  std::uint64_t last_frame_index = 0;
  std::uint64_t takes_started = 0;
  std::uint64_t takes_skipped = 0;
  /// The wall-clock frame position (time since the start / frame period) when the last
  /// frame was produced, minus that frame's index: in [0, 1) when the stream kept pace with
  /// the clock to the end (1 or more: it fell behind).
  double clock_minus_index_frames = 0.0;
  bool finished = false;
};

struct RunSummary {
  enum class End { kDuration, kSignal, kFinished };
  End end = End::kFinished;
  std::string endpoint;
  double elapsed_s = 0.0;
  std::uint64_t frames = 0;        ///< over all subjects
  std::uint64_t pose_messages = 0; ///< pose messages sent (duplicates included, drops not)
  std::vector<SubjectSummary> subjects;
  FaultCounts faults;
  /// How late frames were produced after their deadline (scheduling delay of this process).
  double max_lateness_ms = 0.0;
  double mean_lateness_ms = 0.0;

  /// "stylecast-sim: done (duration) after 60.00 s: 1800 frames, 1800 pose messages, ..."
  std::string to_line() const;
  /// The summary as a JSON document (--summary-json; keys in docs/sim.md).
  std::string to_json() const;
};

std::string_view to_string(RunSummary::End end);

class Simulator {
 public:
  /// Checks every input before anything is published: lists the playlists and loads each
  /// subject's first take, loads and checks every style demonstration against its subject's
  /// skeleton, checks that events name known subjects. Then binds. Throws InputError
  /// ("file:line: ...") for bad inputs, std::invalid_argument for bad options,
  /// transport::TransportError when the endpoint cannot be bound.
  /// Status lines and errors of later takes go to `log`.
  Simulator(SimOptions options, std::ostream& log);
  ~Simulator();
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  /// The bound endpoint (wildcards resolved).
  const std::string& endpoint() const;

  /// Replays until the duration has passed, every subject has ended (none loops) or `stop`
  /// becomes true (checked at least every 50 ms). Writes the summary JSON when asked, prints
  /// the summary line, returns the summary. Once only.
  RunSummary run(const std::atomic<bool>& stop);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stylecast::sim
