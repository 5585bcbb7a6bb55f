#include "stylecast/runtime/log.hpp"

#include <cstdio>
#include <ctime>

namespace stylecast::runtime {

void log_line(LogLevel level, const std::string& message) {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char stamp[32];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%S", &tm);
  const char* word = level == LogLevel::kInfo ? "INFO" : level == LogLevel::kWarning ? "WARN" : "ERROR";
  std::fprintf(stderr, "%s.%03dZ %s %s\n", stamp, static_cast<int>(ms), word, message.c_str());
  std::fflush(stderr);
}

bool RateLimitedLog::log(LogLevel level, const std::string& subject, const std::string& key,
                         const std::string& message, Clock::time_point now) {
  Entry& e = entries_[{subject, key}];
  if (e.logged && now - e.last < period_) {
    ++e.suppressed;
    return false;
  }
  std::string text = subject.empty() ? message : "[" + subject + "] " + message;
  if (e.suppressed > 0) text += " (+" + std::to_string(e.suppressed) + " similar suppressed)";
  log_line(level, text);
  e.last = now;
  e.logged = true;
  e.suppressed = 0;
  return true;
}

}  // namespace stylecast::runtime
