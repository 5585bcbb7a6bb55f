#pragma once
// Per-topic traffic statistics as a receiver sees them: message rate over a sliding window,
// the spread of the intervals between messages, and the health of each publisher's
// sequence numbers (Header.sequence: 1, 2, ... per publisher_id and topic).
//
// This is what `stylecast topic hz` prints; a node or a test can use it on any stream.
// It measures, it does not judge: a duplicate on skeleton/ or style/ is the expected
// periodic re-send of a latched topic (latched_publisher.hpp), a gap on pose/ is a loss.
//
// Sequence rules, per (publisher_id, topic), against the highest sequence seen so far:
//  - the first message starts the count: earlier ones (sent before we joined) are not missing;
//  - highest + 1 is in order; highest + k (k > 1) is one gap of k - 1 missing messages;
//  - a number that is missing arrives later: out of order, and no longer missing (a gap
//    whose numbers all arrived this way is no longer a gap: that was reordering, not loss);
//  - highest itself, or another number already received: a duplicate;
//  - 1 after a higher number: the publisher restarted (counting starts again from 1);
//  - 0: not set (unsequenced), ignored by the rules above.
// Only the last kSequenceHorizon numbers are remembered individually; a late message older
// than that counts as out of order (it may have been a duplicate: we cannot tell).
//
// Not thread-safe. Times are the receiver's steady clock, not the header's wall-clock stamps,
// so the rate is what this process observes (network and scheduling jitter included).
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/msgs/header.pb.h"
#include "stylecast/transport/codec.hpp"

namespace stylecast::transport {

/// Sequence-number health of one publisher on one topic, or summed over publishers.
struct SequenceCounts {
  std::uint64_t missing = 0;       ///< numbers skipped and not received (yet)
  std::uint64_t gaps = 0;          ///< runs of consecutive missing numbers; a run whose numbers all arrived late no longer counts
  std::uint64_t duplicates = 0;    ///< numbers received again
  std::uint64_t out_of_order = 0;  ///< arrived after a higher number
  std::uint64_t restarts = 0;      ///< fell back to 1: the publisher restarted
  std::uint64_t unsequenced = 0;   ///< sequence 0 (not set)

  SequenceCounts& operator+=(const SequenceCounts& other);
  /// Nothing wrong at all (restarts and unsequenced messages included).
  bool clean() const;
};

/// Intervals between consecutive messages of a topic in the window, in seconds.
struct IntervalStats {
  double mean_s = 0;
  double min_s = 0;
  double max_s = 0;
  double stddev_s = 0;  ///< population standard deviation
};

/// One publisher as seen on one topic.
struct PublisherReport {
  std::string publisher_id;
  std::uint64_t messages = 0;
  std::uint64_t first_sequence = 0;  ///< of the current run (since the last restart)
  std::uint64_t last_sequence = 0;   ///< highest seen in the current run
  SequenceCounts sequence;
};

/// Everything measured on one topic.
struct TopicReport {
  std::string topic;
  std::uint64_t messages = 0;  ///< accepted (decoded) messages
  /// Rejected messages (DecodeFailure) attributed to this topic, and the last reason.
  std::uint64_t rejected = 0;
  DecodeErrorCounts rejected_by_error;
  std::string last_rejection;

  /// Messages in the sliding window (at most the window size).
  std::size_t window_messages = 0;
  /// (window_messages - 1) / (newest - oldest receive time); nullopt below 2 messages or
  /// when all arrived at the same instant.
  std::optional<double> rate_hz;
  std::optional<IntervalStats> interval;
  /// (messages - 1) / (last - first receive time) over the whole run.
  std::optional<double> mean_rate_hz;

  std::chrono::steady_clock::time_point first_receive{};  ///< valid when messages + rejected > 0
  std::chrono::steady_clock::time_point last_receive{};

