// The figures of a node's status (NodeStatus, status_figures.hpp): per-subject counters and
// styles, latency percentiles, rejections by reason, sharding. What the tracker counts, and
// when, is subject_tracker.cpp.
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "stylecast/runtime/status_figures.hpp"
#include "stylecast/runtime/subject_tracker.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::runtime {
namespace {

void fill_reasons(const std::map<msgs::RejectReason, ReasonCount>& counts,
                  google::protobuf::RepeatedPtrField<msgs::RejectCount>* out) {
  for (const auto& [reason, c] : counts) {
    auto* r = out->Add();
    r->set_reason(reason);
    r->set_count(c.count);
    r->set_last_message(c.last_message);
  }
}

}  // namespace

msgs::StyleState StyleInUse::to_msg() const {
  msgs::StyleState s;
  s.set_source(source);
  s.set_name(name);
  s.set_request_publisher_id(request_publisher_id);
  s.set_request_sequence(request_sequence);
  s.set_adapted(adapted != nullptr);
  s.set_adapt_seconds(adapt_seconds);
  s.set_adapt_steps(static_cast<std::uint32_t>(adapt_steps));
  return s;
}

void LatencyWindow::add(std::chrono::nanoseconds latency, Clock::time_point when) {
  samples_.emplace_back(when, latency);
  while (samples_.size() > kCapacity) samples_.pop_front();
}

msgs::LatencyStats LatencyWindow::to_msg(Clock::time_point now, std::chrono::seconds span) const {
  msgs::LatencyStats out;
  std::vector<std::int64_t> v;
  for (const auto& [when, latency] : samples_)
    if (now - when <= span) v.push_back(latency.count());
  out.set_sample_count(v.size());
  if (v.empty()) return out;
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    return std::chrono::nanoseconds(v[std::min(i, v.size() - 1)]);
  };
  *out.mutable_window() = transport::to_duration(span);
  *out.mutable_p50() = transport::to_duration(pct(0.50));
  *out.mutable_p90() = transport::to_duration(pct(0.90));
  *out.mutable_p99() = transport::to_duration(pct(0.99));
  *out.mutable_max() = transport::to_duration(std::chrono::nanoseconds(v.back()));
  return out;
}

msgs::SubjectStatus SubjectState::to_msg(Clock::time_point now) const {
  msgs::SubjectStatus s;
  s.set_subject_id(id);
  s.set_frames_in(frames_in);
  s.set_windows_out(windows_out);
  fill_reasons(rejected, s.mutable_rejected());
  *s.mutable_current_style() = style.to_msg();
  *s.mutable_compute_latency() = latency.to_msg(now);
  s.set_gaps_bridged(gaps_bridged);
  s.set_frames_bridged(frames_bridged);
  s.set_history_resets(history_resets);
  s.set_windows_skipped(windows_skipped);
  s.set_first_frame_index(first_frame_index);
  s.set_last_frame_index(reported_last_index);
  return s;
}

msgs::NodeStatus SubjectTracker::status(Clock::time_point now) const {
  msgs::NodeStatus st;
  for (const auto& [id, s] : subjects_) *st.add_subjects() = s.to_msg(now);
  fill_reasons(unattributed_, st.mutable_unattributed_rejected());
  for (const auto& d : dropped_) *st.add_dropped_subjects() = d;
  st.set_subjects_dropped(subjects_dropped_);
  st.set_max_subjects(static_cast<std::uint32_t>(std::min<std::size_t>(options_.max_subjects, UINT32_MAX)));
  st.set_model_id(predictor_.model_id());
  *st.mutable_compute_latency() = all_latency_.to_msg(now);
  std::uint32_t adapted = 0;
  for (const auto& [id, s] : subjects_) adapted += s.style.adapted != nullptr;
  st.set_adaptations_done(adaptations_done_);
  st.set_adapted_subjects(adapted);
  st.set_adapted_bytes(adapter_ ? adapted * adapter_->adapted_bytes() : 0);
  st.set_adaptations_refused(adaptations_refused_);
  st.set_shard_index(options_.shard_index);
  st.set_shard_count(options_.shard_count);
  st.set_other_shard_messages(other_shard_messages_);
  if (options_.shard_count > 1) {
    auto heard = [&](std::uint32_t shard) {
      return shard == options_.shard_index ||
             (shard_heard_[shard] && now - *shard_heard_[shard] <= options_.shard_peer_timeout);
    };
    std::uint32_t shards_heard = 0;
    for (std::uint32_t i = 0; i < options_.shard_count; ++i) shards_heard += i != options_.shard_index && heard(i);
    st.set_peer_shards_heard(shards_heard);
    std::uint64_t unserved = 0;
    for (const auto& [id, seen] : other_shard_subjects_) {
      if (now - seen > options_.subject_timeout || heard(shard_of(id, options_.shard_count))) continue;
      if (++unserved <= kMaxUnservedListed) st.add_unserved_subjects(id);
    }
    st.set_unserved_subject_count(unserved);
  }
  return st;
}

}  // namespace stylecast::runtime
