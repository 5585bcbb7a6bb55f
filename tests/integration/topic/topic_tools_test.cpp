// `stylecast topic hz|echo|list` as a user runs them: build/bin/stylecast in a child process
// against a publisher this test runs in-process on tcp://127.0.0.1:* (bound, endpoint read
// back). Children are killed by ChildProcess's destructor whatever happens; every wait has a
// deadline and polls for what it waits for.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
namespace tr = stylecast::transport;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::json;
using std::chrono::milliseconds;
using std::chrono::seconds;

constexpr auto kFramePeriod = std::chrono::nanoseconds(1'000'000'000 / 30);
// Generous: the stylecast binary loads libtorch, and the machine may be busy.
constexpr auto kChildDeadline = seconds(30);

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream out;
  out << in.rdbuf();
  return out.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) out.push_back(line);
  return out;
}

// Parses every line as JSON; fails the test (and returns what parsed) on a line that is not.
std::vector<Json> json_lines(const std::string& text) {
  std::vector<Json> out;
  for (const std::string& line : lines_of(text)) {
    try {
      out.push_back(Json::parse(line));
    } catch (const Json::exception& e) {
      ADD_FAILURE() << "not JSON: " << line.substr(0, 200) << " (" << e.what() << ")";
    }
  }
  return out;
}

// Absolute deadlines every 1/30 s: the average rate is exact whatever the scheduling jitter.
class Pacer {
 public:
  explicit Pacer(Clock::duration period) : period_(period), next_(Clock::now()) {}
  void wait() {
    next_ += period_;
    std::this_thread::sleep_until(next_);
  }

 private:
  Clock::duration period_;
  Clock::time_point next_;
};

class TopicToolsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("stylecast-topic-" + std::string(info->name()) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    publisher_ = std::make_unique<tr::Publisher>(context_, "test-pub");
    endpoint_ = publisher_->bind("tcp://127.0.0.1:*");
  }

  void TearDown() override {
    if (HasFailure()) {
      std::cerr << "child stdout:\n" << read_file(dir_ / "stdout").substr(0, 4000) << "\nchild stderr:\n"
                << read_file(dir_ / "stderr").substr(0, 4000) << "\n";
    }
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }

  std::unique_ptr<test::ChildProcess> start(std::vector<std::string> args) {
    args.insert(args.begin(), std::string(STYLECAST_BIN_DIR) + "/stylecast");
    return std::make_unique<test::ChildProcess>(args, dir_ / "stdout", dir_ / "stderr");
  }
  std::string child_stdout() const { return read_file(dir_ / "stdout"); }
  std::string child_stderr() const { return read_file(dir_ / "stderr"); }

  // A valid PoseFrame of a 2-joint skeleton on pose/<subject>, stamped by the publisher, with
  // `sequence` instead of the publisher's own count when given.
  void publish_pose(const std::string& subject, std::optional<std::uint64_t> sequence = std::nullopt) {
    const tr::PoseLayout layout{0x5eed5eed5eed5eedULL, 2};
    msgs::PoseFrame frame = tr::pose_to_msg(layout, Eigen::VectorXd::Zero(3 + 3 * 2), frame_index_++);
    const std::string topic = tr::pose_topic(subject);
    msgs::Header& header = *frame.mutable_header();
    header.set_subject_id(subject);
    *header.mutable_capture_time() = tr::now_timestamp();
    publisher_->stamp(topic, header);
    if (sequence) header.set_sequence(*sequence);
    publisher_->publish(topic, frame);
  }

  // Publishes at 30 Hz, calling `each_frame` (which may publish something else too) before
  // every frame, until `child` exits. Returns its exit code, or fails on the deadline.
  std::optional<int> publish_until_exit(test::ChildProcess& child, const std::function<void(int)>& each_frame) {
    Pacer pacer(kFramePeriod);
    const Clock::time_point deadline = Clock::now() + kChildDeadline;
    for (int i = 0; Clock::now() < deadline; ++i) {
      if (std::optional<int> code = child.wait_for_exit(milliseconds(0))) return code;
      each_frame(i);
      pacer.wait();
    }
    ADD_FAILURE() << "the child did not exit within " << kChildDeadline.count() << " s";
    return std::nullopt;
  }

  // The last JSON line of stdout with "record": "summary".
  std::optional<Json> hz_summary() {
    std::optional<Json> out;
    for (Json& j : json_lines(child_stdout()))
      if (j.value("record", "") == "summary") out = std::move(j);
    return out;
  }

  // The newest "rate" record of hz's stdout for `topic`, if any.
  std::optional<Json> latest_rate(const std::string& topic) {
    std::optional<Json> out;
    for (const std::string& line : lines_of(child_stdout())) {
      const Json j = Json::parse(line, nullptr, false);  // the last line may be half-written
      if (!j.is_discarded() && j.value("record", "") == "rate" && j.value("topic", "") == topic) out = j;
    }
    return out;
  }

  tr::Context context_;
  std::unique_ptr<tr::Publisher> publisher_;
  std::string endpoint_;
  fs::path dir_;
  std::uint64_t frame_index_ = 0;
};

