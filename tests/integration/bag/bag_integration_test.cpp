// stylecast bag record|info|play against live processes:
//   1. A simulator and a node are recorded; npm's @mcap/core (tests/judges/mcap_read.mjs, an
//      outside reader) finds in the file, through its indexes and front to back with the
//      CRCs checked, exactly the messages our reader finds; `bag play` sends the payloads byte
//      for byte; a second node fed by `bag play` gives the windows the live node gave.
//   2. A recorder killed with SIGKILL loses at most its last chunk; `bag info` says the file was
//      not closed, and `bag play` plays everything before the damage.
// Child processes are ChildProcess (killed and reaped by the destructor); free ports; deadlines.
#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <thread>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "free_port.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"
#include "stylecast/bag/bag.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "test_processes.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
namespace tr = stylecast::transport;
using namespace std::chrono_literals;
using namespace test;
using Json = nlohmann::json;

const fs::path kH36mWalking = kData / "h36m" / "S5" / "walking_1.txt";
const fs::path kH36mModel = kModels / "h36m";
const fs::path kJudges = fs::path(STYLECAST_SOURCE_DIR) / "tests" / "judges";

#define SKIP_UNLESS_EXISTS(path)                                          \
  do {                                                                    \
    if (!fs::exists(path)) GTEST_SKIP() << "absent: " << (path).string(); \
  } while (0)

/// The processes of one test; the nodes predict with the H3.6M model, a window every frame.
struct Procs : TestProcesses {
  Procs() : TestProcesses("stylecast_bag_") {}
  std::pair<int, std::string> run(const std::string& name, std::vector<std::string> args) {
    return run_stylecast(name, std::move(args));
  }
  ChildProcess& node(const std::string& name, const std::string& sub) {
    return start_node(name, sub, kH36mModel, {"--stride", "1", "--status-period", "1"});
  }
};

/// Last observed frame -> the window's values, of every window on prediction/ topics.
using Windows = std::map<std::uint64_t, msgs::PredictedWindow>;

void add_window(Windows& out, const tr::Multipart& frames) {
  auto w = tr::decode_as<msgs::PredictedWindow>(frames);
  ASSERT_TRUE(w) << w.error().message;
  out[w->first_frame_index() - 1] = *w;
}

/// The windows two nodes both computed once each had the same 100 frames behind it: equal.
void expect_same_windows(const Windows& live, const Windows& replayed) {
  ASSERT_FALSE(live.empty());
  ASSERT_FALSE(replayed.empty());
  const std::uint64_t from = std::max(live.begin()->first, replayed.begin()->first) + 100;
  int compared = 0;
  for (const auto& [last, w] : replayed) {
    if (last < from || live.count(last) == 0) continue;
    const msgs::PoseClip& a = live.at(last).frames();
    const msgs::PoseClip& b = w.frames();
    ASSERT_EQ(a.root_positions_size(), b.root_positions_size());
    ASSERT_EQ(a.rotations_wxyz_size(), b.rotations_wxyz_size());
    for (int i = 0; i < a.root_positions_size(); ++i) ASSERT_NEAR(a.root_positions(i), b.root_positions(i), 1e-4) << last;
    for (int i = 0; i < a.rotations_wxyz_size(); ++i) ASSERT_NEAR(a.rotations_wxyz(i), b.rotations_wxyz(i), 1e-5) << last;
    ++compared;
  }
  EXPECT_GE(compared, 50) << "windows compared (from frame " << from << ")";
}

