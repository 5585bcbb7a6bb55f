#pragma once
// Human- and machine-readable renderings of protocol messages, as `stylecast topic echo`
// prints them. A summary is a compact block (header fields, then a few lines per message
// type with counts and the first values); the JSON form is protobuf's canonical JSON mapping
// with the .proto field names (so 64-bit integers are JSON strings, times RFC 3339 strings).
#include <chrono>
#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

#include <google/protobuf/timestamp.pb.h>

#include "stylecast/transport/codec.hpp"

namespace stylecast::transport {

struct SummaryOptions {
  /// How many values of a long array (rotations, joint positions) a summary shows.
  std::size_t max_values = 8;
  /// Append the whole message in protobuf text format (every value).
  bool full = false;
  /// When the message arrived (wall clock): adds its age since header.publish_time.
  std::optional<std::chrono::system_clock::time_point> receive_time;
};

/// A block of a few lines ending in a newline, e.g.
///   pose/S1  PoseFrame  seq 42  from sim  subject S1
///     captured 2025-01-02T03:04:05.678Z  published +0.2 ms  age 0.9 ms
///     frame 41  skeleton 0x3f2a9c0011223344  38 joints
///     root_position (12.300, 93.100, -4.500)
///     rotations_wxyz [1.0000 0.0000 0.0000 0.0000 | 0.9987 ...] (152 values)
std::string summarize(const Envelope& envelope, const SummaryOptions& options = {});

/// One line for a rejected message: "pose/S1  REJECTED unparsable: <failure.message>".
std::string summarize(const DecodeFailure& failure);

/// The message as one line of JSON (no trailing newline). Throws InputError (the type name) if
/// protobuf cannot render it (only for values outside the JSON mapping's range, such as an
/// invalid Timestamp, which decode() already rejects).
std::string message_to_json(const google::protobuf::Message& message);

/// "2025-01-02T03:04:05.678Z" (UTC, milliseconds); "(unset)" for the default Timestamp.
std::string format_timestamp(const google::protobuf::Timestamp& timestamp);

/// Wire text made safe for a log line: at most `max_chars` characters, non-printable bytes as
/// '?', "..." when cut; "(empty)" for an empty string.
std::string printable_wire_text(std::string_view text, std::size_t max_chars = 80);

}  // namespace stylecast::transport
