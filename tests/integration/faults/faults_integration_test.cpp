// Reliability under faults, floods and bad consumers, with stylecast-sim and stylecast-node as
// child processes (SIGKILLed and reaped by ChildProcess's destructor) and the test listening:
//  1. every fault kind of the simulator at up to 10 % at once, rig freezes included: what the
//     simulator says it injected is what a subscriber sees; the node counts every message it
//     rejects by its reason, exactly as its rules say (an oracle in the test replays them on
//     the same stream), keeps predicting for the healthy frames, and its windows are finite;
//  2. a flood of 4 waves of 5000 new subject ids from a second publisher: capped at
//     --max-subjects, the overflow counted as SUBJECT_LIMIT and logged rate-limited, the real
//     subject served throughout, the node's resident memory within a stated bound wave after
//     wave (the flood's subjects time out between waves);
//  3. a stalled and a slow subscriber on the predictions: a healthy subscriber still gets
//     every subject's windows without a stall, and the node's memory stays bounded by
//     --pub-hwm (ZMQ_SNDHWM) instead of growing with the backlog.
// Restarts of either process are in tests/integration/replay (SimAndNodeRestarts...).
// Free ports (tcp://127.0.0.1:* and --endpoint-file), deadlines rather than sleeps.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
namespace tr = stylecast::transport;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using SysClock = std::chrono::system_clock;
using namespace test;  // integration_paths.hpp, process_files.hpp


// Sanitizer builds (CMakePresets.json "asan"): resident memory says nothing there (ASan keeps
// freed memory in quarantine, plus its shadow), so the memory bounds are reported, not checked,
// and the processes run several times slower, so the time bounds stretch.
#if defined(__SANITIZE_ADDRESS__)
constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
constexpr bool kSanitized = true;
#else
constexpr bool kSanitized = false;
#endif
#else
constexpr bool kSanitized = false;
#endif
constexpr double kSlowdown = kSanitized ? 4.0 : 1.0;

#define SKIP_WITHOUT_DATA_OR_MODEL()                                                          \
  do {                                                                                        \
    if (!fs::exists(take("walk_normal_001"))) GTEST_SKIP() << "absent: " << kBandai.string(); \
    if (!fs::exists(kModel / "weights.pt")) GTEST_SKIP() << "absent: " << kModel.string();    \
  } while (0)

/// Resident memory of a process (VmRSS, KiB); nullopt when it is gone.
std::optional<long> rss_kib(pid_t pid) {
  std::ifstream is("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(is, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return std::nullopt;
}

double ms(SysClock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

std::uint64_t reason_count(const google::protobuf::RepeatedPtrField<msgs::RejectCount>& counts,
                           msgs::RejectReason reason) {
  for (const auto& r : counts)
    if (r.reason() == reason) return r.count();
  return 0;
}

/// The processes of one test, each with its endpoint file and logs in one scratch directory.
class Processes {
 public:
  /// Starts `argv` with `--pub tcp://127.0.0.1:* --endpoint-file F` appended and waits for the
  /// endpoint; throws with the process's stderr when it does not come.
  std::string start(const std::string& tag, std::vector<std::string> argv, std::chrono::seconds timeout) {
    const fs::path ep = dir_.path() / (tag + ".ep");
    fs::remove(ep);
    for (const char* a : {"--pub", "tcp://127.0.0.1:*", "--endpoint-file"}) argv.emplace_back(a);
    argv.push_back(ep.string());
    auto& p = procs_[tag];
    p.reset();
    p = std::make_unique<test::ChildProcess>(argv, dir_.path() / (tag + ".out"), dir_.path() / (tag + ".err"));
    const std::string endpoint = test::wait_endpoint(ep, *p, timeout);
    if (endpoint.empty()) throw std::runtime_error(tag + " did not start: " + log(tag));
    return endpoint;
  }
  std::string start_sim(std::vector<std::string> args) {
    // --duration: ends by itself should the test be killed before its destructors run.
    std::vector<std::string> a = {(kBin / "stylecast-sim").string(), "--quiet", "--duration", "120"};
    a.insert(a.end(), args.begin(), args.end());
    return start("sim", a, 10s);
  }
  std::string start_node(const std::vector<std::string>& subs, std::vector<std::string> args) {
    std::vector<std::string> a = {(kBin / "stylecast-node").string(), "--model", kModel.string(),
                                  "--status-period", "0.25"};
    for (const auto& s : subs) a.insert(a.end(), {"--sub", s});
    a.insert(a.end(), args.begin(), args.end());
    return start("node", a, 20s);
  }
  test::ChildProcess& operator[](const std::string& tag) { return *procs_.at(tag); }
  std::string log(const std::string& tag) const { return test::read_text(dir_.path() / (tag + ".err")); }
  fs::path file(const std::string& name) const { return dir_.path() / name; }

 private:
  test::TempDir dir_{"stylecast_faults_test_"};
  std::map<std::string, std::unique_ptr<test::ChildProcess>> procs_;
};

/// One SUB socket on the simulator and the node: raw frames to `on_frames` in arrival order.
class Listener {
 public:
  Listener() {
    tr::SocketOptions o;
    o.receive_high_water_mark = 1000000;  // the test must not lose what it compares
    sub_.emplace(context_, o);
    for (const char* p : {"pose/", "prediction/", "status/"}) sub_->subscribe_prefix(p);
  }
  void connect(const std::string& endpoint) { sub_->connect(endpoint); }
  bool receive_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      if (auto frames = sub_->receive_raw(20ms)) on_frames(*frames, SysClock::now());
      if (done()) return true;
    }
    return done();
  }
  void receive_for(std::chrono::milliseconds d) { receive_until([] { return false; }, d); }

  std::function<void(const tr::Multipart&, SysClock::time_point)> on_frames = [](const auto&, auto) {};

 private:
  tr::Context context_;
  std::optional<tr::Subscriber> sub_;
};

