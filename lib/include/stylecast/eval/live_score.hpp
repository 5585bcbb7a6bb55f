#pragma once
// Live scoring of a running node: each predicted window is matched, frame by frame index,
// with the real frames that arrive later, and scored by position error (MPJPE, mm) at a few
// horizons, next to the zero-velocity guess (the last observed frame before the window held
// still). What `stylecast topic score` prints; it is socket- and message-free, so the tool
// converts messages (FK, units) and this class only matches and aggregates.
//
// Horizons: a window's frame k (0-based) is (k + 1) frame times after the last observed
// frame (first_frame_index - 1). A horizon of h ms is the predicted frame whose lead is h
// rounded to whole frames, halves down (at 30 fps 100/200/333 ms are 3/6/10 frames ahead; at
// 25 fps 2/5/8, i.e. 80/200/320 ms). A horizon beyond the window's length is not scored.
//
// Not thread-safe. Times are the receiver's steady clock (rolling windows only).
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::eval {

/// Mean over joints of the Euclidean distance between two J x 3 position sets, in their unit.
/// @pre same shape, at least one joint (std::invalid_argument otherwise).
double mean_joint_distance(const kinematics::JointPositions& a, const kinematics::JointPositions& b);

/// Frames ahead scored for a horizon of `horizon_ms` at `frame_time_s` (see the file comment);
/// >= 1, at most 2^30 (a frame time too short for any window).
int frames_ahead(double horizon_ms, double frame_time_s);

struct LiveScoreOptions {
  std::vector<double> horizons_ms = {100.0, 200.0, 333.0};
  /// Rolling window of report().
  std::chrono::milliseconds window{10000};
  /// Real frames remembered per subject (to score windows whose frames arrived first).
  std::size_t history_frames = 600;
  /// A window still missing frames when the stream is this many frames past its last scored
  /// frame is closed; the missing horizons count as unmatched (dropped real frames).
  std::uint64_t match_slack_frames = 30;
  /// Mean joint speed between consecutive real frames above which the stream has a cut
  /// (10 m/s: beyond any human motion). 0: no cut detection.
  double max_speed_mm_per_s = 10000.0;
};

/// A real (observed) frame: world joint positions in mm.
struct ObservedFrame {
  std::uint64_t frame_index = 0;
  kinematics::JointPositions positions_mm;  ///< J x 3
  /// The stream's frame time, for cut detection (0: unknown, no detection).
  double frame_time_s = 0.0;
};

/// A predicted window: world joint positions in mm per predicted frame, and its latencies.
struct PredictionSample {
  std::uint64_t first_frame_index = 0;  ///< stream index of positions_mm[0]
  double frame_time_s = 0.0;            ///< > 0
  std::vector<kinematics::JointPositions> positions_mm;
  /// publish_time of the window minus capture_time of its last observed frame.
  std::optional<double> window_latency_ms;
  /// The node's PredictedWindow.compute_latency.
  std::optional<double> compute_latency_ms;
  std::string style;  ///< the style that conditioned it (for display)
};

struct LatencySummary {
  std::size_t samples = 0;
  double mean_ms = 0, p50_ms = 0, p90_ms = 0, max_ms = 0;  ///< valid when samples > 0
};

struct HorizonScore {
  double horizon_ms = 0;      ///< as asked
  int frames = 0;             ///< frames ahead (0 while the frame time is unknown)
  double actual_ms = 0;       ///< frames * frame time
  std::size_t samples = 0;    ///< scored windows
  std::optional<double> model_mm;           ///< mean MPJPE of the predictions
  std::optional<double> zero_velocity_mm;   ///< mean MPJPE of the zero-velocity guess, same windows
  std::size_t unmatched = 0;  ///< windows whose real frame never arrived
  std::size_t cut = 0;        ///< windows not scored because the stream had a cut in the span
};

struct SubjectScore {
  std::string subject;
  std::string style;           ///< of the newest window
  std::uint64_t windows = 0;   ///< windows received (in the rolling window, or in total)
  std::uint64_t frames = 0;    ///< real frames received (same)
  std::uint64_t rejected = 0;  ///< windows that could not be scored (joint count differs from the real frames)
  std::vector<HorizonScore> horizons;  ///< in LiveScoreOptions::horizons_ms order
  LatencySummary window_latency;
  LatencySummary compute_latency;
};

class LiveScorer {
 public:
  using Clock = std::chrono::steady_clock;

  /// Throws std::invalid_argument for no horizons or a non-positive one.
  explicit LiveScorer(LiveScoreOptions options = {});

  /// A real frame. A frame index far below the newest (more than match_slack_frames) is a
  /// stream restart: that subject's history and open windows are dropped.
  void add_observed(const std::string& subject, ObservedFrame frame, Clock::time_point now);
  /// A predicted window; scored as its real frames arrive (at once for those already here).
  /// Throws std::invalid_argument for frame_time_s <= 0 or no frames.
  void add_prediction(const std::string& subject, PredictionSample window, Clock::time_point now);

  /// Scores over the last options.window before `now`, per subject (sorted by name).
  std::vector<SubjectScore> report(Clock::time_point now);
  /// Scores since the start.
  std::vector<SubjectScore> totals() const;

  const LiveScoreOptions& options() const { return options_; }

 private:
  struct Sample {
    Clock::time_point time;
    double value;
  };
  struct Accumulator {
    std::deque<Sample> recent;
    double total_sum = 0;
    std::size_t total_count = 0;
    void add(Clock::time_point t, double v) {
      recent.push_back({t, v});
      total_sum += v;
      ++total_count;
    }
  };
  struct HorizonState {
    Accumulator model, zero_velocity;
    std::deque<Clock::time_point> unmatched_recent, cut_recent;
    std::size_t unmatched_total = 0, cut_total = 0;
  };
  struct OpenWindow {
    PredictionSample sample;
    std::vector<bool> done;  // per horizon
  };
  struct SubjectState {
    std::map<std::uint64_t, kinematics::JointPositions> history;
    std::set<std::uint64_t> cuts;  // frame indices that start after a cut
    std::optional<std::uint64_t> newest_index;
    std::deque<OpenWindow> open;
    std::vector<HorizonState> horizons;
    Accumulator window_latency, compute_latency;
    std::deque<Clock::time_point> window_times, frame_times;
    std::uint64_t windows_total = 0, frames_total = 0, rejected_total = 0;
    std::string style;
    double frame_time_s = 0;
  };

  SubjectState& state_of(const std::string& subject);
  void score_open_windows(SubjectState& s, Clock::time_point now);
  void prune(SubjectState& s, Clock::time_point now);
  SubjectScore summarize(const std::string& subject, const SubjectState& s, bool rolling) const;

  LiveScoreOptions options_;
  std::map<std::string, SubjectState> subjects_;
};

}  // namespace stylecast::eval
