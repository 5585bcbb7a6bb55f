#include "stylecast/transport/codec.hpp"

#include <climits>
#include <cmath>
#include <set>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <google/protobuf/stubs/logging.h>

#include "internal.hpp"
#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::transport {
namespace {

using Problem = std::optional<DecodeFailure>;

Problem problem(DecodeError error, std::string message) { return DecodeFailure{error, {}, std::move(message)}; }

// Wire strings go into log lines: keep them short and printable.
std::string printable(std::string_view text) {
  constexpr std::size_t kMax = 80;
  std::string out;
  for (const char c : text.substr(0, kMax)) out += (c >= 0x20 && c < 0x7f) ? c : '?';
  if (text.size() > kMax) out += "...";
  return out;
}

std::string number(double value) {
  std::ostringstream os;
  os << value;
  return os.str();
}

Problem check_finite(double value, const std::string& field) {
  if (!std::isfinite(value)) return problem(DecodeError::kNonFinite, field + " is " + number(value));
  return std::nullopt;
}

// A position of the input (root, bone offset, demonstration root): finite and within
// kMaxCoordinate, so that float32 windows still resolve it and nothing downstream overflows.
Problem check_coordinate(double value, const std::string& field) {
  if (auto p = check_finite(value, field)) return p;
  if (std::abs(value) > kMaxCoordinate)
    return problem(DecodeError::kOutOfRange, field + " is " + number(value) + ", beyond +-" + number(kMaxCoordinate) +
                                                 " (the stream's units)");
  return std::nullopt;
}

Problem check_vector3(const msgs::Vector3& v, const std::string& field) {
  if (auto p = check_coordinate(v.x(), field + ".x")) return p;
  if (auto p = check_coordinate(v.y(), field + ".y")) return p;
  return check_coordinate(v.z(), field + ".z");
}

Problem check_all_finite(const google::protobuf::RepeatedField<double>& values, const std::string& field) {
  for (int i = 0; i < values.size(); ++i)
    if (!std::isfinite(values[i]))
      return problem(DecodeError::kNonFinite, field + "[" + std::to_string(i) + "] is " + number(values[i]));
  return std::nullopt;
}

Problem check_size(const google::protobuf::RepeatedField<double>& values, std::uint64_t expected,
                   const std::string& field, const std::string& formula) {
  if (static_cast<std::uint64_t>(values.size()) != expected)
    return problem(DecodeError::kSizeMismatch, field + " has " + std::to_string(values.size()) + " values, expected " +
                                                   formula + " = " + std::to_string(expected));
  return std::nullopt;
}

// Finite values, then each (w, x, y, z) of unit norm.
Problem check_quaternions(const google::protobuf::RepeatedField<double>& wxyz, const std::string& field) {
  if (auto p = check_all_finite(wxyz, field)) return p;
  for (int q = 0; q + 3 < wxyz.size(); q += 4) {
    const double norm =
        std::sqrt(wxyz[q] * wxyz[q] + wxyz[q + 1] * wxyz[q + 1] + wxyz[q + 2] * wxyz[q + 2] + wxyz[q + 3] * wxyz[q + 3]);
    if (std::abs(norm - 1.0) > kQuaternionNormTolerance)
      return problem(DecodeError::kOutOfRange, field + ": quaternion " + std::to_string(q / 4) + " has norm " +
                                                   number(norm) + ", expected 1");
  }
  return std::nullopt;
}

Problem check_joint_count(std::uint32_t joint_count, const std::string& field) {
  if (joint_count == 0) return problem(DecodeError::kMissingField, field + " is 0");
  if (joint_count > kMaxJoints)
    return problem(DecodeError::kOutOfRange,
                   field + " is " + std::to_string(joint_count) + ", more than " + std::to_string(kMaxJoints));
  return std::nullopt;
}

Problem check_frame_time(double frame_time_s, const std::string& field) {
  if (auto p = check_finite(frame_time_s, field)) return p;
  if (frame_time_s <= 0.0) return problem(DecodeError::kOutOfRange, field + " is " + number(frame_time_s) + ", not > 0");
  return std::nullopt;
}

Problem check_name(const std::string& name, const std::string& field) {
  if (!name.empty() && !is_valid_name(name))
    return problem(DecodeError::kOutOfRange, field + " '" + printable(name) + "' is not 1-64 characters of [A-Za-z0-9_.-]");
  return std::nullopt;
}

Problem check_timestamp(bool present, const google::protobuf::Timestamp& t, const std::string& field) {
  if (present && !is_valid(t))
    return problem(DecodeError::kOutOfRange, field + " is not a valid time (seconds " + std::to_string(t.seconds()) +
                                                 ", nanos " + std::to_string(t.nanos()) + ")");
  return std::nullopt;
}

Problem check_duration(bool present, const google::protobuf::Duration& d, const std::string& field) {
  if (present && (!is_valid(d) || d.seconds() < 0 || d.nanos() < 0))
    return problem(DecodeError::kOutOfRange, field + " is not a valid non-negative duration (seconds " +
                                                 std::to_string(d.seconds()) + ", nanos " + std::to_string(d.nanos()) +
                                                 ")");
  return std::nullopt;
}

template <typename M>
Problem check_header(const M& message) {
  if (!message.has_header()) return problem(DecodeError::kMissingField, "header is missing");
  const msgs::Header& h = message.header();
  if (auto p = check_name(h.publisher_id(), "header.publisher_id")) return p;
  if (auto p = check_name(h.subject_id(), "header.subject_id")) return p;
  if (auto p = check_timestamp(h.has_capture_time(), h.capture_time(), "header.capture_time")) return p;
  return check_timestamp(h.has_publish_time(), h.publish_time(), "header.publish_time");
}

Problem check_latency(const msgs::LatencyStats& stats, const std::string& field) {
  if (auto p = check_duration(stats.has_window(), stats.window(), field + ".window")) return p;
  if (auto p = check_duration(stats.has_p50(), stats.p50(), field + ".p50")) return p;
  if (auto p = check_duration(stats.has_p90(), stats.p90(), field + ".p90")) return p;
  if (auto p = check_duration(stats.has_p99(), stats.p99(), field + ".p99")) return p;
  return check_duration(stats.has_max(), stats.max(), field + ".max");
}

Problem check_style_state(const msgs::StyleState& style, const std::string& field) {
  if (!msgs::StyleSource_IsValid(style.source()) || style.source() == msgs::STYLE_SOURCE_UNSPECIFIED)
    return problem(DecodeError::kOutOfRange, field + ".source is " + std::to_string(style.source()));
  return check_name(style.request_publisher_id(), field + ".request_publisher_id");
}

// Wire type name -> topic kind carrying it.
std::optional<TopicKind> kind_of_type(std::string_view type_name) {
  for (const TopicKind kind : kAllTopicKinds)
    if (message_type_for(kind) == type_name) return kind;
  return std::nullopt;
}

template <typename M>
Result<Envelope, DecodeFailure> parse_checked(Topic topic, const std::string& payload, const std::string& where) {
  auto fail = [&](DecodeError error, const std::string& message) {
    return Failure{DecodeFailure{error, to_string(topic), where + message}};
  };
  M message;
  bool parsed = false;
  {
    // libprotobuf logs every invalid UTF-8 string to stderr; on untrusted input that is a
    // log flood, and the failure is reported to the caller anyway.
    const google::protobuf::LogSilencer quiet;
    parsed = message.ParseFromArray(payload.data(), static_cast<int>(payload.size()));
  }
  if (!parsed)
    return fail(DecodeError::kUnparsable, "payload of " + std::to_string(payload.size()) +
                                              " bytes does not parse (garbage, truncated, or invalid UTF-8)");
  if (auto p = validate(message)) return fail(p->error, p->message);
  if (is_subject_topic(topic.kind) && message.header().subject_id() != topic.name)
    return fail(DecodeError::kInconsistent, "header.subject_id '" + printable(message.header().subject_id()) +
                                                "' differs from the topic's subject '" + topic.name + "'");
  return Envelope{std::move(topic), AnyMessage(std::move(message))};
}

}  // namespace