TEST(BagIntegration, ARecordingReadsInMcapCoreAndPlaysIntoANodeAsItWasLive) {
  SKIP_UNLESS_EXISTS(kH36mWalking);
  SKIP_UNLESS_EXISTS(kH36mModel / "weights.bin");
  SKIP_UNLESS_EXISTS(kJudges / "node_modules" / "@mcap" / "core");
  Procs procs;
  const fs::path bag = procs.dir / "live.mcap";
  procs.start("sim", {(kBin / "stylecast-sim").string(), "--h36m", kH36mWalking.string(), "--loop", "--pub",
                      "tcp://127.0.0.1:*", "--endpoint-file", (procs.dir / "sim.ep").string(), "-q"});
  const std::string sim = procs.endpoint("sim");
  ASSERT_FALSE(sim.empty()) << procs.log("sim");
  procs.node("node", sim);
  const std::string node = procs.endpoint("node");
  ASSERT_FALSE(node.empty()) << procs.log("node");
  const auto [record_code, record_out] =
      procs.run("record", {"bag", "record", "--sub", sim, node, "--out", bag.string(), "--duration", "10"});
  ASSERT_EQ(record_code, 0) << procs.log("record");

  // bag info, and what our reader finds.
  const auto [info_code, info_out] = procs.run("info", {"bag", "info", bag.string(), "--json"});
  ASSERT_EQ(info_code, 0) << procs.log("info");
  const Json info = Json::parse(info_out);
  EXPECT_TRUE(info["closed"].get<bool>());
  std::vector<bag::BagMessage> ours;
  {
    bag::BagReader reader(bag);
    while (auto m = reader.next()) ours.push_back(std::move(*m));
  }
  ASSERT_EQ(info["messages"].get<std::size_t>(), ours.size());
  std::map<std::string, std::uint64_t> per_topic;
  for (const auto& m : ours) ++per_topic[m.topic];
  ASSERT_EQ(per_topic.count("pose/walking_1"), 1u) << info_out;
  for (const Json& t : info["topics"]) {
    EXPECT_EQ(t["messages"].get<std::uint64_t>(), per_topic[t["topic"].get<std::string>()]);
    if (t["topic"] == "pose/walking_1") {
      EXPECT_NEAR(t["rate_hz"].get<double>(), 25.0, 1.0);
    }
  }

  // The outside reader: the same messages, in the same order, through the indexes; and the
  // stream reader, every CRC checked, reaches the end.
  const auto [judge_code, judge_out] = [&] {
    ChildProcess& p = procs.start("judge", {"/usr/bin/env", "node", (kJudges / "mcap_read.mjs").string(), bag.string()});
    const auto code = p.wait_for_exit(60s);
    return std::pair<int, std::string>{code.value_or(-1), read_text(procs.dir / "judge.out")};
  }();
  ASSERT_EQ(judge_code, 0) << procs.log("judge");
  const Json judge = Json::parse(judge_out);
  EXPECT_EQ(judge["header"]["library"], "stylecast 0.1.0");
  EXPECT_TRUE(judge["stream"]["done"].get<bool>());
  EXPECT_EQ(judge["stream"]["records"]["Message"].get<std::size_t>(), ours.size());
  EXPECT_EQ(judge["statistics"]["message_count"], std::to_string(ours.size()));
  EXPECT_GE(judge["schemas"].size(), 4u) << "pose, skeleton, prediction, status";
  for (const Json& s : judge["schemas"]) EXPECT_EQ(s["encoding"], "protobuf");
  ASSERT_EQ(judge["messages"].size(), ours.size());
  for (std::size_t i = 0; i < ours.size(); ++i) {
    const Json& j = judge["messages"][i];
    ASSERT_EQ(j["topic"], ours[i].topic) << i;
    ASSERT_EQ(j["log_time"], std::to_string(ours[i].log_time_ns)) << i;
    ASSERT_EQ(j["publish_time"], std::to_string(ours[i].publish_time_ns)) << i;
    ASSERT_EQ(j["sequence"].get<std::uint32_t>(), ours[i].sequence) << i;
    char hash[17];
    std::snprintf(hash, sizeof hash, "%016llx", static_cast<unsigned long long>(fnv1a64(ours[i].payload)));
    ASSERT_EQ(j["fnv1a64"], hash) << i;
  }

  // Play the inputs into a second node; the test listens to the player and to that node.
  const std::string play_ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  procs.node("node2", play_ep);
  const std::string node2 = procs.endpoint("node2");
  ASSERT_FALSE(node2.empty()) << procs.log("node2");
  tr::Context context;
  tr::Subscriber listener(context);
  listener.connect(play_ep);
  listener.connect(node2);
  listener.subscribe_prefix("");
  ChildProcess& play = procs.start("play", {(kBin / "stylecast").string(), "bag", "play", bag.string(), "--pub", play_ep,
                                            "--topics", "pose/", "skeleton/", "style/", "--delay", "1", "-r", "2"});
  std::vector<tr::Multipart> played;
  Windows replayed;
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < deadline) {
    auto frames = listener.receive_raw(100ms);
    if (!frames) {
      if (play.wait_for_exit(0ms).has_value()) break;
      continue;
    }
    if ((*frames)[0].rfind("prediction/", 0) == 0)
      add_window(replayed, *frames);
    else if ((*frames)[0].rfind("status/", 0) != 0)
      played.push_back(std::move(*frames));
  }
  ASSERT_EQ(play.wait_for_exit(5s), 0) << procs.log("play");
  // Everything played arrived as it was recorded, byte for byte, in order.
  std::vector<tr::Multipart> inputs;
  for (const auto& m : ours)
    if (m.topic.rfind("pose/", 0) == 0 || m.topic.rfind("skeleton/", 0) == 0 || m.topic.rfind("style/", 0) == 0)
      inputs.push_back(m.frames());
  ASSERT_EQ(played.size(), inputs.size()) << procs.log("play");
  for (std::size_t i = 0; i < played.size(); ++i) ASSERT_EQ(played[i], inputs[i]) << i;
  Windows live;
  for (const auto& m : ours)
    if (m.topic.rfind("prediction/", 0) == 0) add_window(live, m.frames());
  expect_same_windows(live, replayed);
}

