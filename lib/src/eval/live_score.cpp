#include "stylecast/eval/live_score.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stylecast::eval {

double mean_joint_distance(const kinematics::JointPositions& a, const kinematics::JointPositions& b) {
  if (a.rows() != b.rows() || a.rows() == 0)
    throw std::invalid_argument("mean_joint_distance: " + std::to_string(a.rows()) + " vs " +
                                std::to_string(b.rows()) + " joints");
  return (a - b).rowwise().norm().mean();
}

int frames_ahead(double horizon_ms, double frame_time_s) {
  const double frames = std::floor(horizon_ms / (1000.0 * frame_time_s) + 0.5 - 1e-6);
  // A frame time from the wire can be anything positive (1e-300 s): beyond any window, not UB.
  constexpr double kMostFrames = 1 << 30;
  if (!(frames < kMostFrames)) return static_cast<int>(kMostFrames);
  return std::max(1, static_cast<int>(frames));
}

LiveScorer::LiveScorer(LiveScoreOptions options) : options_(std::move(options)) {
  if (options_.horizons_ms.empty()) throw std::invalid_argument("LiveScorer: no horizons");
  for (double h : options_.horizons_ms)
    if (!(h > 0)) throw std::invalid_argument("LiveScorer: horizons must be positive");
}

LiveScorer::SubjectState& LiveScorer::state_of(const std::string& subject) {
  auto it = subjects_.find(subject);
  if (it == subjects_.end()) {
    it = subjects_.emplace(subject, SubjectState{}).first;
    it->second.horizons.resize(options_.horizons_ms.size());
  }
  return it->second;
}

void LiveScorer::add_observed(const std::string& subject, ObservedFrame frame, Clock::time_point now) {
  SubjectState& s = state_of(subject);
  if (s.newest_index && frame.frame_index + options_.match_slack_frames < *s.newest_index) {
    s.history.clear();  // the stream restarted: old windows refer to another motion
    s.cuts.clear();
    s.open.clear();
    s.newest_index.reset();
  }
  if (!s.newest_index || frame.frame_index > *s.newest_index) s.newest_index = frame.frame_index;
  if (options_.max_speed_mm_per_s > 0 && frame.frame_time_s > 0 && frame.frame_index > 0) {
    const auto previous = s.history.find(frame.frame_index - 1);
    if (previous != s.history.end() && previous->second.rows() == frame.positions_mm.rows() &&
        frame.positions_mm.rows() > 0 &&
        mean_joint_distance(previous->second, frame.positions_mm) > options_.max_speed_mm_per_s * frame.frame_time_s)
      s.cuts.insert(frame.frame_index);
  }
  s.history[frame.frame_index] = std::move(frame.positions_mm);
  while (s.history.size() > options_.history_frames) s.history.erase(s.history.begin());
  while (!s.cuts.empty() && !s.history.empty() && *s.cuts.begin() < s.history.begin()->first) s.cuts.erase(s.cuts.begin());
  ++s.frames_total;
  s.frame_times.push_back(now);
  score_open_windows(s, now);
  prune(s, now);
}

void LiveScorer::add_prediction(const std::string& subject, PredictionSample window, Clock::time_point now) {
  if (!(window.frame_time_s > 0)) throw std::invalid_argument("LiveScorer: frame_time_s must be positive");
  if (window.positions_mm.empty()) throw std::invalid_argument("LiveScorer: a window without frames");
  SubjectState& s = state_of(subject);
  ++s.windows_total;
  s.window_times.push_back(now);
  s.style = window.style;
  s.frame_time_s = window.frame_time_s;
  if (window.window_latency_ms) s.window_latency.add(now, *window.window_latency_ms);
  if (window.compute_latency_ms) s.compute_latency.add(now, *window.compute_latency_ms);
  OpenWindow open{std::move(window), std::vector<bool>(options_.horizons_ms.size(), false)};
  for (std::size_t h = 0; h < options_.horizons_ms.size(); ++h) {
    const int k = frames_ahead(options_.horizons_ms[h], open.sample.frame_time_s) - 1;
    if (k >= static_cast<int>(open.sample.positions_mm.size())) open.done[h] = true;  // beyond the window
  }
  s.open.push_back(std::move(open));
  score_open_windows(s, now);
  prune(s, now);
}

void LiveScorer::score_open_windows(SubjectState& s, Clock::time_point now) {
  for (auto it = s.open.begin(); it != s.open.end();) {
    OpenWindow& w = *it;
    const std::uint64_t first = w.sample.first_frame_index;
    bool mismatch = false;
    std::uint64_t last_target = first;
    for (std::size_t h = 0; h < w.done.size(); ++h) {
      const int k = frames_ahead(options_.horizons_ms[h], w.sample.frame_time_s) - 1;
      const std::uint64_t target = first + static_cast<std::uint64_t>(k);
      if (!w.done[h]) last_target = std::max(last_target, target);
      if (w.done[h]) continue;
      const auto real = s.history.find(target);
      if (real == s.history.end()) continue;
      const kinematics::JointPositions& predicted = w.sample.positions_mm[static_cast<std::size_t>(k)];
      if (predicted.rows() != real->second.rows() || predicted.rows() == 0) {
        mismatch = true;
        break;
      }
      w.done[h] = true;
      const auto cut = s.cuts.upper_bound(first == 0 ? 0 : first - 1);  // first cut after the last observed frame
      if (cut != s.cuts.end() && *cut <= target) {
        ++s.horizons[h].cut_total;
        s.horizons[h].cut_recent.push_back(now);
        continue;
      }
      s.horizons[h].model.add(now, mean_joint_distance(predicted, real->second));
      if (first > 0) {
        const auto last_observed = s.history.find(first - 1);
        if (last_observed != s.history.end() && last_observed->second.rows() == real->second.rows())
          s.horizons[h].zero_velocity.add(now, mean_joint_distance(last_observed->second, real->second));
      }
    }
    if (mismatch) {
      ++s.rejected_total;
      it = s.open.erase(it);
      continue;
    }
    const bool all_done = std::all_of(w.done.begin(), w.done.end(), [](bool d) { return d; });
    if (all_done) {
      it = s.open.erase(it);
      continue;
    }
    if (s.newest_index && *s.newest_index > last_target + options_.match_slack_frames) {
      for (std::size_t h = 0; h < w.done.size(); ++h)
        if (!w.done[h]) {
          ++s.horizons[h].unmatched_total;
          s.horizons[h].unmatched_recent.push_back(now);
        }
      it = s.open.erase(it);
      continue;
    }
    ++it;
  }
}

