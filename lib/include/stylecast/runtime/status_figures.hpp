#pragma once
// Figures of the node's status that are kept as the stream goes: rejections by reason and
// compute latencies of recent windows (status_figures.cpp also turns the tracker's state into
// NodeStatus).
#include <chrono>
#include <cstdint>
#include <deque>
#include <string>
#include <utility>

#include "stylecast/msgs/status.pb.h"

namespace stylecast::runtime {

using Clock = std::chrono::steady_clock;

/// Rejections of one reason: count and the most recent message.
struct ReasonCount {
  std::uint64_t count = 0;
  std::string last_message;
};

/// Latencies of recent windows (a ring of the last kCapacity samples with their times).
class LatencyWindow {
 public:
  static constexpr std::size_t kCapacity = 2048;
  void add(std::chrono::nanoseconds latency, Clock::time_point when);
  /// Percentiles over the samples of the last `span` before `now`.
  msgs::LatencyStats to_msg(Clock::time_point now, std::chrono::seconds span = std::chrono::seconds(10)) const;

 private:
  std::deque<std::pair<Clock::time_point, std::chrono::nanoseconds>> samples_;
};

}  // namespace stylecast::runtime
