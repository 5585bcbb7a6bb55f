#include "wire.hpp"

#include <algorithm>
#include <cstdint>
#include <variant>

#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::node::wire {

// The runtime's enums carry the wire's values (converted by value below): checked here, where both are seen.
#define STYLECAST_SAME_VALUE(ours, theirs) static_assert(static_cast<int>(ours) == static_cast<int>(theirs), #ours)
STYLECAST_SAME_VALUE(runtime::RejectReason::kUnspecified, msgs::REJECT_REASON_UNSPECIFIED);
STYLECAST_SAME_VALUE(runtime::RejectReason::kFrameCount, msgs::REJECT_REASON_FRAME_COUNT);
STYLECAST_SAME_VALUE(runtime::RejectReason::kBadTopic, msgs::REJECT_REASON_BAD_TOPIC);
STYLECAST_SAME_VALUE(runtime::RejectReason::kUnknownType, msgs::REJECT_REASON_UNKNOWN_TYPE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kWrongType, msgs::REJECT_REASON_WRONG_TYPE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kOversize, msgs::REJECT_REASON_OVERSIZE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kUnparsable, msgs::REJECT_REASON_UNPARSABLE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kMissingField, msgs::REJECT_REASON_MISSING_FIELD);
STYLECAST_SAME_VALUE(runtime::RejectReason::kSizeMismatch, msgs::REJECT_REASON_SIZE_MISMATCH);
STYLECAST_SAME_VALUE(runtime::RejectReason::kNonFinite, msgs::REJECT_REASON_NON_FINITE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kOutOfRange, msgs::REJECT_REASON_OUT_OF_RANGE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kInconsistent, msgs::REJECT_REASON_INCONSISTENT);
STYLECAST_SAME_VALUE(runtime::RejectReason::kUnknownSkeleton, msgs::REJECT_REASON_UNKNOWN_SKELETON);
STYLECAST_SAME_VALUE(runtime::RejectReason::kOutOfOrder, msgs::REJECT_REASON_OUT_OF_ORDER);
STYLECAST_SAME_VALUE(runtime::RejectReason::kUnknownPreset, msgs::REJECT_REASON_UNKNOWN_PRESET);
STYLECAST_SAME_VALUE(runtime::RejectReason::kSkeletonMismatch, msgs::REJECT_REASON_SKELETON_MISMATCH);
STYLECAST_SAME_VALUE(runtime::RejectReason::kDuplicate, msgs::REJECT_REASON_DUPLICATE);
STYLECAST_SAME_VALUE(runtime::RejectReason::kDemoTooShort, msgs::REJECT_REASON_DEMO_TOO_SHORT);
STYLECAST_SAME_VALUE(runtime::RejectReason::kDemoSkeleton, msgs::REJECT_REASON_DEMO_SKELETON);
STYLECAST_SAME_VALUE(runtime::RejectReason::kSubjectLimit, msgs::REJECT_REASON_SUBJECT_LIMIT);
STYLECAST_SAME_VALUE(runtime::StyleSource::kUnspecified, msgs::STYLE_SOURCE_UNSPECIFIED);
STYLECAST_SAME_VALUE(runtime::StyleSource::kHistory, msgs::STYLE_SOURCE_HISTORY);
STYLECAST_SAME_VALUE(runtime::StyleSource::kDemonstration, msgs::STYLE_SOURCE_DEMONSTRATION);
STYLECAST_SAME_VALUE(runtime::StyleSource::kPreset, msgs::STYLE_SOURCE_PRESET);
#undef STYLECAST_SAME_VALUE

namespace {

runtime::Origin origin_of(const msgs::Header& h) { return {h.subject_id(), h.publisher_id(), h.sequence()}; }

runtime::Rejection rejection_of(const transport::DecodeFailure& failure) {
  return {static_cast<runtime::RejectReason>(transport::to_reject_reason(failure.error)), failure.message};
}

/// A decode result in the runtime's terms.
template <typename T>
Result<T, runtime::Rejection> input_of(Result<T, transport::DecodeFailure>&& decoded) {
  if (decoded) return std::move(*decoded);
  return Failure{rejection_of(decoded.error())};
}

std::chrono::system_clock::time_point system_time(const google::protobuf::Timestamp& t) {
  return transport::is_valid(t) ? transport::to_system_time(t) : std::chrono::system_clock::time_point{};
}

void fill_reasons(const std::map<runtime::RejectReason, runtime::ReasonCount>& counts,
                  google::protobuf::RepeatedPtrField<msgs::RejectCount>* out) {
  for (const auto& [reason, c] : counts) {
    auto* r = out->Add();
    r->set_reason(reject_reason(reason));
    r->set_count(c.count);
    r->set_last_message(c.last_message);
  }
}

}  // namespace