bool all_finite(const msgs::PredictedWindow& w) {
  auto finite = [](const auto& values) {
    return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
  };
  return finite(w.frames().root_positions()) && finite(w.frames().rotations_wxyz()) && finite(w.joint_positions());
}

// ---------------------------------------------------------------------------------------
// 1. Every fault kind at up to 10 % at once.

/// A pose message of the subject as the listener received it.
struct PoseEvent {
  std::optional<msgs::RejectReason> rejected;  ///< the codec's reason, when it did not decode
  std::uint64_t frame_index = 0, sequence = 0;
  SysClock::time_point capture;
};

/// The node's per-subject rules (docs/node.md) replayed on the received stream from the
/// node's first accepted frame on: what the node must have counted.
struct OracleCounts {
  std::uint64_t frames_in = 0, gaps_bridged = 0, frames_bridged = 0, history_resets = 0;
  std::map<msgs::RejectReason, std::uint64_t> rejected;
  std::set<std::uint64_t> accepted;  ///< frame indices
};

OracleCounts replay_node_rules(const std::vector<PoseEvent>& events, std::size_t from, int max_bridge,
                               int restart_frames) {
  OracleCounts o;
  std::optional<std::uint64_t> last;
  std::uint64_t last_sequence = 0;
  for (std::size_t i = from; i < events.size(); ++i) {
    const PoseEvent& e = events[i];
    if (e.rejected) {
      ++o.rejected[*e.rejected];
      continue;
    }
    if (last) {
      const bool sequence_restarted =
          e.sequence != 0 && e.sequence < last_sequence &&
          (e.sequence == 1 || last_sequence - e.sequence > static_cast<std::uint64_t>(restart_frames));
      if (e.frame_index == *last && !sequence_restarted) {
        ++o.rejected[msgs::REJECT_REASON_DUPLICATE];
        continue;
      }
      if (e.frame_index <= *last) {
        const bool restarted =
            sequence_restarted || *last - e.frame_index > static_cast<std::uint64_t>(restart_frames);
        if (!restarted) {
          ++o.rejected[msgs::REJECT_REASON_OUT_OF_ORDER];
          continue;
        }
        ++o.history_resets;
      } else if (const std::uint64_t missing = e.frame_index - *last - 1; missing > 0) {
        if (missing <= static_cast<std::uint64_t>(max_bridge)) {
          ++o.gaps_bridged;
          o.frames_bridged += missing;
        } else {
          ++o.history_resets;
        }
      }
    }
    last = e.frame_index;
    last_sequence = e.sequence;
    ++o.frames_in;
    o.accepted.insert(e.frame_index);
  }
  return o;
}

