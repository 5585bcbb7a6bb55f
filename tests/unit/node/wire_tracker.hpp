#pragma once
// SubjectTracker fed and read through the node's wire edge (node/wire.hpp), as the node's
// receive loop does: the tests speak messages, the tracker its own inputs.
#include <string>
#include <vector>

#include "stylecast/runtime/subject_tracker.hpp"
#include "stylecast/transport/convert.hpp"
#include "wire.hpp"

namespace stylecast::test {

/// A window as the node publishes it.
struct PublishedWindow {
  std::string subject;
  msgs::PredictedWindow window;
};

class WireTracker : public runtime::SubjectTracker {
 public:
  using runtime::SubjectTracker::SubjectTracker;
  using Clock = runtime::Clock;

  void on_skeleton(const msgs::Skeleton& msg, Clock::time_point now) {
    runtime::SubjectTracker::on_skeleton(node::wire::skeleton_input(msg), now);
  }
  void on_pose(const msgs::PoseFrame& msg, Clock::time_point now) {
    runtime::SubjectTracker::on_pose(node::wire::pose_input(msg), now);
  }
  void on_style(const msgs::StyleDemo& msg, Clock::time_point now) {
    runtime::SubjectTracker::on_style(node::wire::style_input(msg), now);
  }
  void on_peer_status(const msgs::NodeStatus& msg, Clock::time_point now) {
    runtime::SubjectTracker::on_peer_status(node::wire::peer_status(msg), now);
  }
  void on_decode_failure(const transport::DecodeFailure& failure, Clock::time_point now) {
    node::wire::feed(*this, failure, now);
  }
  std::vector<PublishedWindow> compute_due() {
    std::vector<PublishedWindow> out;
    for (const auto& w : runtime::SubjectTracker::compute_due()) out.push_back({w.subject, node::wire::window(w)});
    return out;
  }
  msgs::NodeStatus status(Clock::time_point now) const { return node::wire::status(*this, now); }
};

}  // namespace stylecast::test