std::string_view to_string(DecodeError error) {
  switch (error) {
    case DecodeError::kFrameCount: return "frame_count";
    case DecodeError::kBadTopic: return "bad_topic";
    case DecodeError::kUnknownType: return "unknown_type";
    case DecodeError::kWrongType: return "wrong_type";
    case DecodeError::kOversize: return "oversize";
    case DecodeError::kUnparsable: return "unparsable";
    case DecodeError::kMissingField: return "missing_field";
    case DecodeError::kSizeMismatch: return "size_mismatch";
    case DecodeError::kNonFinite: return "non_finite";
    case DecodeError::kOutOfRange: return "out_of_range";
    case DecodeError::kInconsistent: return "inconsistent";
  }
  return "invalid";
}

msgs::RejectReason to_reject_reason(DecodeError error) {
  switch (error) {
    case DecodeError::kFrameCount: return msgs::REJECT_REASON_FRAME_COUNT;
    case DecodeError::kBadTopic: return msgs::REJECT_REASON_BAD_TOPIC;
    case DecodeError::kUnknownType: return msgs::REJECT_REASON_UNKNOWN_TYPE;
    case DecodeError::kWrongType: return msgs::REJECT_REASON_WRONG_TYPE;
    case DecodeError::kOversize: return msgs::REJECT_REASON_OVERSIZE;
    case DecodeError::kUnparsable: return msgs::REJECT_REASON_UNPARSABLE;
    case DecodeError::kMissingField: return msgs::REJECT_REASON_MISSING_FIELD;
    case DecodeError::kSizeMismatch: return msgs::REJECT_REASON_SIZE_MISMATCH;
    case DecodeError::kNonFinite: return msgs::REJECT_REASON_NON_FINITE;
    case DecodeError::kOutOfRange: return msgs::REJECT_REASON_OUT_OF_RANGE;
    case DecodeError::kInconsistent: return msgs::REJECT_REASON_INCONSISTENT;
  }
  return msgs::REJECT_REASON_UNSPECIFIED;
}