TEST(FaultsIntegration, EveryFaultKindAtTenPercentIsCountedByReasonAndHealthyFramesStillGetWindows) {
  SKIP_WITHOUT_DATA_OR_MODEL();
  Processes procs;
  Listener in;
  std::vector<PoseEvent> poses;
  struct WindowEvent {
    std::uint64_t first_frame_index;
    bool finite;
    SysClock::time_point captured, published, received;
  };
  std::vector<WindowEvent> windows;
  std::vector<msgs::NodeStatus> statuses;
  std::vector<std::string> node_messages_rejected;  // by the test's decoder: the node sent something invalid
  in.on_frames = [&](const tr::Multipart& frames, SysClock::time_point at) {
    const std::string topic = frames.empty() ? "" : frames[0];
    auto decoded = tr::decode(frames);
    if (topic.rfind("pose/", 0) == 0) {
      PoseEvent e;
      if (!decoded) {
        e.rejected = tr::to_reject_reason(decoded.error().error);
      } else {
        const auto& p = std::get<msgs::PoseFrame>(decoded->message);
        e.frame_index = p.frame_index();
        e.sequence = p.header().sequence();
        e.capture = tr::to_system_time(p.header().capture_time());
      }
      poses.push_back(e);
      return;
    }
    if (!decoded) return node_messages_rejected.push_back(decoded.error().message);
    if (const auto* w = std::get_if<msgs::PredictedWindow>(&decoded->message))
      windows.push_back({w->first_frame_index(), all_finite(*w), tr::to_system_time(w->header().capture_time()),
                         tr::to_system_time(w->header().publish_time()), at});
    if (const auto* s = std::get_if<msgs::NodeStatus>(&decoded->message)) statuses.push_back(*s);
  };

  // Each kind at 10 % (NaN: strikes of 3 frames, about 10 % of the frames); jitter up to 20 ms
  // (below a frame time: frames keep their spacing); the rig freezes 0.5 s every 3 s.
  const fs::path summary = procs.file("summary.json"), fault_log = procs.file("faults.jsonl");
  const std::string sim_ep = procs.start_sim(
      {"--bvh", take("walk_normal_001").string(), "--subject", "walker", "--loop", "--drop", "0.1", "--duplicate",
       "0.1", "--reorder", "0.1", "--nan", "0.035", "--nan-burst", "3", "--truncate", "0.1", "--garbage", "0.1",
       "--jitter-ms", "20", "--pause-every", "3", "--pause-for", "0.5", "--seed", "11", "--summary-json",
       summary.string(), "--fault-log", fault_log.string()});
  in.connect(sim_ep);
  ASSERT_TRUE(in.receive_until([&] { return !poses.empty(); }, 5s)) << procs.log("sim");
  const std::string node_ep =
      procs.start_node({sim_ep}, {"--stride", "1", "--subject-timeout", "30", "--log-period", "0"});
  in.connect(node_ep);
  in.receive_for(12s);
  procs["sim"].send_signal(SIGINT);  // the simulator drains its queue, then writes its reports
  std::optional<int> sim_exit;
  ASSERT_TRUE(in.receive_until([&] { return (sim_exit = procs["sim"].wait_for_exit(0ms)).has_value(); }, 5s));
  ASSERT_EQ(*sim_exit, 0) << procs.log("sim");
  const SysClock::time_point sim_gone = SysClock::now();
  // A status published well after the stream ended has counted everything the node received.
  ASSERT_TRUE(in.receive_until(
      [&] {
        return !statuses.empty() && tr::to_system_time(statuses.back().header().publish_time()) > sim_gone + 500ms;
      },
      5s))
      << procs.log("node");
  ASSERT_FALSE(procs["node"].wait_for_exit(0ms).has_value()) << "the node died\n" << procs.log("node");
  const msgs::NodeStatus& status = statuses.back();
  ASSERT_EQ(status.subjects_size(), 1) << status.DebugString();
  const msgs::SubjectStatus& node = status.subjects(0);

  // (a) What the simulator reports it injected is what the listener saw, from the listener's
  // first decoded frame F on (every fault log entry names the frame's sequence).
  const auto first_ok = std::find_if(poses.begin(), poses.end(), [](const PoseEvent& e) { return !e.rejected; });
  ASSERT_NE(first_ok, poses.end());
  const std::uint64_t f_seq = first_ok->sequence;
  std::map<std::string, std::uint64_t> injected;
  std::vector<double> pause_starts;
  std::uint64_t max_seq = f_seq;
  for (auto it = first_ok; it != poses.end(); ++it)
    if (!it->rejected) max_seq = std::max(max_seq, it->sequence);
  {
    std::istringstream lines(test::read_text(fault_log));
    for (std::string line; std::getline(lines, line);) {
      const auto j = nlohmann::json::parse(line);
      const std::string fault = j.at("fault");
      if (fault == "pause") pause_starts.push_back(j.at("t_s").get<double>());
      const auto seq = j.value("sequence", std::uint64_t{0});
      if (fault == "duplicate" ? seq >= f_seq && seq <= max_seq : seq > f_seq && seq <= max_seq) ++injected[fault];
    }
  }
  std::uint64_t seen_nan = 0, seen_corrupt = 0, seen_duplicate = 0, seen_late = 0, corrupt_in_range = 0;
  std::set<std::uint64_t> seen_seq;
  std::uint64_t highest = 0;
  std::size_t freezes_seen = 0;
  std::optional<SysClock::time_point> last_capture;
  for (auto it = first_ok; it != poses.end(); ++it) {
    if (it->rejected) {
      // Corrupt frames go out in sequence order; the ones after the last decoded frame are
      // beyond max_seq.
      const bool in_range = std::any_of(it, poses.end(), [](const PoseEvent& e) { return !e.rejected; });
      if (!in_range) continue;
      ++corrupt_in_range;
      (*it->rejected == msgs::REJECT_REASON_NON_FINITE ? seen_nan : seen_corrupt) += 1;
      continue;
    }
    if (seen_seq.count(it->sequence)) {
      ++seen_duplicate;
    } else if (it->sequence < highest) {
      ++seen_late;
    }
    seen_seq.insert(it->sequence);
    highest = std::max(highest, it->sequence);
    if (last_capture && it->capture - *last_capture > 400ms) ++freezes_seen;
    if (!last_capture || it->capture > *last_capture) last_capture = it->capture;
  }
  const std::uint64_t seen_drops = (max_seq - f_seq) - (seen_seq.size() - 1) - corrupt_in_range;
  // Every sequence number in (f_seq, max_seq] that never decoded is exactly one injected drop,
  // corruption or NaN burst: their sum is exact. Which of them a frame was is known from its
  // place in arrival order, and at the very end of the capture that can be wrong by one: a
  // corrupt frame just past max_seq, followed only by a duplicate or late copy of an earlier
  // frame, looks in range (CI saw 51 corrupt / 26 drops against 50 / 27 once).
  EXPECT_EQ(seen_nan + seen_corrupt + seen_drops,
            injected["nan"] + injected["garbage"] + injected["truncate"] + injected["drop"]);
  auto near = [](std::uint64_t seen, std::uint64_t expected) { return seen + 1 >= expected && seen <= expected + 1; };
  EXPECT_PRED2(near, seen_nan, injected["nan"]);
  EXPECT_PRED2(near, seen_corrupt, injected["garbage"] + injected["truncate"]);
  EXPECT_PRED2(near, seen_drops, injected["drop"]);
  EXPECT_EQ(seen_duplicate, injected["duplicate"]);
  EXPECT_EQ(seen_late, injected["reorder"]);
  EXPECT_GE(freezes_seen, 2u);
  EXPECT_LE(freezes_seen, pause_starts.size());
  // Each kind struck often, so the test tested it (duplicates and swaps hit intact frames only,
  // a swap needs an intact successor: their effective rates are lower than 10 %).
  const double frames = static_cast<double>(max_seq - f_seq);
  ASSERT_GT(frames, 200.0);
  for (const char* fault : {"drop", "duplicate", "reorder", "nan", "truncate", "garbage"}) {
    const double rate = static_cast<double>(injected[fault]) / frames;
    EXPECT_GT(rate, 0.02) << fault;
    EXPECT_LT(rate, 0.16) << fault;
  }
  const auto sim_summary = nlohmann::json::parse(test::read_text(summary));
  EXPECT_GE(sim_summary.at("faults").at("nan").get<std::uint64_t>(), injected["nan"]);

  // (b) The node counted exactly what its rules say, from its first accepted frame J on;
  // rejections may also include the run of corrupt messages just before J.
  const auto j_it = std::find_if(poses.begin(), poses.end(), [&](const PoseEvent& e) {
    return !e.rejected && e.frame_index == node.first_frame_index();
  });
  ASSERT_NE(j_it, poses.end()) << "the node's first frame " << node.first_frame_index() << " was never seen";
  const std::size_t j = static_cast<std::size_t>(j_it - poses.begin());
  const OracleCounts expected = replay_node_rules(poses, j, 5, 30);
  std::map<msgs::RejectReason, std::uint64_t> just_before;
  for (std::size_t i = j; i > 0 && poses[i - 1].rejected; --i) ++just_before[*poses[i - 1].rejected];
  EXPECT_EQ(node.frames_in(), expected.frames_in);
  EXPECT_EQ(node.gaps_bridged(), expected.gaps_bridged);
  EXPECT_EQ(node.frames_bridged(), expected.frames_bridged);
  EXPECT_EQ(node.history_resets(), expected.history_resets);
  std::set<msgs::RejectReason> reasons;
  for (const auto& [reason, n] : expected.rejected) reasons.insert(reason);
  for (const auto& r : node.rejected()) reasons.insert(r.reason());
  for (const msgs::RejectReason reason : reasons) {
    const std::uint64_t got = reason_count(node.rejected(), reason);
    const std::uint64_t want = expected.rejected.count(reason) ? expected.rejected.at(reason) : 0;
    const std::uint64_t slack = just_before.count(reason) ? just_before.at(reason) : 0;
    EXPECT_GE(got, want) << msgs::RejectReason_Name(reason);
    EXPECT_LE(got, want + slack) << msgs::RejectReason_Name(reason);
  }
  for (const auto reason : {msgs::REJECT_REASON_NON_FINITE, msgs::REJECT_REASON_UNPARSABLE,
                            msgs::REJECT_REASON_DUPLICATE, msgs::REJECT_REASON_OUT_OF_ORDER})
    EXPECT_GE(reason_count(node.rejected(), reason), 5u) << msgs::RejectReason_Name(reason);
  EXPECT_GE(node.history_resets(), 2u);  // the freezes at least
  EXPECT_GT(node.gaps_bridged(), 10u);
  EXPECT_EQ(status.unattributed_rejected_size(), 0);

  // (c) Windows for the healthy frames: with --stride 1 every accepted frame is followed by a
  // window from the next frame on (the first two seconds excluded: the test's subscription to
  // the node settles), all finite.
  ASSERT_FALSE(windows.empty());
  std::set<std::uint64_t> predicted_from;
  for (const auto& w : windows) {
    EXPECT_TRUE(w.finite) << "window from frame " << w.first_frame_index;
    predicted_from.insert(w.first_frame_index - 1);
  }
  std::size_t healthy = 0, served = 0;
  for (const std::uint64_t f : expected.accepted)
    if (f >= node.first_frame_index() + 60) ++healthy, served += predicted_from.count(f);
  ASSERT_GT(healthy, 100u);
  EXPECT_GE(static_cast<double>(served), 0.9 * static_cast<double>(healthy))
      << served << " of " << healthy << " healthy frames got a window; skipped " << node.windows_skipped();
  std::vector<double> latency;
  for (const auto& w : windows) latency.push_back(ms(w.received - w.captured));
  std::sort(latency.begin(), latency.end());
  std::printf("%zu of %zu healthy frames got a window; frame capture -> window received p50 %.1f ms, max %.1f ms\n",
              served, healthy, latency[latency.size() / 2], latency.back());
  EXPECT_TRUE(node_messages_rejected.empty()) << node_messages_rejected.front();
}

