// The figures of a node's status (status_figures.hpp): a subject's counters and style, latency
// percentiles, adaptations, the shard group. What the tracker counts, and when, is
// subject_tracker.cpp; node/wire.cpp writes these into NodeStatus.
#include "stylecast/runtime/status_figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "stylecast/runtime/subject_tracker.hpp"

namespace stylecast::runtime {

void LatencyWindow::add(std::chrono::nanoseconds latency, Clock::time_point when) {
  samples_.emplace_back(when, latency);
  while (samples_.size() > kCapacity) samples_.pop_front();
}

LatencyStats LatencyWindow::stats(Clock::time_point now, std::chrono::seconds span) const {
  LatencyStats out;
  std::vector<std::int64_t> v;
  for (const auto& [when, latency] : samples_)
    if (now - when <= span) v.push_back(latency.count());
  out.sample_count = v.size();
  if (v.empty()) return out;
  std::sort(v.begin(), v.end());
  auto pct = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
    return std::chrono::nanoseconds(v[std::min(i, v.size() - 1)]);
  };
  out.window = span;
  out.p50 = pct(0.50);
  out.p90 = pct(0.90);
  out.p99 = pct(0.99);
  out.max = std::chrono::nanoseconds(v.back());
  return out;
}

SubjectSummary SubjectState::summary(Clock::time_point now) const {
  SubjectSummary s;
  s.id = id;
  s.frames_in = frames_in;
  s.windows_out = windows_out;
  s.rejected = rejected;
  s.style = style;
  s.latency = latency.stats(now);
  s.gaps_bridged = gaps_bridged;
  s.frames_bridged = frames_bridged;
  s.history_resets = history_resets;
  s.windows_skipped = windows_skipped;
  s.first_frame_index = first_frame_index;
  s.last_frame_index = reported_last_index;
  s.mapping = mapping;
  return s;
}

std::uint32_t SubjectTracker::adapted_subjects() const {
  std::uint32_t adapted = 0;
  for (const auto& [id, s] : subjects_) adapted += s.style.adapted != nullptr;
  return adapted;
}

std::size_t SubjectTracker::adapted_bytes() const {
  return adapter_ ? adapted_subjects() * adapter_->adapted_bytes() : 0;
}

std::string SubjectTracker::model_id() const { return predictor_.model_id(); }

ShardReport SubjectTracker::shards(Clock::time_point now) const {
  ShardReport report;
  if (options_.shard_count < 2) return report;
  auto heard = [&](std::uint32_t shard) {
    return shard == options_.shard_index ||
           (shard_heard_[shard] && now - *shard_heard_[shard] <= options_.shard_peer_timeout);
  };
  for (std::uint32_t i = 0; i < options_.shard_count; ++i)
    report.peer_shards_heard += i != options_.shard_index && heard(i);
  for (const auto& [id, seen] : other_shard_subjects_) {
    if (now - seen > options_.subject_timeout || heard(shard_of(id, options_.shard_count))) continue;
    if (++report.unserved_subject_count <= kMaxUnservedListed) report.unserved_subjects.push_back(id);
  }
  return report;
}

}  // namespace stylecast::runtime
