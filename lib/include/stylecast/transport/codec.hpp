#pragma once
// The wire codec: a stylecast message is three frames [topic][type name][payload], the
// payload being the serialized protobuf. Decoding never trusts the wire: every way a
// message can be malformed gives a typed DecodeFailure the caller counts; nothing throws
// and nothing crashes on any input.
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "stylecast/common/result.hpp"
#include "stylecast/msgs/prediction.pb.h"
#include "stylecast/msgs/pose.pb.h"
#include "stylecast/msgs/skeleton.pb.h"
#include "stylecast/msgs/status.pb.h"
#include "stylecast/msgs/style.pb.h"
#include "stylecast/transport/topic.hpp"

namespace stylecast::transport {

/// The frames of one ZeroMQ multipart message, in order.
using Multipart = std::vector<std::string>;

/// Default bound on a payload (and on any inbound frame, via ZMQ_MAXMSGSIZE): 4 MiB holds a
/// 60-frame prediction of a 64-joint skeleton many times over.
inline constexpr std::size_t kDefaultMaxMessageBytes = std::size_t{4} << 20;

/// Largest joint count accepted in a message (the H3.6M skeleton has 32).
inline constexpr std::uint32_t kMaxJoints = 1024;

/// How far a quaternion's norm may be from 1 before it is rejected (float32 producers are
/// well within; an all-zero or garbage quaternion is not).
inline constexpr double kQuaternionNormTolerance = 1e-3;
/// Largest |coordinate| of an input position (root, bone offset, demonstration root), in the
/// stream's units: 10 km in cm. Beyond it a frame is OUT_OF_RANGE: float32 windows would no
/// longer resolve a centimetre, and a 1e20 root would reach the model as it is.
inline constexpr double kMaxCoordinate = 1e6;

/// Why a message was rejected. Mirrors msgs::RejectReason 1..11 (to_reject_reason).
enum class DecodeError {
  kFrameCount,    ///< not exactly 3 frames
  kBadTopic,      ///< topic is not <kind>/<name> with a known kind and a valid name
  kUnknownType,   ///< type name is not one of the stylecast messages
  kWrongType,     ///< a stylecast message, but not the type this topic (or caller) expects
  kOversize,      ///< payload larger than DecodeOptions::max_payload_bytes
  kUnparsable,    ///< payload is not a valid protobuf encoding (garbage, truncated)
  kMissingField,  ///< a required field is absent or empty
  kSizeMismatch,  ///< an array's length disagrees with the declared counts
  kNonFinite,     ///< NaN or infinity
  kOutOfRange,    ///< a value outside its domain (non-unit quaternion, unset enum, bad time)
  kInconsistent,  ///< fields contradict each other or the topic (subject, stable_id, parents)
};

inline constexpr std::array<DecodeError, 11> kAllDecodeErrors = {
    DecodeError::kFrameCount,   DecodeError::kBadTopic,     DecodeError::kUnknownType,  DecodeError::kWrongType,
    DecodeError::kOversize,     DecodeError::kUnparsable,   DecodeError::kMissingField, DecodeError::kSizeMismatch,
    DecodeError::kNonFinite,    DecodeError::kOutOfRange,   DecodeError::kInconsistent};

/// "frame_count", "bad_topic", ... (stable: used in logs and JSON output).
std::string_view to_string(DecodeError error);

/// The status-message reason for a decode error.
msgs::RejectReason to_reject_reason(DecodeError error);

/// A rejected message: what went wrong, where it came from, and a sentence for the log.
struct DecodeFailure {
  DecodeError error;
  /// Frame 0 as received (possibly invalid, empty when there was none), so the caller can
  /// attribute the rejection to a subject.
  std::string topic;
  /// e.g. "pose/S1 (stylecast.msgs.PoseFrame): rotations_wxyz has 127 values, expected 4 * 32".
  std::string message;
};

/// Any message of the protocol, after decoding.
using AnyMessage =
    std::variant<msgs::PoseFrame, msgs::Skeleton, msgs::StyleDemo, msgs::PredictedWindow, msgs::NodeStatus>;

/// A decoded, validated message with its topic.
struct Envelope {
  Topic topic;
  AnyMessage message;
};

struct DecodeOptions {
  /// Payloads above this are rejected (kOversize) before parsing. ZMQ_MAXMSGSIZE does the
  /// same on tcp and ipc; inproc bypasses it, so the codec checks too.
  std::size_t max_payload_bytes = kDefaultMaxMessageBytes;
};

/// [topic][message's full type name][serialized message]. Does not validate (a publisher
/// checks topic and type, Publisher::publish); the payload is what SerializeToString gives.
Multipart encode(std::string_view topic, const google::protobuf::Message& message);

/// Decodes and validates one wire message. Checks, in this order: frame count, payload
/// size, topic, type name, type against topic, protobuf parse, content (validate), and that
/// header.subject_id equals the topic's subject. Never throws on any input.
Result<Envelope, DecodeFailure> decode(const Multipart& frames, const DecodeOptions& options = {});

/// As decode, and the message must be of type M (else kWrongType).
template <typename M>
Result<M, DecodeFailure> decode_as(const Multipart& frames, const DecodeOptions& options = {}) {
  auto decoded = decode(frames, options);
  if (!decoded) return Failure{decoded.error()};
  if (auto* message = std::get_if<M>(&decoded->message)) return std::move(*message);
  return Failure{DecodeFailure{DecodeError::kWrongType, frames.empty() ? std::string() : frames[0],
                               "expected " + M::descriptor()->full_name() + ", got " +
                                   (frames.size() > 1 ? frames[1] : std::string())}};
}

/// Content checks of one message, as decode applies them after parsing (not the topic
/// checks). nullopt when valid. Use on messages built in code or read from files.
/// A Skeleton's stable_id is recomputed from its content and must match.
std::optional<DecodeFailure> validate(const msgs::PoseFrame& message);
std::optional<DecodeFailure> validate(const msgs::Skeleton& message);
std::optional<DecodeFailure> validate(const msgs::StyleDemo& message);
std::optional<DecodeFailure> validate(const msgs::PredictedWindow& message);
std::optional<DecodeFailure> validate(const msgs::NodeStatus& message);
/// The layout checks of a clip (sizes, finiteness, unit quaternions), shared by StyleDemo
/// and PredictedWindow. `field` names the clip in the message ("demonstration", "frames").
std::optional<DecodeFailure> validate(const msgs::PoseClip& clip, std::string_view field);

/// Rejections per DecodeError, for status reports and tests.
class DecodeErrorCounts {
 public:
  void add(DecodeError error) { ++counts_[static_cast<std::size_t>(error)]; }
  std::uint64_t operator[](DecodeError error) const { return counts_[static_cast<std::size_t>(error)]; }
  std::uint64_t total() const;

 private:
  std::array<std::uint64_t, kAllDecodeErrors.size()> counts_{};
};

}  // namespace stylecast::transport