// ---------------------------------------------------------------------------------------
// 2. A flood of subject ids.

TEST(FaultsIntegration, AFloodOfSubjectIdsIsCappedCountedAndCostsBoundedMemory) {
  SKIP_WITHOUT_DATA_OR_MODEL();
  Processes procs;
  tr::Context context;
  tr::SocketOptions flood_options;
  flood_options.send_high_water_mark = 1000000;  // every flood message reaches the node: the counts are exact
  tr::Publisher flood(context, "flood", flood_options);
  const std::string flood_ep = flood.bind("tcp://127.0.0.1:*");
  const std::string sim_ep = procs.start_sim({"--bvh", take("walk_normal_001").string(), "--subject", "walker", "--loop"});
  const std::string node_ep = procs.start_node(
      {sim_ep, flood_ep}, {"--subject-timeout", "1.5", "--log-period", "1", "--max-subjects", "1024"});
  Listener in;
  in.connect(node_ep);
  std::optional<msgs::NodeStatus> status;
  std::vector<SysClock::time_point> walker_windows;
  in.on_frames = [&](const tr::Multipart& frames, SysClock::time_point at) {
    auto decoded = tr::decode(frames);
    if (!decoded) return;
    if (const auto* w = std::get_if<msgs::PredictedWindow>(&decoded->message))
      if (w->header().subject_id() == "walker") walker_windows.push_back(at);
    if (const auto* s = std::get_if<msgs::NodeStatus>(&decoded->message)) status = *s;
  };
  auto refused = [&] { return status ? reason_count(status->unattributed_rejected(), msgs::REJECT_REASON_SUBJECT_LIMIT) : 0; };
  auto has_subject = [&](const std::string& id) {
    return status && std::any_of(status->subjects().begin(), status->subjects().end(),
                                 [&](const msgs::SubjectStatus& s) { return s.subject_id() == id; });
  };

  // The flood's messages: a pose frame of the model's joint count (held for a skeleton that
  // never comes) and a skeleton that is not the model's, per id.
  const auto clip = bvh::to_pose_clip(bvh::read_file(take("walk_normal_001")));
  const auto layout = tr::PoseLayout::of(clip.skeleton);
  kinematics::Skeleton other = clip.skeleton;  // not the model's, nor one it can be retargeted from:
  for (std::size_t j = 0; j < other.joint_names.size(); ++j) other.joint_names[j] = "j" + std::to_string(j);  // rejected, never served
  auto send = [&](const std::string& id) {
    msgs::PoseFrame p = tr::pose_to_msg(layout, clip.poses.row(0).transpose(), 1);
    p.mutable_header()->set_subject_id(id);
    flood.stamp("pose/" + id, *p.mutable_header());
    *p.mutable_header()->mutable_capture_time() = p.header().publish_time();
    flood.publish("pose/" + id, p);
    msgs::Skeleton k = tr::skeleton_to_msg(other, clip.frame_time_s);
    k.mutable_header()->set_subject_id(id);
    flood.stamp("skeleton/" + id, *k.mutable_header());
    flood.publish("skeleton/" + id, k);
  };
  // The node hears the flood publisher (a probe subject appears) and serves the walker.
  ASSERT_TRUE(in.receive_until(
      [&] {
        send("probe");
        return has_subject("probe") && walker_windows.size() >= 5;
      },
      20s))
      << procs.log("node");
  const long rss_before = rss_kib(procs["node"].pid()).value_or(0);

  // Waves of 5000 new ids each. A wave's ids take the free slots (1022 in the first: walker and
  // probe hold 2 of the 1024); the 2 messages of each other id are refused. Between waves the
  // flood's subjects time out (1.5 s) and free their slots; the walker stays.
  constexpr int kIds = 5000;
  constexpr int kWaves = 4;
  std::vector<long> rss_after;  // KiB, after each wave
  std::uint64_t expect_refused = 0;
  const SysClock::time_point flood_start = SysClock::now();
  for (int wave = 1; wave <= kWaves; ++wave) {
    const int free_slots = 1024 - status->subjects_size() + (wave == 1 ? 1 : 0);  // the probe's slot frees too
    const std::uint64_t dropped_before = status->subjects_dropped();
    for (int i = 0; i < kIds; ++i) send("wave" + std::to_string(wave) + "-" + std::to_string(i));
    expect_refused += 2 * static_cast<std::uint64_t>(kIds - (wave == 1 ? free_slots - 1 : free_slots));
    ASSERT_TRUE(in.receive_until([&] { return refused() == expect_refused; }, 20s))
        << "wave " << wave << ": refused " << refused() << " of " << expect_refused << "\n"
        << status->DebugString().substr(0, 2000);
    EXPECT_EQ(status->max_subjects(), 1024u);
    EXPECT_LE(status->subjects_size(), 1024);
    EXPECT_TRUE(has_subject("walker"));
    ASSERT_TRUE(in.receive_until(
        [&] { return status->subjects_dropped() >= dropped_before + static_cast<std::uint64_t>(free_slots); }, 15s))
        << "wave " << wave << ": " << status->subjects_dropped() << " dropped";
    EXPECT_TRUE(has_subject("walker"));
    rss_after.push_back(rss_kib(procs["node"].pid()).value_or(0));
  }
  const SysClock::time_point flood_over = SysClock::now();
  in.receive_for(1s);

  ASSERT_FALSE(procs["node"].wait_for_exit(0ms).has_value()) << "the node died\n" << procs.log("node");
  std::printf("node VmRSS: %ld KiB before the flood", rss_before);
  for (int w = 0; w < kWaves; ++w) std::printf(", %ld after wave %d", rss_after[w], w + 1);
  std::printf(" (%d ids each)\n", kIds);
  // The bound: the held-frames budget (32 MiB) plus 1024 subjects' state (about 20 KiB each
  // here) and allocator slack; without the cap the 5000 ids of one wave would cost about 100 MB.
  // It holds wave after wave: the freed subjects' memory is reused (the allocator's footprint
  // wanders by some MB from wave to wave, it does not climb).
  if (!kSanitized) {
    for (int w = 0; w < kWaves; ++w) EXPECT_LT(rss_after[w] - rss_before, 48 * 1024) << "KiB after wave " << w + 1;
  }

  // The walker was served throughout: never a second without a window.
  std::vector<SysClock::time_point> during;
  for (const auto t : walker_windows)
    if (t > flood_start - 1s) during.push_back(t);
  ASSERT_GT(during.size(), 10u);
  EXPECT_GT(during.back(), flood_over);
  for (std::size_t i = 1; i < during.size(); ++i)
    EXPECT_LT(ms(during[i] - during[i - 1]), 1000.0 * kSlowdown) << "window " << i;

  // Logged, rate-limited: one subject_limit line per second at most, however many refusals.
  const std::string log = procs.log("node");
  std::size_t limit_lines = 0;
  for (std::size_t at = log.find("subject_limit"); at != std::string::npos; at = log.find("subject_limit", at + 1))
    ++limit_lines;
  const double seconds = std::chrono::duration<double>(SysClock::now() - flood_start).count();
  EXPECT_GE(limit_lines, 2u);
  EXPECT_LE(static_cast<double>(limit_lines), seconds + 2) << log.substr(0, 4000);
}

