#include "stylecast/live/subject_streams.hpp"

#include <chrono>
#include <stdexcept>
#include <utility>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::live {
namespace tr = transport;

namespace {

double ms_between(const google::protobuf::Timestamp& later, const google::protobuf::Timestamp& earlier) {
  return std::chrono::duration<double, std::milli>(tr::to_system_time(later) - tr::to_system_time(earlier)).count();
}

}  // namespace

Eigen::Vector3d to_z_up_metres(const Eigen::Vector3d& mm, int up_axis) {
  const Eigen::Vector3d m = mm / 1000.0;
  if (up_axis == 1) return {m.x(), -m.z(), m.y()};
  return m;
}

std::string style_label(const msgs::StyleState& style) {
  if (!style.name().empty()) return style.name();
  switch (style.source()) {
    case msgs::STYLE_SOURCE_HISTORY: return "(history)";
    case msgs::STYLE_SOURCE_DEMONSTRATION: return "(demo)";
    case msgs::STYLE_SOURCE_PRESET: return "(preset)";
    default: return "-";
  }
}

SubjectStreams::SubjectStreams(std::size_t max_subjects) : max_subjects_(max_subjects) {
  if (max_subjects_ < 1) throw std::invalid_argument("SubjectStreams: max_subjects must be >= 1");
}

StreamUpdate SubjectStreams::add(const tr::Envelope& envelope) {
  StreamUpdate update;
  update.subject = envelope.topic.name;
  if (tr::is_subject_topic(envelope.topic.kind) && subjects_.count(envelope.topic.name) == 0 &&
      subjects_.size() >= max_subjects_) {
    ++ignored_;
    return update;
  }
  if (const auto* sk = std::get_if<msgs::Skeleton>(&envelope.message)) {
    SubjectStream& stream = subjects_[envelope.topic.name];
    if (stream.skeleton && stream.layout.skeleton_id == sk->stable_id()) return update;  // re-sent, unchanged
    auto skeleton = tr::skeleton_from_msg(*sk);
    if (!skeleton) {
      ++stream.undecodable;
      return update;
    }
    try {
      stream.mm_per_unit = kinematics::millimetres_per_unit(skeleton->length_unit);
    } catch (const std::invalid_argument&) {
      ++stream.undecodable;
      return update;
    }
    stream.layout = tr::PoseLayout::of(*skeleton);
    stream.frame_time_s = sk->frame_time_s();
    stream.skeleton = std::move(*skeleton);
    update.kind = StreamUpdate::Kind::kSkeleton;
  } else if (const auto* pose = std::get_if<msgs::PoseFrame>(&envelope.message)) {
    SubjectStream& stream = subjects_[envelope.topic.name];
    if (!stream.skeleton) {
      ++stream.poses_without_skeleton;
      return update;
    }
    auto p = tr::pose_from_msg(stream.layout, *pose);
    if (!p) {
      ++stream.undecodable;
      return update;
    }
    update.observed.frame_index = pose->frame_index();
    update.observed.frame_time_s = stream.frame_time_s;
    update.observed.positions_mm = kinematics::forward_kinematics(*stream.skeleton, *p) * stream.mm_per_unit;
    update.kind = StreamUpdate::Kind::kObserved;
  } else if (const auto* w = std::get_if<msgs::PredictedWindow>(&envelope.message)) {
    SubjectStream& stream = subjects_[envelope.topic.name];
    if (!stream.skeleton) return update;
    auto poses = tr::window_from_msg(stream.layout, *w);
    if (!poses) {
      ++stream.undecodable;
      return update;
    }
    eval::PredictionSample& sample = update.prediction;
    sample.first_frame_index = w->first_frame_index();
    sample.frame_time_s = w->frames().frame_time_s();
    for (auto& jp : poses->joint_positions) sample.positions_mm.push_back(jp * stream.mm_per_unit);
    sample.window_latency_ms = ms_between(w->header().publish_time(), w->header().capture_time());
    sample.compute_latency_ms =
        std::chrono::duration<double, std::milli>(tr::to_nanoseconds(w->compute_latency())).count();
    sample.style = style_label(w->style());
    if (sample.positions_mm.empty() || sample.frame_time_s <= 0) return update;
    update.kind = StreamUpdate::Kind::kPredicted;
  }
  return update;
}

}  // namespace stylecast::live