std::uint64_t DecodeErrorCounts::total() const {
  std::uint64_t sum = 0;
  for (const std::uint64_t c : counts_) sum += c;
  return sum;
}

Multipart encode(std::string_view topic, const google::protobuf::Message& message) {
  Multipart frames(3);
  frames[0] = std::string(topic);
  frames[1] = message.GetDescriptor()->full_name();
  message.SerializeToString(&frames[2]);
  return frames;
}

Result<Envelope, DecodeFailure> decode(const Multipart& frames, const DecodeOptions& options) {
  const std::string topic_text = frames.empty() ? std::string() : frames[0];
  if (frames.size() != 3)
    return Failure{DecodeFailure{DecodeError::kFrameCount, topic_text,
                                 printable(topic_text) + ": expected 3 frames [topic][type name][payload], got " +
                                     std::to_string(frames.size())}};
  const std::string& type_name = frames[1];
  const std::string& payload = frames[2];
  const std::string where = printable(topic_text) + " (" + printable(type_name) + "): ";
  auto fail = [&](DecodeError error, const std::string& message) {
    return Failure{DecodeFailure{error, topic_text, where + message}};
  };

  if (payload.size() > options.max_payload_bytes || payload.size() > static_cast<std::size_t>(INT_MAX))
    return fail(DecodeError::kOversize, "payload of " + std::to_string(payload.size()) + " bytes exceeds the limit of " +
                                            std::to_string(options.max_payload_bytes));
  std::optional<Topic> topic = parse_topic(topic_text);
  if (!topic)
    return fail(DecodeError::kBadTopic,
                "topic is not <pose|skeleton|style|prediction|status>/<name of [A-Za-z0-9_.-]>");
  const std::optional<TopicKind> type_kind = kind_of_type(type_name);
  if (!type_kind) return fail(DecodeError::kUnknownType, "not a stylecast message type");
  if (*type_kind != topic->kind)
    return fail(DecodeError::kWrongType, "topic carries " + std::string(message_type_for(topic->kind)));

  switch (topic->kind) {
    case TopicKind::kPose: return parse_checked<msgs::PoseFrame>(std::move(*topic), payload, where);
    case TopicKind::kSkeleton: return parse_checked<msgs::Skeleton>(std::move(*topic), payload, where);
    case TopicKind::kStyle: return parse_checked<msgs::StyleDemo>(std::move(*topic), payload, where);
    case TopicKind::kPrediction: return parse_checked<msgs::PredictedWindow>(std::move(*topic), payload, where);
    case TopicKind::kStatus: return parse_checked<msgs::NodeStatus>(std::move(*topic), payload, where);
  }
  return fail(DecodeError::kBadTopic, "unhandled topic kind");
}

