#pragma once
// Slow-joiner support for state-like topics (skeleton/<subject>, style/<subject>).
//
// A SUB socket misses everything published before its subscription reached the publisher,
// and ZeroMQ has no "last value" cache. LatchedPublisher keeps the last message of each
// topic and re-sends it every `period` when polled, so a subscriber that joins late has it
// within period + connection time (well under 1 s with the default).
//
// Re-sends are byte-identical: the same header.sequence and publish_time. A receiver thus
// tells a repeat (same sequence, ignore) from an update (new sequence).
#include <chrono>
#include <cstddef>
#include <map>
#include <string>
#include <string_view>

#include "stylecast/transport/socket.hpp"

namespace stylecast::transport {

class LatchedPublisher {
 public:
  using Clock = std::chrono::steady_clock;

  /// @param publisher  sends the messages; must outlive this object. Non-latched topics
  ///                   may share it.
  /// @param period     re-send interval per topic (> 0).
  explicit LatchedPublisher(Publisher& publisher, std::chrono::milliseconds period = std::chrono::milliseconds(250));

  /// Sends the message now and keeps it as the topic's state (replacing the previous one).
  /// Checks and throws as Publisher::publish. Stamp the header first (Publisher::stamp).
  void publish(std::string_view topic, const google::protobuf::Message& message, Clock::time_point now = Clock::now());

  /// Stops re-sending a topic (e.g. the subject left). No-op for an unknown topic.
  void forget(std::string_view topic);

  /// Re-sends every kept message last sent at least `period` before `now`; returns how
  /// many were sent. Call it from the publisher's loop at least every period.
  std::size_t poll(Clock::time_point now = Clock::now());

  /// When poll() will next have something to send (Clock::time_point::max() when nothing
  /// is kept): for a loop that sleeps until then.
  Clock::time_point next_due() const;

  /// Number of topics kept.
  std::size_t size() const { return latched_.size(); }

 private:
  struct Latched {
    Multipart frames;
    Clock::time_point last_sent;
  };

  Publisher* publisher_;
  std::chrono::milliseconds period_;
  std::map<std::string, Latched, std::less<>> latched_;
};

}  // namespace stylecast::transport