// ---------------------------------------------------------------------------------------
// hz

TEST_F(TopicToolsTest, HzMeasuresThirtyHertzAndNoGaps) {
  auto child = start({"topic", "hz", endpoint_, "pose/walker", "--duration", "2", "--json", "-q"});
  const std::optional<int> code = publish_until_exit(*child, [&](int) { publish_pose("walker"); });
  ASSERT_EQ(code, 0);

  const std::optional<Json> summary = hz_summary();
  ASSERT_TRUE(summary) << "no summary record";
  ASSERT_EQ((*summary)["topics"].size(), 1u);
  const Json& topic = (*summary)["topics"][0];
  EXPECT_EQ(topic["topic"], "pose/walker");
  EXPECT_GE(topic["messages"].get<int>(), 45);  // 2 s at 30 Hz, less the subscription's start
  EXPECT_NEAR(topic["mean_rate_hz"].get<double>(), 30.0, 3.0);
  EXPECT_EQ(topic["missing"], 0);
  EXPECT_EQ(topic["gaps"], 0);
  EXPECT_EQ(topic["duplicates"], 0);
  EXPECT_EQ(topic["out_of_order"], 0);
  EXPECT_EQ(topic["rejected"], 0);
  ASSERT_EQ(topic["publishers"].size(), 1u);
  EXPECT_EQ(topic["publishers"][0]["publisher_id"], "test-pub");

  // The per-second lines came too, with the window's rate.
  const std::optional<Json> rate = latest_rate("pose/walker");
  ASSERT_TRUE(rate) << "no per-second rate record";
  EXPECT_NEAR((*rate)["rate_hz"].get<double>(), 30.0, 3.0) << rate->dump();
  EXPECT_LT((*rate)["interval_s"]["min"].get<double>(), (*rate)["interval_s"]["max"].get<double>() + 1e-12);
}

TEST_F(TopicToolsTest, HzCountsSkippedDuplicatedAndReorderedSequenceNumbersUntilCtrlC) {
  auto child = start({"topic", "hz", endpoint_, "pose/", "--json", "-q"});
  // 1. In order until hz has reported the topic: from then on it receives everything.
  std::uint64_t sequence = 0;
  enum class Phase { kJoin, kPattern, kDrain, kInterrupted } phase = Phase::kJoin;
  // 2. Relative to the last in-order number: 3, 5 and 6 skipped, 8 after 9, 9 twice.
  const std::vector<std::uint64_t> pattern = {1, 2, 4, 7, 9, 8, 9, 10, 11};
  std::size_t next_in_pattern = 0;
  std::uint64_t base = 0;
  const std::optional<int> code = publish_until_exit(*child, [&](int i) {
    switch (phase) {
      case Phase::kJoin:
        publish_pose("walker", ++sequence);
        if (i % 5 == 0 && latest_rate("pose/walker")) {
          phase = Phase::kPattern;
          base = sequence;
        }
        break;
      case Phase::kPattern:
        publish_pose("walker", base + pattern[next_in_pattern]);
        if (++next_in_pattern == pattern.size()) {
          phase = Phase::kDrain;
          sequence = base + pattern.back();
        }
        break;
      case Phase::kDrain:  // 3. In order until hz has seen the end of the pattern, then Ctrl-C.
        publish_pose("walker", ++sequence);
        if (i % 5 == 0) {
          const std::optional<Json> rate = latest_rate("pose/walker");
          if (rate && (*rate)["publishers"][0]["last_sequence"].get<std::uint64_t>() > base + pattern.back()) {
            child->send_signal(SIGINT);
            phase = Phase::kInterrupted;
          }
        }
        break;
      case Phase::kInterrupted:
        publish_pose("walker", ++sequence);
        break;
    }
  });
  ASSERT_EQ(code, 0) << "SIGINT must end hz cleanly";
  ASSERT_EQ(phase, Phase::kInterrupted);

  const std::optional<Json> summary = hz_summary();
  ASSERT_TRUE(summary) << "no summary record after Ctrl-C";
  const Json& topic = (*summary)["topics"][0];
  EXPECT_EQ(topic["topic"], "pose/walker");
  EXPECT_EQ(topic["missing"], 3) << topic.dump();
  EXPECT_EQ(topic["gaps"], 2) << topic.dump();  // 3 and 5-6; 8 came late: reordering, not a gap
  EXPECT_EQ(topic["out_of_order"], 1) << topic.dump();
  EXPECT_EQ(topic["duplicates"], 1) << topic.dump();
  EXPECT_EQ(topic["restarts"], 0) << topic.dump();
  EXPECT_EQ((*summary)["missing"], 3);
}