// ---------------------------------------------------------------------------------------
// 3. Stalled and slow subscribers on the predictions.

/// The node's memory growth while a subscriber never reads, for a --pub-hwm; with
/// `check_others`, the healthy and slow subscribers' expectations too.
struct StalledRun {
  long rss_growth_kib = 0;
  double queue_kib = 0;   ///< what --pub-hwm windows weigh
  double backlog_kib = 0; ///< what the stalled subscriber missed over the measured span
};

StalledRun run_with_a_stalled_subscriber(int hwm, bool check_others) {
  StalledRun out;
  Processes procs;
  const std::vector<std::string> subjects = {"a", "b"};
  const fs::path scenario = procs.file("two.yaml");
  {
    std::ofstream os(scenario);
    os << "subjects:\n";
    for (const auto& s : subjects) os << "  " << s << ": {bvh: " << take("walk_normal_001").string() << ", loop: true}\n";
  }
  const std::string sim_ep = procs.start_sim({"--scenario", scenario.string()});
  // Windows of 30 frames, one per frame per subject: 60 windows (about 2.3 MB) a second.
  const std::string node_ep =
      procs.start_node({sim_ep}, {"--stride", "1", "--horizon", "30", "--pub-hwm", std::to_string(hwm)});

  // The stalled subscriber connects and never reads (its own queue holds one message; the
  // kernel's socket buffers fill, then the node's queue for it).
  tr::Context context;
  tr::SocketOptions stalled_options;
  stalled_options.receive_high_water_mark = 1;
  tr::Subscriber stalled(context, stalled_options);
  stalled.subscribe_prefix("prediction/");
  stalled.connect(node_ep);
  // The slow one takes a message every 100 ms, in its own thread.
  std::atomic<bool> stop{false};
  std::atomic<int> slow_got{0};
  std::thread slow([&] {
    tr::Subscriber s(context);
    s.subscribe_prefix("prediction/");
    s.connect(node_ep);
    while (!stop.load()) {
      if (s.receive_raw(10ms)) ++slow_got;
      std::this_thread::sleep_for(100ms);  // the slowness under test, not a wait for an event
    }
  });
  struct StopSlow {
    std::atomic<bool>& stop;
    std::thread& t;
    ~StopSlow() {
      stop = true;
      if (t.joinable()) t.join();
    }
  } stop_slow{stop, slow};

  Listener healthy;
  healthy.connect(node_ep);
  std::map<std::string, std::vector<SysClock::time_point>> received;
  std::vector<double> latency_ms;
  std::size_t window_bytes = 0;
  healthy.on_frames = [&](const tr::Multipart& frames, SysClock::time_point at) {
    auto decoded = tr::decode(frames);
    if (!decoded) return;
    if (const auto* w = std::get_if<msgs::PredictedWindow>(&decoded->message)) {
      received[w->header().subject_id()].push_back(at);
      latency_ms.push_back(ms(at - tr::to_system_time(w->header().capture_time())));
      window_bytes = frames[2].size();
    }
  };
  EXPECT_TRUE(healthy.receive_until(
      [&] {
        for (const auto& s : subjects)
          if (received[s].size() < 30) return false;
        return true;
      },
      20s))
      << procs.log("node");
  // The stalled subscriber's kernel buffers fill first (several MB at 2.3 MB/s): measure from
  // when the node's RSS has held still for a second (at most 8 s), so that the measured growth
  // is the node's own queue.
  {
    long previous = rss_kib(procs["node"].pid()).value_or(0);
    for (int i = 0; i < 8; ++i) {
      healthy.receive_for(1s);
      const long now = rss_kib(procs["node"].pid()).value_or(0);
      if (std::abs(now - previous) < 1024) break;
      previous = now;
    }
  }
  const long rss_start = rss_kib(procs["node"].pid()).value_or(0);
  const SysClock::time_point from = SysClock::now();
  latency_ms.clear();
  healthy.receive_for(10s);
  const SysClock::time_point to = SysClock::now();
  const long rss_end = rss_kib(procs["node"].pid()).value_or(0);
  EXPECT_FALSE(procs["node"].wait_for_exit(0ms).has_value()) << "the node died\n" << procs.log("node");
  out.rss_growth_kib = rss_end - rss_start;
  out.queue_kib = hwm * static_cast<double>(window_bytes) / 1024.0;
  out.backlog_kib = 10.0 * 30 * static_cast<double>(subjects.size()) * static_cast<double>(window_bytes) / 1024.0;
  if (!check_others) return out;

  // The healthy subscriber got every subject's windows at the frame rate, without a stall.
  for (const auto& s : subjects) {
    std::vector<SysClock::time_point> in_span;
    for (const auto t : received[s])
      if (t >= from && t <= to) in_span.push_back(t);
    EXPECT_GE(in_span.size(), static_cast<std::size_t>(0.9 * 10 * 30)) << s;
    for (std::size_t i = 1; i < in_span.size(); ++i)
      EXPECT_LT(ms(in_span[i] - in_span[i - 1]), 500.0 * kSlowdown) << s;
  }
  std::sort(latency_ms.begin(), latency_ms.end());
  if (latency_ms.empty()) {
    ADD_FAILURE() << "no window reached the healthy subscriber";
    return out;
  }
  const double p99 = latency_ms[latency_ms.size() * 99 / 100];
  EXPECT_LT(p99, 250.0 * kSlowdown);
  std::printf("window %zu bytes; capture -> healthy receipt p50 %.1f ms p99 %.1f ms; node VmRSS %ld -> %ld KiB "
              "over 10 s (pub-hwm queue at most %.0f KiB); the slow subscriber took %d\n",
              window_bytes, latency_ms[latency_ms.size() / 2], p99, rss_start, rss_end, out.queue_kib,
              slow_got.load());
  EXPECT_GT(slow_got.load(), 10);
  return out;
}

TEST(FaultsIntegration, StalledAndSlowSubscribersNeitherDelayOthersNorGrowTheNodesMemory) {
  SKIP_WITHOUT_DATA_OR_MODEL();
  // The backlog of the stalled subscriber (10 s of windows, about 23 MB) does not pile up in the
  // node: its queue holds at most --pub-hwm windows.
  const StalledRun bounded = run_with_a_stalled_subscriber(100, true);
  if (!kSanitized) {
    EXPECT_LT(bounded.rss_growth_kib, static_cast<long>(bounded.queue_kib) + 8 * 1024) << "KiB";
  }
  // Negative control: without the bound (--pub-hwm 1000000) the same measurement sees the node
  // grow by a good part of the backlog, so the check above can fail.
  const StalledRun unbounded = run_with_a_stalled_subscriber(1000000, false);
  std::printf("negative control, --pub-hwm 1000000: node grew %ld KiB over 10 s (backlog %.0f KiB)\n",
              unbounded.rss_growth_kib, unbounded.backlog_kib);
  if (!kSanitized) {
    EXPECT_GT(unbounded.rss_growth_kib, static_cast<long>(unbounded.backlog_kib / 3)) << "KiB";
  }
}

}  // namespace
}  // namespace stylecast
