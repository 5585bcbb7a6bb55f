// A Node inside the test's own process: no child processes, the sockets on loopback ports.
#include "node.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <variant>

#include "stylecast/model/motion_model.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/latched_publisher.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::node {
namespace {

using namespace std::chrono_literals;

/// Runs Node::run on a thread of its own; stops and joins it when destroyed.
class RunningNode {
 public:
  explicit RunningNode(Node& node) : thread_([this, &node] { node.run(stop_); }) {}
  ~RunningNode() { stop(); }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

TEST(Node, RunsInsideAProcessAndPredictsForASubjectUntilStopped) {
  const auto model = model::MotionModel::load(default_model_dir());
  const kinematics::Skeleton& skeleton = model.info().skeleton;
  const double frame_time_s = model.info().frame_time_s;

  transport::Context context;
  transport::Publisher source(context, "source");
  NodeConfig cfg;
  cfg.model = default_model_dir();
  cfg.sub = {source.bind("tcp://127.0.0.1:*")};
  cfg.pub = "tcp://127.0.0.1:*";
  cfg.quiet = true;
  cfg.status_period_s = 0.2;
  Node node(cfg);
  ASSERT_EQ(node.endpoint().rfind("tcp://127.0.0.1:", 0), 0u) << node.endpoint();

  transport::Subscriber out(context);
  out.connect(node.endpoint());
  out.subscribe_prefix("prediction/");
  out.subscribe_prefix("status/");
  RunningNode running(node);

  // The skeleton latched (a late connection still gets it), then frames of a person gliding
  // forward in the rest pose, until a window for the subject comes back.
  transport::LatchedPublisher latched(source);
  msgs::Skeleton skeleton_msg = transport::skeleton_to_msg(skeleton, frame_time_s);
  skeleton_msg.mutable_header()->set_subject_id("alice");
  source.stamp(transport::skeleton_topic("alice"), *skeleton_msg.mutable_header());
  latched.publish(transport::skeleton_topic("alice"), skeleton_msg);
  const auto layout = transport::PoseLayout::of(skeleton);
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(kinematics::pose_dim(skeleton.joint_count()));

  std::optional<msgs::PredictedWindow> window;
  const auto deadline = std::chrono::steady_clock::now() + 20s;
  for (std::uint64_t frame = 0; !window && std::chrono::steady_clock::now() < deadline; ++frame) {
    latched.poll();
    pose(0) = 2.0 * static_cast<double>(frame);
    msgs::PoseFrame msg = transport::pose_to_msg(layout, pose, frame);
    msg.mutable_header()->set_subject_id("alice");
    *msg.mutable_header()->mutable_capture_time() = transport::now_timestamp();
    source.stamp(transport::pose_topic("alice"), *msg.mutable_header());
    source.publish(transport::pose_topic("alice"), msg);
    while (auto received = out.receive(5ms)) {
      ASSERT_TRUE(received->has_value()) << received->error().message;
      if (const auto* w = std::get_if<msgs::PredictedWindow>(&(*received)->message)) window = *w;
    }
  }
  ASSERT_TRUE(window.has_value()) << "no prediction/alice within 20 s";
  EXPECT_EQ(window->header().subject_id(), "alice");
  EXPECT_GT(window->frames().frame_count(), 0u);

  // Stopping returns from run() and publishes a last status that counts the windows.
  running.stop();
  std::optional<msgs::NodeStatus> last;
  while (auto received = out.receive(300ms))
    if (received->has_value())
      if (const auto* st = std::get_if<msgs::NodeStatus>(&(*received)->message)) last = *st;
  ASSERT_TRUE(last.has_value());
  ASSERT_EQ(last->subjects_size(), 1);
  EXPECT_EQ(last->subjects(0).subject_id(), "alice");
  EXPECT_GE(last->subjects(0).windows_out(), 1u);
}

}  // namespace
}  // namespace stylecast::node