std::optional<DecodeFailure> validate(const msgs::PoseFrame& m) {
  if (auto p = check_header(m)) return p;
  return internal::check_pose_frame_body(m);
}

std::optional<DecodeFailure> internal::check_pose_frame_body(const msgs::PoseFrame& m) {
  if (m.skeleton_id() == 0) return problem(DecodeError::kMissingField, "skeleton_id is 0");
  if (auto p = check_joint_count(m.joint_count(), "joint_count")) return p;
  if (!m.has_root_position()) return problem(DecodeError::kMissingField, "root_position is missing");
  if (auto p = check_vector3(m.root_position(), "root_position")) return p;
  if (auto p = check_size(m.rotations_wxyz(), 4ull * m.joint_count(), "rotations_wxyz", "4 * joint_count")) return p;
  return check_quaternions(m.rotations_wxyz(), "rotations_wxyz");
}

std::optional<DecodeFailure> validate(const msgs::PoseClip& m, std::string_view field_name) {
  const std::string field(field_name);
  if (m.skeleton_id() == 0) return problem(DecodeError::kMissingField, field + ".skeleton_id is 0");
  if (auto p = check_frame_time(m.frame_time_s(), field + ".frame_time_s")) return p;
  if (auto p = check_joint_count(m.joint_count(), field + ".joint_count")) return p;
  if (m.frame_count() == 0) return problem(DecodeError::kMissingField, field + ".frame_count is 0");
  const std::uint64_t frames = m.frame_count();
  if (auto p = check_size(m.root_positions(), 3 * frames, field + ".root_positions", "3 * frame_count")) return p;
  if (auto p = check_size(m.rotations_wxyz(), 4 * frames * m.joint_count(), field + ".rotations_wxyz",
                          "4 * joint_count * frame_count"))
    return p;
  for (int i = 0; i < m.root_positions_size(); ++i)
    if (auto p = check_coordinate(m.root_positions(i), field + ".root_positions[" + std::to_string(i) + "]")) return p;
  return check_quaternions(m.rotations_wxyz(), field + ".rotations_wxyz");
}

std::optional<DecodeFailure> validate(const msgs::Skeleton& m) {
  if (auto p = check_header(m)) return p;
  return internal::check_skeleton_body(m);
}