  SequenceCounts sequence;                  ///< summed over publishers
  std::vector<PublisherReport> publishers;  ///< sorted by publisher_id
};

/// Collects TopicReports from a stream of headers (see the file comment for the rules).
class TopicStatistics {
 public:
  using Clock = std::chrono::steady_clock;

  static constexpr std::size_t kDefaultWindow = 100;
  /// Sequence numbers remembered per publisher and topic to tell late from duplicate.
  static constexpr std::uint64_t kSequenceHorizon = 4096;

  /// @param window  messages in the sliding window of the rate (>= 2). Throws
  ///                std::invalid_argument otherwise.
  explicit TopicStatistics(std::size_t window = kDefaultWindow);

  /// One accepted message: its topic, its header, when it arrived. Receive times of one
  /// topic must not decrease (std::invalid_argument otherwise): pass a steady clock.
  void feed(std::string_view topic, const msgs::Header& header, Clock::time_point receive_time);
  /// As above, with the envelope's topic and header.
  void feed(const Envelope& envelope, Clock::time_point receive_time);
  /// A rejected message, counted on failure.topic (made printable; "(no topic)" if empty).
  /// Not part of the rate or the sequence counts: its header cannot be trusted.
  void feed_rejected(const DecodeFailure& failure, Clock::time_point receive_time);

  /// All topics seen, sorted by topic.
  std::vector<TopicReport> report() const;
  /// One topic; nullopt if nothing arrived on it.
  std::optional<TopicReport> report(std::string_view topic) const;

  /// Accepted messages over all topics.
  std::uint64_t total_messages() const { return total_messages_; }
  /// Rejected messages over all topics.
  std::uint64_t total_rejected() const { return total_rejected_; }

 private:
  class SequenceTracker {
   public:
    void feed(std::uint64_t sequence);
    PublisherReport report(const std::string& publisher_id) const;

   private:
    std::uint64_t messages_ = 0;
    std::uint64_t first_ = 0;
    struct OpenGap {
      std::uint64_t remembered = 0;  // its numbers still in missing_
      bool closable = true;          // false once some of its numbers are beyond memory
    };
    void forget_missing(std::map<std::uint64_t, std::uint64_t>::iterator it);

    std::uint64_t highest_ = 0;  // 0: nothing sequenced seen yet
    std::map<std::uint64_t, std::uint64_t> missing_;  // number -> its gap; within kSequenceHorizon below highest_
    std::map<std::uint64_t, OpenGap> open_gaps_;      // by gap id
    std::uint64_t next_gap_id_ = 0;
    SequenceCounts counts_;
  };

  struct TopicState {
    std::uint64_t messages = 0;
    std::uint64_t rejected = 0;
    DecodeErrorCounts rejected_by_error;
    std::string last_rejection;
    std::deque<Clock::time_point> window;
    std::optional<Clock::time_point> first_accepted, last_accepted;
    std::optional<Clock::time_point> first_receive, last_receive;
    std::map<std::string, SequenceTracker, std::less<>> publishers;
  };

  TopicState& state_of(std::string_view topic, Clock::time_point receive_time);
  TopicReport report_of(const std::string& topic, const TopicState& state) const;

  std::size_t window_;
  std::map<std::string, TopicState, std::less<>> topics_;
  std::uint64_t total_messages_ = 0;
  std::uint64_t total_rejected_ = 0;
};

/// The header of any protocol message (every one carries it as field 1).
const msgs::Header& header_of(const AnyMessage& message);

/// Fixed-width text lines for the reports, as `stylecast topic hz` prints them.
/// "pose/S1  30.01 Hz  interval 33.3 ms (min 31.0, max 36.2, std 0.9)  msgs 120  missing 0 ..."
std::string format_rate_line(const TopicReport& report, std::size_t topic_width = 0);
/// The table of the final summary: header line, one line per topic, and for topics with
/// several publishers one indented line each. Ends with a newline.
std::string format_summary(const std::vector<TopicReport>& reports, double duration_s);

}  // namespace stylecast::transport
