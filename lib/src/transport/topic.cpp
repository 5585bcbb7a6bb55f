#include "stylecast/transport/topic.hpp"

#include <stdexcept>

namespace stylecast::transport {

std::string_view topic_prefix(TopicKind kind) {
  switch (kind) {
    case TopicKind::kPose: return "pose/";
    case TopicKind::kSkeleton: return "skeleton/";
    case TopicKind::kStyle: return "style/";
    case TopicKind::kPrediction: return "prediction/";
    case TopicKind::kStatus: return "status/";
  }
  throw std::invalid_argument("topic_prefix: invalid TopicKind");
}

std::string_view message_type_for(TopicKind kind) {
  switch (kind) {
    case TopicKind::kPose: return "stylecast.msgs.PoseFrame";
    case TopicKind::kSkeleton: return "stylecast.msgs.Skeleton";
    case TopicKind::kStyle: return "stylecast.msgs.StyleDemo";
    case TopicKind::kPrediction: return "stylecast.msgs.PredictedWindow";
    case TopicKind::kStatus: return "stylecast.msgs.NodeStatus";
  }
  throw std::invalid_argument("message_type_for: invalid TopicKind");
}

bool is_subject_topic(TopicKind kind) { return kind != TopicKind::kStatus; }

bool is_valid_name(std::string_view name) {
  if (name.empty() || name.size() > kMaxNameLength) return false;
  for (const char c : name) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
                    c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

std::string make_topic(TopicKind kind, std::string_view name) {
  if (!is_valid_name(name))
    throw std::invalid_argument("invalid topic name '" + std::string(name) +
                                "': use 1-64 characters of [A-Za-z0-9_.-]");
  std::string topic(topic_prefix(kind));
  topic += name;
  return topic;
}

std::optional<Topic> parse_topic(std::string_view topic) {
  for (const TopicKind kind : kAllTopicKinds) {
    const std::string_view prefix = topic_prefix(kind);
    if (topic.substr(0, prefix.size()) != prefix) continue;
    const std::string_view name = topic.substr(prefix.size());
    if (!is_valid_name(name)) return std::nullopt;
    return Topic{kind, std::string(name)};
  }
  return std::nullopt;
}

std::string to_string(const Topic& topic) { return make_topic(topic.kind, topic.name); }

}  // namespace stylecast::transport
