#pragma once
// The node's log: plain stderr lines "2026-12-14T23:40:01.123Z WARN message", with repeated
// messages of one (subject, reason) limited to one per period and the suppressed ones counted
// in the next line that gets through.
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
  explicit RateLimitedLog(std::chrono::milliseconds period = std::chrono::milliseconds(1000)) : period_(period) {}

  /// Logs unless (subject, key) was logged less than `period` ago; returns whether it did.
  bool log(LogLevel level, const std::string& subject, const std::string& key, const std::string& message,
           Clock::time_point now = Clock::now());

 private:
  struct Entry {
    Clock::time_point last{};
    unsigned long suppressed = 0;
    bool logged = false;
  };
  std::chrono::milliseconds period_;
  std::map<std::pair<std::string, std::string>, Entry> entries_;
};

}  // namespace stylecast::runtime
