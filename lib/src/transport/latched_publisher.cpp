#include "stylecast/transport/latched_publisher.hpp"

#include <stdexcept>

namespace stylecast::transport {

LatchedPublisher::LatchedPublisher(Publisher& publisher, std::chrono::milliseconds period)
    : publisher_(&publisher), period_(period) {
  if (period.count() <= 0) throw std::invalid_argument("LatchedPublisher: period must be > 0");
}

void LatchedPublisher::publish(std::string_view topic, const google::protobuf::Message& message, Clock::time_point now) {
  publisher_->publish(topic, message);  // checks topic, type and size, and throws before we keep anything
  auto it = latched_.find(topic);
  if (it == latched_.end()) it = latched_.emplace(std::string(topic), Latched{}).first;
  it->second.frames = encode(topic, message);
  it->second.last_sent = now;
}

void LatchedPublisher::forget(std::string_view topic) {
  if (auto it = latched_.find(topic); it != latched_.end()) latched_.erase(it);
}

std::size_t LatchedPublisher::poll(Clock::time_point now) {
  std::size_t sent = 0;
  for (auto& [topic, latched] : latched_) {
    if (now - latched.last_sent < period_) continue;
    publisher_->publish_raw(latched.frames);
    latched.last_sent = now;
    ++sent;
  }
  return sent;
}

LatchedPublisher::Clock::time_point LatchedPublisher::next_due() const {
  Clock::time_point due = Clock::time_point::max();
  for (const auto& entry : latched_) due = std::min(due, entry.second.last_sent + period_);
  return due;
}

}  // namespace stylecast::transport
