#pragma once
// Figures of the node's status that are kept as the stream goes: rejections by reason,
// compute latencies of recent windows, a subject's counters. The wire edge (node/wire.hpp)
// writes them into NodeStatus.
#include <chrono>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>

#include <map>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "stylecast/runtime/inputs.hpp"

namespace stylecast::runtime {

using Clock = std::chrono::steady_clock;

/// Rejections of one reason: count and the most recent message.
struct ReasonCount {
  std::uint64_t count = 0;
  std::string last_message;
};

/// Percentiles of recent latencies.
struct LatencyStats {
  std::uint64_t sample_count = 0;
  std::chrono::nanoseconds window{0};  ///< the span they cover
  std::chrono::nanoseconds p50{0}, p90{0}, p99{0}, max{0};  ///< zero without samples
};

/// Latencies of recent windows (a ring of the last kCapacity samples with their times).
class LatencyWindow {
 public:
  static constexpr std::size_t kCapacity = 2048;
  void add(std::chrono::nanoseconds latency, Clock::time_point when);
  /// Percentiles over the samples of the last `span` before `now`.
  LatencyStats stats(Clock::time_point now, std::chrono::seconds span = std::chrono::seconds(10)) const;

 private:
  std::deque<std::pair<Clock::time_point, std::chrono::nanoseconds>> samples_;
};

class Predictor;

/// Where a subject's style comes from now.
struct StyleInUse {
  StyleSource source = StyleSource::kHistory;
  std::string name;
  std::string request_publisher_id;
  std::uint64_t request_sequence = 0;
  Eigen::VectorXf b;  ///< empty in HISTORY mode until first encoded
  /// DEMONSTRATION adapted to by the StyleAdapter: the subject's own predictor (it shares the
  /// node's encoder, so the subject's state stays valid) and how long adapting took.
  std::shared_ptr<const Predictor> adapted;
  double adapt_seconds = 0;
  int adapt_steps = 0;
};

/// A subject's counters and style at one time (the status's SubjectStatus).
struct SubjectSummary {
  std::string id;
  std::uint64_t frames_in = 0, windows_out = 0, gaps_bridged = 0, frames_bridged = 0, history_resets = 0,
                windows_skipped = 0;
  std::uint64_t first_frame_index = 0, last_frame_index = 0;
  std::string mapping;  ///< the joint map and resampling of a stream not on the model's skeleton and rate
  std::map<RejectReason, ReasonCount> rejected;
  StyleInUse style;
  LatencyStats latency;
};

}  // namespace stylecast::runtime