std::optional<DecodeFailure> internal::check_skeleton_body(const msgs::Skeleton& m) {
  if (m.stable_id() == 0) return problem(DecodeError::kMissingField, "stable_id is 0");
  if (m.joints_size() == 0) return problem(DecodeError::kMissingField, "joints is empty");
  if (static_cast<std::uint32_t>(m.joints_size()) > kMaxJoints)
    return problem(DecodeError::kOutOfRange, "joints has " + std::to_string(m.joints_size()) + " entries, more than " +
                                                 std::to_string(kMaxJoints));
  std::set<std::string_view> names;
  for (int j = 0; j < m.joints_size(); ++j) {
    const msgs::Joint& joint = m.joints(j);
    const std::string field = "joints[" + std::to_string(j) + "]";
    if (joint.name().empty()) return problem(DecodeError::kMissingField, field + ".name is empty");
    const std::string named = field + " '" + printable(joint.name()) + "'";
    if (!names.insert(joint.name()).second) return problem(DecodeError::kInconsistent, named + ": duplicate name");
    const bool parent_ok = j == 0 ? joint.parent() == -1 : (joint.parent() >= 0 && joint.parent() < j);
    if (!parent_ok)
      return problem(DecodeError::kInconsistent,
                     named + ": parent " + std::to_string(joint.parent()) +
                         (j == 0 ? " (the root's parent must be -1)" : " is not an earlier joint (topological order)"));
    if (!joint.has_offset()) return problem(DecodeError::kMissingField, named + ".offset is missing");
    if (auto p = check_vector3(joint.offset(), named + ".offset")) return p;
    if (joint.has_end_site())
      if (auto p = check_vector3(joint.end_site(), named + ".end_site")) return p;
    if (joint.rotation_order() == msgs::ROTATION_ORDER_UNSPECIFIED || !msgs::RotationOrder_IsValid(joint.rotation_order()))
      return problem(DecodeError::kOutOfRange, named + ".rotation_order is " + std::to_string(joint.rotation_order()));
  }
  if (m.length_unit() == msgs::LENGTH_UNIT_UNSPECIFIED || !msgs::LengthUnit_IsValid(m.length_unit()))
    return problem(DecodeError::kOutOfRange, "length_unit is " + std::to_string(m.length_unit()));
  if (m.up_axis() == msgs::UP_AXIS_UNSPECIFIED || !msgs::UpAxis_IsValid(m.up_axis()))
    return problem(DecodeError::kOutOfRange, "up_axis is " + std::to_string(m.up_axis()));
  if (m.translation_joint() < 0 || m.translation_joint() >= m.joints_size())
    return problem(DecodeError::kOutOfRange, "translation_joint " + std::to_string(m.translation_joint()) +
                                                 " is not a joint index (0.." + std::to_string(m.joints_size() - 1) + ")");
  if (auto p = check_frame_time(m.frame_time_s(), "frame_time_s")) return p;
  const std::uint64_t recomputed = internal::skeleton_from_msg_unchecked(m).stable_id();
  if (recomputed != m.stable_id())
    return problem(DecodeError::kInconsistent, "stable_id " + std::to_string(m.stable_id()) +
                                                   " is not the hash of the content (" + std::to_string(recomputed) + ")");
  return std::nullopt;
}

std::optional<DecodeFailure> validate(const msgs::StyleDemo& m) {
  if (auto p = check_header(m)) return p;
  if (m.style_name().size() > kMaxNameLength)
    return problem(DecodeError::kOutOfRange, "style_name has " + std::to_string(m.style_name().size()) +
                                                 " bytes, more than " + std::to_string(kMaxNameLength));
  switch (m.request_case()) {
    case msgs::StyleDemo::kDemonstration: return validate(m.demonstration(), "demonstration");
    case msgs::StyleDemo::kPreset:
      if (m.preset().empty()) return problem(DecodeError::kMissingField, "preset is empty");
      if (m.preset().size() > kMaxNameLength)
        return problem(DecodeError::kOutOfRange, "preset has " + std::to_string(m.preset().size()) + " bytes");
      return std::nullopt;
    case msgs::StyleDemo::kClear: return std::nullopt;
    case msgs::StyleDemo::REQUEST_NOT_SET: break;
  }
  return problem(DecodeError::kMissingField, "none of demonstration, preset, clear is set");
}

