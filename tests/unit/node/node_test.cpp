// A Node inside the test's own process: no child processes, the sockets on loopback ports.
#include "node.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <thread>
#include <variant>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/model/spread_calibration.hpp"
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

/// A node in this process, fed a person gliding forward in the rest pose, and its output.
struct NodeUnderTest {
  transport::Context context;
  transport::Publisher source{context, "source"};
  transport::Subscriber out{context};
  std::unique_ptr<Node> node;
  std::unique_ptr<RunningNode> running;

  explicit NodeUnderTest(NodeConfig cfg) {
    cfg.sub = {source.bind("tcp://127.0.0.1:*")};
    cfg.pub = "tcp://127.0.0.1:*";
    cfg.quiet = true;
    cfg.status_period_s = 0.2;
    node = std::make_unique<Node>(cfg);
    out.connect(node->endpoint());
    out.subscribe_prefix("prediction/");
    out.subscribe_prefix("status/");
    running = std::make_unique<RunningNode>(*node);
  }

  /// The skeleton latched (a late connection still gets it), then frames until a window for
  /// the subject comes back (20 s at most).
  std::optional<msgs::PredictedWindow> first_window(const kinematics::Skeleton& skeleton, double frame_time_s) {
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
        if (!received->has_value()) {
          ADD_FAILURE() << received->error().message;
          return std::nullopt;
        }
        if (const auto* w = std::get_if<msgs::PredictedWindow>(&(*received)->message)) window = *w;
      }
    }
    return window;
  }
};

TEST(Node, RunsInsideAProcessAndPredictsForASubjectUntilStopped) {
  const auto model = model::MotionModel::load(default_model_dir());
  NodeConfig cfg;
  cfg.model = default_model_dir();
  NodeUnderTest sut(cfg);
  ASSERT_EQ(sut.node->endpoint().rfind("tcp://127.0.0.1:", 0), 0u) << sut.node->endpoint();
  const auto window = sut.first_window(model.info().skeleton, model.info().frame_time_s);
  ASSERT_TRUE(window.has_value()) << "no prediction/alice within 20 s";
  EXPECT_EQ(window->header().subject_id(), "alice");
  EXPECT_GT(window->frames().frame_count(), 0u);
  EXPECT_EQ(window->joint_spread_size(), 0) << "no spread unless asked";

  // Stopping returns from run() and publishes a last status that counts the windows.
  sut.running->stop();
  std::optional<msgs::NodeStatus> last;
  while (auto received = sut.out.receive(300ms))
    if (received->has_value())
      if (const auto* st = std::get_if<msgs::NodeStatus>(&(*received)->message)) last = *st;
  ASSERT_TRUE(last.has_value());
  ASSERT_EQ(last->subjects_size(), 1);
  EXPECT_EQ(last->subjects(0).subject_id(), "alice");
  EXPECT_GE(last->subjects(0).windows_out(), 1u);
}

TEST(Node, WithSpreadEveryWindowCarriesASigmaPerJointAndFrame) {
  const auto dir = std::filesystem::path(default_model_dir());
  if (!std::filesystem::exists(dir / model::kSpreadFile)) GTEST_SKIP() << dir / model::kSpreadFile << " not found";
  const auto model = model::MotionModel::load(dir);
  NodeConfig cfg;
  cfg.model = dir.string();
  cfg.spread = true;
  NodeUnderTest sut(cfg);
  const auto window = sut.first_window(model.info().skeleton, model.info().frame_time_s);
  ASSERT_TRUE(window.has_value()) << "no prediction/alice within 20 s";
  const int J = model.info().skeleton.joint_count();
  const int frames = static_cast<int>(window->frames().frame_count());
  ASSERT_EQ(window->joint_spread_size(), J * frames);
  const int root = model.info().skeleton.translation_joint;
  for (int f = 0; f < frames; ++f) EXPECT_GT(window->joint_spread(f * J + root), 0.0) << "frame " << f;
  // Further ahead, less certain: the last frame's spread of the root beyond the first's.
  EXPECT_GT(window->joint_spread((frames - 1) * J + root), window->joint_spread(root));
}

TEST(Node, SpreadWithoutACalibrationIsRefusedNamingTheFileAndTheCommand) {
  test::TempDir dir("stylecast-node-spread-");
  const auto from = std::filesystem::path(default_model_dir());
  for (const char* f : {"model.json", "weights.bin"}) std::filesystem::copy_file(from / f, dir / f);
  NodeConfig cfg;
  cfg.model = dir.path().string();
  cfg.spread = true;
  cfg.quiet = true;
  cfg.sub = {"tcp://127.0.0.1:1"};
  cfg.pub = "tcp://127.0.0.1:*";
  try {
    Node node(cfg);
    ADD_FAILURE() << "the node started without spread.json";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("spread.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("stylecast eval spread"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stylecast::node
