#include "stylecast/runtime/log.hpp"

#include <cstdio>
#include <ctime>
#include <iterator>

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

RateLimitedLog::Entry& RateLimitedLog::entry(const std::string& subject, const std::string& key,
                                             Clock::time_point now) {
  auto it = entries_.find({subject, key});
  if (it != entries_.end()) return it->second;
  if (entries_.size() >= max_keys_ && now - last_sweep_ >= period_) {
    // An entry idle for a period limits nothing: forget it (and its suppressed count).
    last_sweep_ = now;
    for (auto e = entries_.begin(); e != entries_.end();)
      e = now - e->second.last >= period_ ? entries_.erase(e) : std::next(e);
  }
  // Still full: every new key shares one entry, so a flood of keys logs one line a period.
  if (entries_.size() >= max_keys_) return entries_[{"", "(too many kinds of message)"}];
  return entries_[{subject, key}];
}

bool RateLimitedLog::log(LogLevel level, const std::string& subject, const std::string& key,
                         const std::string& message, Clock::time_point now) {
  Entry& e = entry(subject, key, now);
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