std::optional<DecodeFailure> internal::check_window_poses(const msgs::PredictedWindow& m) {
  if (!m.has_frames()) return problem(DecodeError::kMissingField, "frames is missing");
  if (auto p = validate(m.frames(), "frames")) return p;
  const std::uint64_t expected = 3ull * m.frames().joint_count() * m.frames().frame_count();
  if (auto p = check_size(m.joint_positions(), expected, "joint_positions", "3 * joint_count * frame_count")) return p;
  if (auto p = check_all_finite(m.joint_positions(), "joint_positions")) return p;
  if (!m.position_unit().empty()) {
    try {
      kinematics::millimetres_per_unit(m.position_unit());
    } catch (const std::invalid_argument&) {
      return problem(DecodeError::kOutOfRange, "position_unit '" + m.position_unit().substr(0, 16) +
                                                   "' is not one of mm, cm, m, in");
    }
  }
  if (m.position_up_axis() > 2)
    return problem(DecodeError::kOutOfRange,
                   "position_up_axis " + std::to_string(m.position_up_axis()) + " is not 0 (the skeleton's), 1 or 2");
  if (m.root_trajectory_size() != 0) {
    if (auto p = check_size(m.root_trajectory(), 3ull * m.frames().frame_count(), "root_trajectory", "3 * frame_count"))
      return p;
    if (auto p = check_all_finite(m.root_trajectory(), "root_trajectory")) return p;
  }
  if (m.joint_spread_size() != 0) {
    if (auto p = check_size(m.joint_spread(), 1ull * m.frames().joint_count() * m.frames().frame_count(), "joint_spread",
                            "joint_count * frame_count"))
      return p;
    if (auto p = check_all_finite(m.joint_spread(), "joint_spread")) return p;
    for (int i = 0; i < m.joint_spread_size(); ++i)
      if (m.joint_spread(i) < 0)
        return problem(DecodeError::kOutOfRange, "joint_spread[" + std::to_string(i) + "] is negative");
  }
  return std::nullopt;
}

std::optional<DecodeFailure> validate(const msgs::PredictedWindow& m) {
  if (auto p = check_header(m)) return p;
  if (auto p = internal::check_window_poses(m)) return p;
  if (m.model_id().empty()) return problem(DecodeError::kMissingField, "model_id is empty");
  if (!m.has_style()) return problem(DecodeError::kMissingField, "style is missing");
  if (auto p = check_style_state(m.style(), "style")) return p;
  if (auto p = check_timestamp(m.has_first_frame_time(), m.first_frame_time(), "first_frame_time")) return p;
  return check_duration(m.has_compute_latency(), m.compute_latency(), "compute_latency");
}

std::optional<DecodeFailure> validate(const msgs::NodeStatus& m) {
  if (auto p = check_header(m)) return p;
  if (auto p = check_timestamp(m.has_start_time(), m.start_time(), "start_time")) return p;
  if (auto p = check_latency(m.compute_latency(), "compute_latency")) return p;
  std::set<std::string_view> subjects;
  for (int i = 0; i < m.subjects_size(); ++i) {
    const msgs::SubjectStatus& s = m.subjects(i);
    const std::string field = "subjects[" + std::to_string(i) + "]";
    if (s.subject_id().empty()) return problem(DecodeError::kMissingField, field + ".subject_id is empty");
    if (auto p = check_name(s.subject_id(), field + ".subject_id")) return p;
    if (!subjects.insert(s.subject_id()).second)
      return problem(DecodeError::kInconsistent, field + ": duplicate subject '" + s.subject_id() + "'");
    if (auto p = check_latency(s.compute_latency(), field + ".compute_latency")) return p;
  }
  return std::nullopt;
}

}  // namespace stylecast::transport