TEST_F(TopicToolsTest, HzPrintsRateLinesAndASummaryTable) {
  auto child = start({"topic", "hz", endpoint_, "--duration", "2"});
  const std::optional<int> code = publish_until_exit(*child, [&](int) { publish_pose("walker"); });
  ASSERT_EQ(code, 0);
  const std::string out = child_stdout();
  EXPECT_NE(out.find("pose/walker"), std::string::npos) << out;
  EXPECT_NE(out.find(" Hz  interval "), std::string::npos) << out;
  EXPECT_NE(out.find("missing 0 (0 gaps)  dup 0  reorder 0"), std::string::npos) << out;
  EXPECT_NE(out.find("MEAN_HZ"), std::string::npos) << out;
  EXPECT_NE(out.find("messages on 1 topic in "), std::string::npos) << out;
}

// ---------------------------------------------------------------------------------------
// echo

TEST_F(TopicToolsTest, EchoJsonPrintsOneParsableObjectPerMessageAndReportsRejects) {
  auto child = start({"topic", "echo", endpoint_, "pose/walker", "--json", "--count", "10", "--duration", "20", "-q"});
  const std::optional<int> code = publish_until_exit(*child, [&](int i) {
    if (i % 5 == 4)  // a truncated payload: length 5 announced, 2 bytes sent
      publisher_->publish_raw({"pose/walker", "stylecast.msgs.PoseFrame", std::string("\x0a\x05" "ab", 4)});
    else
      publish_pose("walker");
    publish_pose("runner");  // not subscribed: must not appear
  });
  ASSERT_EQ(code, 0);

  const std::vector<Json> lines = json_lines(child_stdout());
  ASSERT_EQ(lines.size(), 10u) << child_stdout();
  int rejected = 0;
  std::optional<std::uint64_t> previous_sequence;
  for (const Json& j : lines) {
    EXPECT_EQ(j["topic"], "pose/walker") << j.dump();
    EXPECT_EQ(j["type"], "stylecast.msgs.PoseFrame") << j.dump();
    EXPECT_TRUE(j["receive_time"].is_string()) << j.dump();
    if (j.contains("error")) {
      ++rejected;
      EXPECT_EQ(j["error"], "unparsable") << j.dump();
      EXPECT_FALSE(j["reason"].get<std::string>().empty());
      continue;
    }
    const Json& m = j["message"];
    EXPECT_EQ(m["header"]["publisher_id"], "test-pub") << j.dump();
    EXPECT_EQ(m["header"]["subject_id"], "walker");
    EXPECT_TRUE(m["header"]["capture_time"].is_string());
    EXPECT_EQ(m["joint_count"], 2);
    EXPECT_EQ(m["rotations_wxyz"].size(), 8u);
    EXPECT_TRUE(m["root_position"].is_object());
    // Protobuf's JSON mapping writes 64-bit integers as strings.
    const std::uint64_t sequence = std::stoull(m["header"]["sequence"].get<std::string>());
    if (previous_sequence) {
      EXPECT_EQ(sequence, *previous_sequence + 1) << "consecutive frames, none lost";
    }
    previous_sequence = sequence;
    EXPECT_FALSE(m["frame_index"].get<std::string>().empty());
  }
  EXPECT_EQ(rejected, 2) << "every 5th message of 10 consecutive ones is undecodable";
}

TEST_F(TopicToolsTest, EchoPrintsASummaryBlockPerMessageUntilCtrlC) {
  auto child = start({"topic", "echo", endpoint_, "pose/walk*"});
  bool interrupted = false;
  const std::optional<int> code = publish_until_exit(*child, [&](int i) {
    publish_pose("walker");
    if (!interrupted && i % 5 == 0 && child_stdout().find("rotations_wxyz") != std::string::npos) {
      child->send_signal(SIGINT);
      interrupted = true;
    }
  });
  ASSERT_EQ(code, 0);
  ASSERT_TRUE(interrupted);
  const std::string out = child_stdout();
  EXPECT_NE(out.find("pose/walker  PoseFrame  seq "), std::string::npos) << out;
  EXPECT_NE(out.find("from test-pub  subject walker"), std::string::npos) << out;
  EXPECT_NE(out.find("skeleton 0x5eed5eed5eed5eed  2 joints"), std::string::npos) << out;
  EXPECT_NE(out.find("(8 values)"), std::string::npos) << out;
  EXPECT_NE(child_stderr().find("stylecast topic echo: "), std::string::npos) << child_stderr();
}

// ---------------------------------------------------------------------------------------
// list