runtime::SkeletonInput skeleton_input(const msgs::Skeleton& msg) {
  runtime::SkeletonInput in;
  in.origin = origin_of(msg.header());
  in.stable_id = msg.stable_id();
  in.frame_time_s = msg.frame_time_s();
  in.skeleton = input_of(transport::skeleton_from_msg(msg));
  return in;
}

runtime::PoseInput pose_input(const msgs::PoseFrame& msg) {
  runtime::PoseInput in;
  in.origin = origin_of(msg.header());
  in.frame_index = msg.frame_index();
  in.skeleton_id = msg.skeleton_id();
  in.joint_count = msg.joint_count();
  // Decoded against the frame's own declaration: the subject's skeleton is the tracker's to check.
  in.pose = input_of(transport::pose_from_msg({msg.skeleton_id(), static_cast<int>(msg.joint_count())}, msg));
  in.capture_time = system_time(msg.header().capture_time());
  in.wire_bytes = msg.ByteSizeLong();
  return in;
}

runtime::StyleInput style_input(const msgs::StyleDemo& msg) {
  runtime::StyleInput in;
  in.origin = origin_of(msg.header());
  in.style_name = msg.style_name();
  if (msg.has_clear()) {
    in.request = runtime::StyleInput::Request::kClear;
  } else if (msg.has_demonstration()) {
    in.request = runtime::StyleInput::Request::kDemonstration;
    const msgs::PoseClip& clip = msg.demonstration();
    in.skeleton_id = clip.skeleton_id();
    in.joint_count = clip.joint_count();
    in.demonstration =
        input_of(transport::clip_from_msg({clip.skeleton_id(), static_cast<int>(clip.joint_count())}, clip));
  } else {
    in.request = runtime::StyleInput::Request::kPreset;  // no request at all: an unnamed preset
    in.preset = msg.preset();
  }
  in.wire_bytes = msg.ByteSizeLong();
  return in;
}

runtime::PeerStatus peer_status(const msgs::NodeStatus& msg) { return {msg.shard_index(), msg.shard_count()}; }

runtime::Rejection rejection(const transport::DecodeFailure& failure) { return rejection_of(failure); }

void feed(runtime::SubjectTracker& tracker, const transport::Envelope& envelope, Clock::time_point now) {
  if (const auto* p = std::get_if<msgs::PoseFrame>(&envelope.message)) return tracker.on_pose(pose_input(*p), now);
  if (const auto* k = std::get_if<msgs::Skeleton>(&envelope.message))
    return tracker.on_skeleton(skeleton_input(*k), now);
  if (const auto* d = std::get_if<msgs::StyleDemo>(&envelope.message)) return tracker.on_style(style_input(*d), now);
  if (const auto* st = std::get_if<msgs::NodeStatus>(&envelope.message))
    return tracker.on_peer_status(peer_status(*st), now);
}

void feed(runtime::SubjectTracker& tracker, const transport::DecodeFailure& failure, Clock::time_point now) {
  const auto topic = transport::parse_topic(failure.topic);
  const bool named = topic && transport::is_subject_topic(topic->kind);
  tracker.on_rejected(named ? topic->name : std::string(), failure.topic, rejection_of(failure), now);
}

msgs::RejectReason reject_reason(runtime::RejectReason reason) { return static_cast<msgs::RejectReason>(reason); }

