#include "stylecast/transport/topic_stats.hpp"

#include "internal.hpp"

#include <algorithm>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <stdexcept>
#include <variant>

#include "stylecast/transport/message_summary.hpp"

namespace stylecast::transport {

SequenceCounts& SequenceCounts::operator+=(const SequenceCounts& other) {
  missing += other.missing;
  gaps += other.gaps;
  duplicates += other.duplicates;
  out_of_order += other.out_of_order;
  restarts += other.restarts;
  unsequenced += other.unsequenced;
  return *this;
}

bool SequenceCounts::clean() const {
  return missing == 0 && gaps == 0 && duplicates == 0 && out_of_order == 0 && restarts == 0 && unsequenced == 0;
}

// ---------------------------------------------------------------------------------------
// Sequence numbers

void TopicStatistics::SequenceTracker::feed(std::uint64_t sequence) {
  ++messages_;
  if (sequence == 0) {
    ++counts_.unsequenced;
    return;
  }
  if (highest_ == 0) {  // the first one: whatever came before was sent before we joined
    first_ = highest_ = sequence;
    return;
  }
  if (sequence > highest_) {
    if (sequence > highest_ + 1) {
      ++counts_.gaps;
      counts_.missing += sequence - highest_ - 1;
      // Remember individually only what is within the horizon of the new highest.
      const std::uint64_t lowest_kept = sequence > kSequenceHorizon ? sequence - kSequenceHorizon + 1 : 1;
      const std::uint64_t from = std::max(highest_ + 1, lowest_kept);
      const std::uint64_t id = next_gap_id_++;
      OpenGap& gap = open_gaps_[id];
      gap.closable = from == highest_ + 1;
      for (std::uint64_t s = from; s < sequence; ++s) missing_.emplace_hint(missing_.end(), s, id);
      gap.remembered = sequence - from;
      if (gap.remembered == 0) open_gaps_.erase(id);
    }
    highest_ = sequence;
    while (!missing_.empty() && highest_ > kSequenceHorizon && missing_.begin()->first <= highest_ - kSequenceHorizon)
      forget_missing(missing_.begin());
    return;
  }
  if (sequence == highest_) {
    ++counts_.duplicates;
    return;
  }
  if (const auto it = missing_.find(sequence); it != missing_.end()) {
    --counts_.missing;
    ++counts_.out_of_order;
    const auto gap = open_gaps_.find(it->second);
    missing_.erase(it);
    if (--gap->second.remembered == 0) {
      if (gap->second.closable) --counts_.gaps;  // every number of it arrived: reordering, not loss
      open_gaps_.erase(gap);
    }
    return;
  }
  if (sequence == 1) {
    ++counts_.restarts;
    first_ = highest_ = 1;
    missing_.clear();  // what the previous run missed stays counted
    open_gaps_.clear();
    return;
  }
  // Before our first message (it overtook this one as we joined), or too old to know.
  if (sequence < first_ || highest_ - sequence >= kSequenceHorizon) {
    ++counts_.out_of_order;
    return;
  }
  ++counts_.duplicates;
}

// A missing number leaves memory for good: its gap can no longer close.
void TopicStatistics::SequenceTracker::forget_missing(std::map<std::uint64_t, std::uint64_t>::iterator it) {
  const auto gap = open_gaps_.find(it->second);
  missing_.erase(it);
  gap->second.closable = false;
  if (--gap->second.remembered == 0) open_gaps_.erase(gap);
}

PublisherReport TopicStatistics::SequenceTracker::report(const std::string& publisher_id) const {
  PublisherReport out;
  out.publisher_id = publisher_id;
  out.messages = messages_;
  out.first_sequence = first_;
  out.last_sequence = highest_;
  out.sequence = counts_;
  return out;
}

// ---------------------------------------------------------------------------------------
// Topics

TopicStatistics::TopicStatistics(std::size_t window) : window_(window) {
  if (window < 2) throw std::invalid_argument("TopicStatistics: window must hold at least 2 messages, got " +
                                              std::to_string(window));
}

TopicStatistics::TopicState& TopicStatistics::state_of(std::string_view topic, Clock::time_point receive_time) {
  auto it = topics_.find(topic);
  if (it == topics_.end()) it = topics_.emplace(std::string(topic), TopicState{}).first;
  TopicState& state = it->second;
  if (state.last_receive && receive_time < *state.last_receive)
    throw std::invalid_argument("TopicStatistics: receive time of " + it->first +
                                " went backwards (use a steady clock)");
  if (!state.first_receive) state.first_receive = receive_time;
  state.last_receive = receive_time;
  return state;
}

void TopicStatistics::feed(std::string_view topic, const msgs::Header& header, Clock::time_point receive_time) {
  TopicState& state = state_of(topic, receive_time);
  ++state.messages;
  ++total_messages_;
  state.window.push_back(receive_time);
  while (state.window.size() > window_) state.window.pop_front();
  if (!state.first_accepted) state.first_accepted = receive_time;
  state.last_accepted = receive_time;
  auto publisher = state.publishers.find(header.publisher_id());
  if (publisher == state.publishers.end())
    publisher = state.publishers.emplace(header.publisher_id(), SequenceTracker{}).first;
  publisher->second.feed(header.sequence());
}

void TopicStatistics::feed(const Envelope& envelope, Clock::time_point receive_time) {
  feed(to_string(envelope.topic), header_of(envelope.message), receive_time);
}

void TopicStatistics::feed_rejected(const DecodeFailure& failure, Clock::time_point receive_time) {
  const std::string topic = failure.topic.empty() ? std::string("(no topic)") : printable_wire_text(failure.topic, 64);
  TopicState& state = state_of(topic, receive_time);
  ++state.rejected;
  ++total_rejected_;
  state.rejected_by_error.add(failure.error);
  state.last_rejection = std::string(to_string(failure.error)) + ": " + failure.message;
}

TopicReport TopicStatistics::report_of(const std::string& topic, const TopicState& state) const {
  using Seconds = std::chrono::duration<double>;
  TopicReport out;
  out.topic = topic;
  out.messages = state.messages;
  out.rejected = state.rejected;
  out.rejected_by_error = state.rejected_by_error;
  out.last_rejection = state.last_rejection;
  if (state.first_receive) out.first_receive = *state.first_receive;
  if (state.last_receive) out.last_receive = *state.last_receive;

  out.window_messages = state.window.size();
  if (state.window.size() >= 2) {
    const double span_s = Seconds(state.window.back() - state.window.front()).count();
    if (span_s > 0) {
      const auto intervals = static_cast<double>(state.window.size() - 1);
      IntervalStats stats;
      stats.mean_s = span_s / intervals;
      stats.min_s = INFINITY;
      stats.max_s = 0;
      double sum_squares = 0;
      for (std::size_t i = 1; i < state.window.size(); ++i) {
        const double dt_s = Seconds(state.window[i] - state.window[i - 1]).count();
        stats.min_s = std::min(stats.min_s, dt_s);
        stats.max_s = std::max(stats.max_s, dt_s);
        sum_squares += (dt_s - stats.mean_s) * (dt_s - stats.mean_s);
      }
      stats.stddev_s = std::sqrt(sum_squares / intervals);
      out.rate_hz = intervals / span_s;
      out.interval = stats;
    }
  }
  if (state.messages >= 2) {
    const double span_s = Seconds(*state.last_accepted - *state.first_accepted).count();
    if (span_s > 0) out.mean_rate_hz = static_cast<double>(state.messages - 1) / span_s;
  }

  for (const auto& [publisher_id, tracker] : state.publishers) {
    out.publishers.push_back(tracker.report(publisher_id));
    out.sequence += out.publishers.back().sequence;
  }
  return out;
}

std::vector<TopicReport> TopicStatistics::report() const {
  std::vector<TopicReport> out;
  out.reserve(topics_.size());
  for (const auto& [topic, state] : topics_) out.push_back(report_of(topic, state));
  return out;
}

std::optional<TopicReport> TopicStatistics::report(std::string_view topic) const {
  const auto it = topics_.find(topic);
  if (it == topics_.end()) return std::nullopt;
  return report_of(it->first, it->second);
}

const msgs::Header& header_of(const AnyMessage& message) {
  return std::visit([](const auto& m) -> const msgs::Header& { return m.header(); }, message);
}

// ---------------------------------------------------------------------------------------
// Text

namespace {

using internal::printf_string;
using internal::ull;

// The problems worth a word, in the order a reader cares: missing, duplicates, reorder, ...
std::string sequence_text(const SequenceCounts& s) {
  std::string out = printf_string("missing %llu (%llu gaps)  dup %llu  reorder %llu", ull(s.missing), ull(s.gaps),
                                  ull(s.duplicates), ull(s.out_of_order));
  if (s.restarts > 0) out += printf_string("  restarts %llu", ull(s.restarts));
  if (s.unsequenced > 0) out += printf_string("  unsequenced %llu", ull(s.unsequenced));
  return out;
}

std::string padded(const std::string& text, std::size_t width) {
  return text.size() >= width ? text : text + std::string(width - text.size(), ' ');
}

}  // namespace

std::string format_rate_line(const TopicReport& report, std::size_t topic_width) {
  std::string out = padded(report.topic, topic_width) + "  ";
  if (report.rate_hz && report.interval) {
    const IntervalStats& i = *report.interval;
    out += printf_string("%8.2f Hz  interval %.1f ms (min %.1f, max %.1f, std %.1f)  window %zu", *report.rate_hz,
                         i.mean_s * 1e3, i.min_s * 1e3, i.max_s * 1e3, i.stddev_s * 1e3, report.window_messages);
  } else {
    out += printf_string("%8s Hz  (%zu message%s in the window)", "-", report.window_messages,
                         report.window_messages == 1 ? "" : "s");
  }
  out += printf_string("  msgs %llu  ", ull(report.messages)) + sequence_text(report.sequence);
  if (report.rejected > 0) out += printf_string("  rejected %llu", ull(report.rejected));
  return out;
}

std::string format_summary(const std::vector<TopicReport>& reports, double duration_s) {
  std::size_t width = 5;  // "TOPIC"
  for (const TopicReport& r : reports) width = std::max(width, r.topic.size());
  for (const TopicReport& r : reports)
    if (r.publishers.size() > 1)
      for (const PublisherReport& p : r.publishers) width = std::max(width, p.publisher_id.size() + 4);

  const char* row = "%10llu %9s %8llu %6llu %6llu %8llu %9llu %9llu\n";
  auto rate_text = [](const std::optional<double>& rate) { return rate ? printf_string("%.2f", *rate) : "-"; };

  std::string out = padded("TOPIC", width) +
                    printf_string(" %10s %9s %8s %6s %6s %8s %9s %9s\n", "MSGS", "MEAN_HZ", "MISSING", "GAPS", "DUP",
                                  "REORDER", "RESTARTS", "REJECTED");
  std::uint64_t messages = 0, rejected = 0;
  SequenceCounts total;
  for (const TopicReport& r : reports) {
    const SequenceCounts& s = r.sequence;
    out += padded(r.topic, width) + " " +
           printf_string(row, ull(r.messages), rate_text(r.mean_rate_hz).c_str(), ull(s.missing), ull(s.gaps),
                         ull(s.duplicates), ull(s.out_of_order), ull(s.restarts), ull(r.rejected));
    if (r.publishers.size() > 1) {
      for (const PublisherReport& p : r.publishers) {
        const SequenceCounts& ps = p.sequence;
        out += padded("  @ " + (p.publisher_id.empty() ? std::string("(no id)") : p.publisher_id), width) + " " +
               printf_string(row, ull(p.messages), "", ull(ps.missing), ull(ps.gaps), ull(ps.duplicates),
                             ull(ps.out_of_order), ull(ps.restarts), 0ULL);
      }
    }
    if (!r.last_rejection.empty()) out += "  last rejection: " + r.last_rejection + "\n";
    messages += r.messages;
    rejected += r.rejected;
    total += s;
  }
  out += printf_string("%llu messages on %zu topic%s in %.1f s: %llu missing in %llu gaps, %llu duplicates, %llu out "
                       "of order, %llu rejected\n",
                       ull(messages), reports.size(), reports.size() == 1 ? "" : "s", duration_s, ull(total.missing),
                       ull(total.gaps), ull(total.duplicates), ull(total.out_of_order), ull(rejected));
  return out;
}

}  // namespace stylecast::transport