TEST_F(TopicToolsTest, ListShowsEachTopicWithTypeCountAndPublisher) {
  auto child = start({"topic", "list", endpoint_, "--duration", "1.5", "--json", "-q"});
  const std::optional<int> code = publish_until_exit(*child, [&](int) {
    publish_pose("walker");
    publish_pose("runner");
  });
  ASSERT_EQ(code, 0);
  const std::vector<Json> lines = json_lines(child_stdout());
  ASSERT_EQ(lines.size(), 1u);
  const Json& topics = lines[0]["topics"];
  ASSERT_EQ(topics.size(), 2u) << lines[0].dump();
  EXPECT_EQ(topics[0]["topic"], "pose/runner");
  EXPECT_EQ(topics[1]["topic"], "pose/walker");
  for (const Json& t : topics) {
    EXPECT_EQ(t["types"], Json::array({"stylecast.msgs.PoseFrame"}));
    EXPECT_GT(t["messages"].get<int>(), 10);
    EXPECT_EQ(t["publishers"][0]["publisher_id"], "test-pub");
  }
}

// ---------------------------------------------------------------------------------------
// Errors

TEST_F(TopicToolsTest, BadEndpointsExitOneAndBadTopicsTwoWithAMessage) {
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"topic", "hz", "localhost:5555"}, 1, "endpoint 'localhost:5555': expected tcp://HOST:PORT or ipc://PATH"},
      {{"topic", "echo", "tcp://127.0.0.1:*"}, 1, "a wildcard is for binding"},
      {{"topic", "list", "tcp://no-such-host.invalid:5555"}, 1, "cannot resolve host 'no-such-host.invalid'"},
      {{"topic", "hz", "inproc://x"}, 1, "inproc:// only reaches sockets inside one process"},
      {{"topic", "echo", endpoint_, "pose"}, 2, "topic 'pose': give KIND/NAME"},
      {{"topic", "echo", endpoint_, "posture/"}, 2, "unknown kind 'posture'"},
  };
  for (const Case& c : cases) {
    auto child = start(c.args);
    const std::optional<int> code = child->wait_for_exit(kChildDeadline);
    EXPECT_EQ(code, c.code) << c.args[2];
    EXPECT_NE(child_stderr().find(c.message), std::string::npos) << child_stderr();
  }
}

// ---------------------------------------------------------------------------------------
// The simulator, replaying a 30 fps take: the "done when".

#ifdef STYLECAST_HAVE_SIM
TEST_F(TopicToolsTest, SimReplayIsObservedAtThirtyHertzWithoutSequenceGaps) {
  const fs::path take = fs::path(STYLECAST_DATA_DIR) / "bandai2" / "dataset-2_walk_normal_001.bvh";
  if (!fs::exists(take)) GTEST_SKIP() << "motion data not found at " << take;
  const fs::path endpoint_file = dir_ / "sim-endpoint";
  test::ChildProcess sim({std::string(STYLECAST_BIN_DIR) + "/stylecast-sim", "--bvh", take.string(), "--subject",
                          "walker", "--pub", "tcp://127.0.0.1:*", "--endpoint-file", endpoint_file.string(), "--loop",
                          "--duration", "25", "-q"},
                         dir_ / "sim-stdout", dir_ / "sim-stderr");
  const Clock::time_point deadline = Clock::now() + kChildDeadline;
  while (!fs::exists(endpoint_file) && Clock::now() < deadline) {
    ASSERT_FALSE(sim.wait_for_exit(milliseconds(20))) << read_file(dir_ / "sim-stderr");
  }
  ASSERT_TRUE(fs::exists(endpoint_file)) << "the simulator did not write its endpoint";
  std::string sim_endpoint = read_file(endpoint_file);
  while (!sim_endpoint.empty() && std::isspace(static_cast<unsigned char>(sim_endpoint.back()))) sim_endpoint.pop_back();

  auto hz = start({"topic", "hz", sim_endpoint, "pose/", "--duration", "5", "--json", "-q"});
  ASSERT_EQ(hz->wait_for_exit(kChildDeadline), 0);
  const std::optional<Json> summary = hz_summary();
  ASSERT_TRUE(summary);
  ASSERT_EQ((*summary)["topics"].size(), 1u) << summary->dump();
  const Json& topic = (*summary)["topics"][0];
  std::cout << "stylecast-sim pose/walker observed by topic hz: " << topic.dump() << "\n";
  EXPECT_EQ(topic["topic"], "pose/walker");
  EXPECT_NEAR(topic["mean_rate_hz"].get<double>(), 30.0, 1.5);
  EXPECT_GE(topic["messages"].get<int>(), 140);
  EXPECT_EQ(topic["missing"], 0);
  EXPECT_EQ(topic["duplicates"], 0);
  EXPECT_EQ(topic["out_of_order"], 0);
  EXPECT_EQ(topic["rejected"], 0);
}
#endif

}  // namespace
}  // namespace stylecast