msgs::StyleState style_state(const runtime::StyleInUse& style) {
  msgs::StyleState s;
  s.set_source(static_cast<msgs::StyleSource>(style.source));
  s.set_name(style.name);
  s.set_request_publisher_id(style.request_publisher_id);
  s.set_request_sequence(style.request_sequence);
  s.set_adapted(style.adapted != nullptr);
  s.set_adapt_seconds(style.adapt_seconds);
  s.set_adapt_steps(static_cast<std::uint32_t>(style.adapt_steps));
  return s;
}

msgs::LatencyStats latency_stats(const runtime::LatencyStats& stats) {
  msgs::LatencyStats out;
  out.set_sample_count(stats.sample_count);
  if (stats.sample_count == 0) return out;
  *out.mutable_window() = transport::to_duration(stats.window);
  *out.mutable_p50() = transport::to_duration(stats.p50);
  *out.mutable_p90() = transport::to_duration(stats.p90);
  *out.mutable_p99() = transport::to_duration(stats.p99);
  *out.mutable_max() = transport::to_duration(stats.max);
  return out;
}

msgs::SubjectStatus subject_status(const runtime::SubjectSummary& summary) {
  msgs::SubjectStatus s;
  s.set_subject_id(summary.id);
  s.set_frames_in(summary.frames_in);
  s.set_windows_out(summary.windows_out);
  fill_reasons(summary.rejected, s.mutable_rejected());
  *s.mutable_current_style() = style_state(summary.style);
  *s.mutable_compute_latency() = latency_stats(summary.latency);
  s.set_gaps_bridged(summary.gaps_bridged);
  s.set_mapping(summary.mapping);
  s.set_frames_bridged(summary.frames_bridged);
  s.set_history_resets(summary.history_resets);
  s.set_windows_skipped(summary.windows_skipped);
  s.set_first_frame_index(summary.first_frame_index);
  s.set_last_frame_index(summary.last_frame_index);
  return s;
}

msgs::PredictedWindow window(const runtime::ComputedWindow& computed, const transport::PositionFrame& positions) {
  msgs::PredictedWindow w = transport::window_to_msg(*computed.skeleton, computed.poses, computed.first_frame_index,
                                                     computed.frame_time_s, positions, computed.spread,
                                                     computed.skeleton_id);
  w.mutable_header()->set_subject_id(computed.subject);
  *w.mutable_header()->mutable_capture_time() = transport::to_timestamp(computed.capture_time);
  *w.mutable_first_frame_time() = transport::to_timestamp(
      computed.capture_time + std::chrono::duration_cast<std::chrono::system_clock::duration>(
                                  std::chrono::duration<double>(computed.frame_time_s)));
  w.set_model_id(computed.model_id);
  *w.mutable_style() = style_state(computed.style);
  return w;
}

msgs::NodeStatus status(const runtime::SubjectTracker& tracker, Clock::time_point now) {
  msgs::NodeStatus st;
  for (const auto& [id, s] : tracker.subjects()) *st.add_subjects() = subject_status(s.summary(now));
  fill_reasons(tracker.unattributed(), st.mutable_unattributed_rejected());
  for (const auto& d : tracker.dropped()) *st.add_dropped_subjects() = subject_status(d);
  st.set_subjects_dropped(tracker.subjects_dropped());
  const auto& options = tracker.options();
  st.set_max_subjects(static_cast<std::uint32_t>(std::min<std::size_t>(options.max_subjects, UINT32_MAX)));
  st.set_model_id(tracker.model_id());
  *st.mutable_compute_latency() = latency_stats(tracker.latency().stats(now));
  st.set_adaptations_done(tracker.adaptations_done());
  st.set_adapted_subjects(tracker.adapted_subjects());
  st.set_adapted_bytes(tracker.adapted_bytes());
  st.set_adaptations_refused(tracker.adaptations_refused());
  st.set_shard_index(options.shard_index);
  st.set_shard_count(options.shard_count);
  st.set_other_shard_messages(tracker.other_shard_messages());
  if (options.shard_count > 1) {
    const runtime::ShardReport shards = tracker.shards(now);
    st.set_peer_shards_heard(shards.peer_shards_heard);
    for (const auto& id : shards.unserved_subjects) st.add_unserved_subjects(id);
    st.set_unserved_subject_count(shards.unserved_subject_count);
  }
  return st;
}

}  // namespace stylecast::node::wire
