#pragma once
// The node's log: plain stderr lines "2026-12-14T23:40:01.123Z WARN message", with repeated
// messages of one (subject, reason) limited to one per period and the suppressed ones counted
// in the next line that gets through. The (subject, reason) keys come from the wire, so their
// number is bounded: keys idle for a period are forgotten (they would log at once anyway),
// and when max_keys are all busy, new keys share one rate limit.
#include <chrono>
#include <map>
#include <mutex>
#include <string>
#include <utility>

namespace stylecast::runtime {

enum class LogLevel { kInfo, kWarning, kError };

/// Writes one line to stderr now.
void log_line(LogLevel level, const std::string& message);

class RateLimitedLog {
 public:
  using Clock = std::chrono::steady_clock;
  explicit RateLimitedLog(std::chrono::milliseconds period = std::chrono::milliseconds(1000),
                          std::size_t max_keys = 4096)
      : period_(period), max_keys_(max_keys) {}

  /// Logs unless (subject, key) was logged less than `period` ago; returns whether it did.
  bool log(LogLevel level, const std::string& subject, const std::string& key, const std::string& message,
           Clock::time_point now = Clock::now());

  /// (subject, reason) keys remembered now (at most max_keys + 1).
  std::size_t keys() const { return entries_.size(); }

 private:
  struct Entry {
    Clock::time_point last{};
    unsigned long suppressed = 0;
    bool logged = false;
  };
  Entry& entry(const std::string& subject, const std::string& key, Clock::time_point now);

  std::chrono::milliseconds period_;
  std::size_t max_keys_;
  std::map<std::pair<std::string, std::string>, Entry> entries_;
  Clock::time_point last_sweep_{};
};

}  // namespace stylecast::runtime
