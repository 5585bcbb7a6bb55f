#pragma once
// Clock <-> google.protobuf.Timestamp / Duration. Timestamps on the wire are wall-clock
// (system_clock, Unix epoch, UTC) so that different processes and machines can compare them.
#include <chrono>

#include <google/protobuf/duration.pb.h>
#include <google/protobuf/timestamp.pb.h>

namespace stylecast::transport {

/// Wall-clock time as a Timestamp (nanos always in [0, 1e9), also before 1970).
google::protobuf::Timestamp to_timestamp(std::chrono::system_clock::time_point time);

/// A steady_clock time as a Timestamp, through a process-wide offset to the system clock
/// taken at first use. Intervals between such timestamps are exact steady-clock intervals
/// (immune to NTP steps) while the values stay comparable with other processes' wall clocks
/// to the accuracy of that one reading.
google::protobuf::Timestamp to_timestamp(std::chrono::steady_clock::time_point time);

/// Now, as to_timestamp(steady_clock::now()): wall-clock time as of this process's first
/// reading, advancing with the steady clock (every publish_time and capture_time a stylecast
/// process stamps), so that the intervals between its stamps never jump with the wall clock.
google::protobuf::Timestamp now_timestamp();

/// Inverse of to_timestamp(system_clock). @pre is_valid(timestamp)
std::chrono::system_clock::time_point to_system_time(const google::protobuf::Timestamp& timestamp);
/// Inverse of to_timestamp(steady_clock), in this process. @pre is_valid(timestamp)
std::chrono::steady_clock::time_point to_steady_time(const google::protobuf::Timestamp& timestamp);

google::protobuf::Duration to_duration(std::chrono::nanoseconds duration);
/// @pre is_valid(duration)
std::chrono::nanoseconds to_nanoseconds(const google::protobuf::Duration& duration);

/// nanos in [0, 1e9) and the time representable as a nanosecond system_clock time point
/// (years 1678..2262): what the codec accepts from the wire.
bool is_valid(const google::protobuf::Timestamp& timestamp);
/// |nanos| < 1e9 with the sign of seconds, and representable in nanoseconds (+-292 years).
bool is_valid(const google::protobuf::Duration& duration);

}  // namespace stylecast::transport
