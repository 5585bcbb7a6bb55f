#pragma once
// Topic names of the stylecast wire protocol: <kind>/<name>, e.g. "pose/S1", "status/node-1".
//
// ZeroMQ subscriptions match by prefix, so "pose/S1" would also match "pose/S10";
// Subscriber::subscribe() adds the exact check. Names cannot contain '/', so "pose/" is an
// unambiguous prefix for all subjects' poses.
#include <optional>
#include <string>
#include <string_view>

namespace stylecast::transport {

/// What a topic carries. Each kind carries exactly one message type (message_type_for).
enum class TopicKind {
  kPose,        ///< pose/<subject>: msgs::PoseFrame, at the frame rate
  kSkeleton,    ///< skeleton/<subject>: msgs::Skeleton, state-like (re-sent periodically)
  kStyle,       ///< style/<subject>: msgs::StyleDemo, state-like
  kPrediction,  ///< prediction/<subject>: msgs::PredictedWindow
  kStatus,      ///< status/<node>: msgs::NodeStatus
};

inline constexpr TopicKind kAllTopicKinds[] = {TopicKind::kPose, TopicKind::kSkeleton, TopicKind::kStyle,
                                              TopicKind::kPrediction, TopicKind::kStatus};

/// The prefix of every topic of a kind, slash included: "pose/", "skeleton/", ...
std::string_view topic_prefix(TopicKind kind);

/// Full protobuf type name carried on a kind of topic, e.g. "stylecast.msgs.PoseFrame".
std::string_view message_type_for(TopicKind kind);

/// True for the kinds whose name is a subject id (all but kStatus, whose name is a node).
bool is_subject_topic(TopicKind kind);

/// Longest subject or node name accepted.
inline constexpr std::size_t kMaxNameLength = 64;

/// True when `name` is a valid subject, node or publisher name: 1..kMaxNameLength
/// characters of [A-Za-z0-9_.-].
bool is_valid_name(std::string_view name);

/// "<prefix><name>". Throws std::invalid_argument when !is_valid_name(name).
std::string make_topic(TopicKind kind, std::string_view name);
inline std::string pose_topic(std::string_view subject) { return make_topic(TopicKind::kPose, subject); }
inline std::string skeleton_topic(std::string_view subject) { return make_topic(TopicKind::kSkeleton, subject); }
inline std::string style_topic(std::string_view subject) { return make_topic(TopicKind::kStyle, subject); }
inline std::string prediction_topic(std::string_view subject) {
  return make_topic(TopicKind::kPrediction, subject);
}
inline std::string status_topic(std::string_view node) { return make_topic(TopicKind::kStatus, node); }

/// A parsed topic.
struct Topic {
  TopicKind kind;
  std::string name;  ///< subject id, or node name for kStatus

  bool operator==(const Topic& other) const { return kind == other.kind && name == other.name; }
};

/// Parses "<kind>/<name>"; nullopt for an unknown kind or an invalid name.
std::optional<Topic> parse_topic(std::string_view topic);

/// The topic string of a parsed topic (inverse of parse_topic).
std::string to_string(const Topic& topic);

}  // namespace stylecast::transport