TEST(BagIntegration, AKilledRecorderLosesAtMostItsLastChunkAndTheRestPlays) {
  SKIP_UNLESS_EXISTS(kH36mWalking);
  Procs procs;
  const fs::path bag = procs.dir / "killed.mcap";
  procs.start("sim", {(kBin / "stylecast-sim").string(), "--h36m", kH36mWalking.string(), "--loop", "--pub",
                      "tcp://127.0.0.1:*", "--endpoint-file", (procs.dir / "sim.ep").string(), "-q"});
  const std::string sim = procs.endpoint("sim");
  ASSERT_FALSE(sim.empty()) << procs.log("sim");
  ChildProcess& record = procs.start("record", {(kBin / "stylecast").string(), "bag", "record", "--sub", sim, "--out",
                                                bag.string(), "--chunk-seconds", "0.5"});
  // Until at least three chunks are on the disk.
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < deadline) {
    std::error_code ec;
    if (fs::file_size(bag, ec) > 60'000 && !ec) break;
    ASSERT_FALSE(record.wait_for_exit(0ms).has_value()) << procs.log("record");
    std::this_thread::sleep_for(20ms);
  }
  std::this_thread::sleep_for(300ms);  // somewhere inside a chunk
  record.send_signal(SIGKILL);
  const auto killed = std::chrono::system_clock::now();
  ASSERT_TRUE(record.wait_for_exit(5s).has_value());

  const auto [info_code, info_out] = procs.run("info", {"bag", "info", bag.string(), "--json"});
  ASSERT_EQ(info_code, 0) << procs.log("info");
  const Json info = Json::parse(info_out);
  EXPECT_FALSE(info["closed"].get<bool>());
  ASSERT_TRUE(info["damage"].is_string());
  EXPECT_NE(info["damage"].get<std::string>().find("not closed"), std::string::npos) << info_out;
  const std::uint64_t messages = info["messages"].get<std::uint64_t>();
  ASSERT_GT(messages, 50u);
  // What was lost is at most the chunk being filled: --chunk-seconds of messages, and a margin
  // for the scheduler of this shared machine (and the sanitizer build's slow-down).
  const double lost_s =
      std::chrono::duration<double>(killed.time_since_epoch()).count() - info["last_ns"].get<double>() * 1e-9;
  EXPECT_LT(lost_s, 0.5 + 0.75) << info_out;
  const auto [text_code, text_out] = procs.run("info-text", {"bag", "info", bag.string()});
  EXPECT_EQ(text_code, 0);
  EXPECT_NE(text_out.find("closed:    NO"), std::string::npos) << text_out;

  // Everything before the damage plays.
  const std::string play_ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  tr::Context context;
  tr::Subscriber listener(context);
  listener.connect(play_ep);
  listener.subscribe_prefix("");
  ChildProcess& play = procs.start("play", {(kBin / "stylecast").string(), "bag", "play", bag.string(), "--pub", play_ep,
                                            "--delay", "1", "-r", "4"});
  std::uint64_t received = 0;
  const auto play_deadline = std::chrono::steady_clock::now() + 60s;
  while (std::chrono::steady_clock::now() < play_deadline) {
    if (listener.receive_raw(100ms))
      ++received;
    else if (play.wait_for_exit(0ms).has_value())
      break;
  }
  EXPECT_EQ(play.wait_for_exit(5s), 0) << procs.log("play");
  EXPECT_EQ(received, messages);
  EXPECT_NE(procs.log("play").find("was not closed"), std::string::npos) << procs.log("play");
}

