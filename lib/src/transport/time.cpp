#include "stylecast/transport/time.hpp"

#include <cstdint>

namespace stylecast::transport {
namespace {

constexpr std::int64_t kNanosPerSecond = 1'000'000'000;
// |seconds| up to this keeps seconds * 1e9 + nanos inside int64 nanoseconds.
constexpr std::int64_t kMaxSeconds = 9'223'372'035;

google::protobuf::Timestamp from_epoch_nanos(std::int64_t nanos) {
  // Floor division: the spec wants nanos in [0, 1e9) also for times before the epoch.
  std::int64_t seconds = nanos / kNanosPerSecond;
  std::int64_t rest = nanos % kNanosPerSecond;
  if (rest < 0) {
    rest += kNanosPerSecond;
    --seconds;
  }
  google::protobuf::Timestamp out;
  out.set_seconds(seconds);
  out.set_nanos(static_cast<std::int32_t>(rest));
  return out;
}

std::int64_t epoch_nanos(const google::protobuf::Timestamp& timestamp) {
  return timestamp.seconds() * kNanosPerSecond + timestamp.nanos();
}

// system_clock minus steady_clock, read once: the anchor that maps steady times to wall time.
std::chrono::nanoseconds steady_to_system_offset() {
  static const std::chrono::nanoseconds offset =
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()) -
      std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch());
  return offset;
}

}  // namespace

google::protobuf::Timestamp to_timestamp(std::chrono::system_clock::time_point time) {
  return from_epoch_nanos(std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch()).count());
}

google::protobuf::Timestamp to_timestamp(std::chrono::steady_clock::time_point time) {
  const auto since = std::chrono::duration_cast<std::chrono::nanoseconds>(time.time_since_epoch());
  return from_epoch_nanos((since + steady_to_system_offset()).count());
}

// Steady-derived, like the capture times the simulator stamps from its frame deadlines: a
// wall-clock step (NTP, an operator) after the first reading shows as no false latency between
// a capture time and a publish time of this process.
google::protobuf::Timestamp now_timestamp() { return to_timestamp(std::chrono::steady_clock::now()); }

std::chrono::system_clock::time_point to_system_time(const google::protobuf::Timestamp& timestamp) {
  return std::chrono::system_clock::time_point(
      std::chrono::duration_cast<std::chrono::system_clock::duration>(std::chrono::nanoseconds(epoch_nanos(timestamp))));
}

std::chrono::steady_clock::time_point to_steady_time(const google::protobuf::Timestamp& timestamp) {
  const std::chrono::nanoseconds since = std::chrono::nanoseconds(epoch_nanos(timestamp)) - steady_to_system_offset();
  return std::chrono::steady_clock::time_point(std::chrono::duration_cast<std::chrono::steady_clock::duration>(since));
}

google::protobuf::Duration to_duration(std::chrono::nanoseconds duration) {
  // Truncation toward zero gives what the spec wants: nanos with the sign of seconds.
  google::protobuf::Duration out;
  out.set_seconds(duration.count() / kNanosPerSecond);
  out.set_nanos(static_cast<std::int32_t>(duration.count() % kNanosPerSecond));
  return out;
}

std::chrono::nanoseconds to_nanoseconds(const google::protobuf::Duration& duration) {
  return std::chrono::nanoseconds(duration.seconds() * kNanosPerSecond + duration.nanos());
}

bool is_valid(const google::protobuf::Timestamp& timestamp) {
  return timestamp.nanos() >= 0 && timestamp.nanos() < kNanosPerSecond && timestamp.seconds() >= -kMaxSeconds &&
         timestamp.seconds() <= kMaxSeconds;
}

bool is_valid(const google::protobuf::Duration& duration) {
  const std::int64_t s = duration.seconds();
  const std::int32_t n = duration.nanos();
  if (s < -kMaxSeconds || s > kMaxSeconds || n <= -kNanosPerSecond || n >= kNanosPerSecond) return false;
  return (s >= 0 && n >= 0) || (s <= 0 && n <= 0);
}

}  // namespace stylecast::transport