void LiveScorer::prune(SubjectState& s, Clock::time_point now) {
  const Clock::time_point horizon = now - options_.window;
  auto prune_samples = [&](std::deque<Sample>& d) {
    while (!d.empty() && d.front().time < horizon) d.pop_front();
  };
  auto prune_times = [&](std::deque<Clock::time_point>& d) {
    while (!d.empty() && d.front() < horizon) d.pop_front();
  };
  for (HorizonState& h : s.horizons) {
    prune_samples(h.model.recent);
    prune_samples(h.zero_velocity.recent);
    prune_times(h.unmatched_recent);
    prune_times(h.cut_recent);
  }
  prune_samples(s.window_latency.recent);
  prune_samples(s.compute_latency.recent);
  prune_times(s.window_times);
  prune_times(s.frame_times);
}

namespace {

LatencySummary latency_of(std::vector<double> values) {
  LatencySummary out;
  out.samples = values.size();
  if (values.empty()) return out;
  std::sort(values.begin(), values.end());
  double sum = 0;
  for (double v : values) sum += v;
  out.mean_ms = sum / static_cast<double>(values.size());
  auto percentile = [&](double p) {
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(values.size()))) - 1;
    return values[std::min(i, values.size() - 1)];
  };
  out.p50_ms = percentile(0.5);
  out.p90_ms = percentile(0.9);
  out.max_ms = values.back();
  return out;
}

}  // namespace

SubjectScore LiveScorer::summarize(const std::string& subject, const SubjectState& s, bool rolling) const {
  SubjectScore out;
  out.subject = subject;
  out.style = s.style;
  out.windows = rolling ? s.window_times.size() : s.windows_total;
  out.frames = rolling ? s.frame_times.size() : s.frames_total;
  out.rejected = s.rejected_total;
  for (std::size_t h = 0; h < options_.horizons_ms.size(); ++h) {
    const HorizonState& hs = s.horizons[h];
    HorizonScore score;
    score.horizon_ms = options_.horizons_ms[h];
    if (s.frame_time_s > 0) {
      score.frames = frames_ahead(score.horizon_ms, s.frame_time_s);
      score.actual_ms = score.frames * s.frame_time_s * 1000.0;
    }
    auto mean_of = [&](const Accumulator& a) -> std::optional<double> {
      if (rolling) {
        if (a.recent.empty()) return std::nullopt;
        double sum = 0;
        for (const Sample& x : a.recent) sum += x.value;
        return sum / static_cast<double>(a.recent.size());
      }
      if (a.total_count == 0) return std::nullopt;
      return a.total_sum / static_cast<double>(a.total_count);
    };
    score.samples = rolling ? hs.model.recent.size() : hs.model.total_count;
    score.model_mm = mean_of(hs.model);
    score.zero_velocity_mm = mean_of(hs.zero_velocity);
    score.unmatched = rolling ? hs.unmatched_recent.size() : hs.unmatched_total;
    score.cut = rolling ? hs.cut_recent.size() : hs.cut_total;
    out.horizons.push_back(score);
  }
  auto values_of = [&](const Accumulator& a) {
    std::vector<double> v;
    if (rolling)
      for (const Sample& x : a.recent) v.push_back(x.value);
    return v;
  };
  if (rolling) {
    out.window_latency = latency_of(values_of(s.window_latency));
    out.compute_latency = latency_of(values_of(s.compute_latency));
  } else {
    // Totals keep only the mean (no per-sample memory over a long run).
    out.window_latency.samples = s.window_latency.total_count;
    if (s.window_latency.total_count > 0)
      out.window_latency.mean_ms = s.window_latency.total_sum / static_cast<double>(s.window_latency.total_count);
    out.compute_latency.samples = s.compute_latency.total_count;
    if (s.compute_latency.total_count > 0)
      out.compute_latency.mean_ms = s.compute_latency.total_sum / static_cast<double>(s.compute_latency.total_count);
  }
  return out;
}

std::vector<SubjectScore> LiveScorer::report(Clock::time_point now) {
  std::vector<SubjectScore> out;
  for (auto& [subject, s] : subjects_) {
    prune(s, now);
    out.push_back(summarize(subject, s, true));
  }
  return out;
}

std::vector<SubjectScore> LiveScorer::totals() const {
  std::vector<SubjectScore> out;
  for (const auto& [subject, s] : subjects_) out.push_back(summarize(subject, s, false));
  return out;
}

}  // namespace stylecast::eval