// --start-offset skips the first seconds, -r divides the intervals, --loop starts again from
// the same place; Ctrl-C ends it with exit 0.
TEST(BagIntegration, PlayStartsAtTheOffsetKeepsTheRateAndLoops) {
  Procs procs;
  const fs::path path = procs.dir / "paced.mcap";
  {
    bag::BagWriter writer(path);
    for (std::uint64_t i = 0; i < 30; ++i) {  // 3 s at 10 Hz
      msgs::PoseFrame f;
      f.mutable_header()->set_publisher_id("test");
      f.mutable_header()->set_sequence(i + 1);
      f.mutable_header()->set_subject_id("S1");
      *f.mutable_header()->mutable_capture_time() = tr::now_timestamp();
      *f.mutable_header()->mutable_publish_time() = f.header().capture_time();
      f.set_frame_index(i);
      f.set_skeleton_id(1);
      f.set_joint_count(1);
      f.mutable_root_position()->set_x(0);
      for (double v : {1.0, 0.0, 0.0, 0.0}) f.add_rotations_wxyz(v);
      const auto failure = writer.record(tr::encode("pose/S1", f), 1'000'000'000ull + i * 100'000'000ull);
      ASSERT_FALSE(failure.has_value()) << failure->message;
    }
    writer.close();
  }
  const std::string play_ep = "tcp://127.0.0.1:" + std::to_string(free_tcp_port());
  tr::Context context;
  tr::Subscriber listener(context);
  listener.connect(play_ep);
  listener.subscribe_prefix("");
  ChildProcess& play = procs.start("play", {(kBin / "stylecast").string(), "bag", "play", path.string(), "--pub", play_ep,
                                            "--start-offset", "1", "-r", "4", "--loop", "--delay", "1"});
  std::vector<std::pair<std::uint64_t, std::chrono::steady_clock::time_point>> got;  // frame index, arrival
  const auto deadline = std::chrono::steady_clock::now() + 30s;
  while (got.size() < 45 && std::chrono::steady_clock::now() < deadline) {
    auto frames = listener.receive_raw(100ms);
    if (!frames) continue;
    auto f = tr::decode_as<msgs::PoseFrame>(*frames);
    ASSERT_TRUE(f) << f.error().message;
    got.emplace_back(f->frame_index(), std::chrono::steady_clock::now());
  }
  play.send_signal(SIGINT);
  EXPECT_EQ(play.wait_for_exit(10s), 0) << procs.log("play");
  ASSERT_EQ(got.size(), 45u) << procs.log("play");
  for (std::size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].first, 10 + i % 20) << i;  // 1 s in, 20 a pass
  // One pass, 19 intervals of 100 ms at 4x: 0.475 s (bounds for a shared machine).
  const double pass_s = std::chrono::duration<double>(got[19].second - got[0].second).count();
  EXPECT_GT(pass_s, 0.4);
  EXPECT_LT(pass_s, 1.5);
}

}  // namespace
}  // namespace stylecast
