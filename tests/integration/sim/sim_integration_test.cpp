// Multi-process tests of stylecast-sim: each test starts build/bin/stylecast-sim on a free
// port (--pub tcp://127.0.0.1:* --endpoint-file), subscribes to it and checks what arrives.
// Waits are polls against deadlines; the child is killed by its guard if a test fails early.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "sim_test_files.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "test_support.hpp"

namespace stylecast::sim {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using transport::DecodeError;
using transport::DecodeFailure;
using transport::Envelope;

const std::filesystem::path kSim = std::filesystem::path(STYLECAST_BIN_DIR) / "stylecast-sim";

std::filesystem::path bandai(const std::string& name) { return ::stylecast::test::data_dir() / "bandai2" / name; }
std::filesystem::path h36m(const std::string& name) { return ::stylecast::test::data_dir() / "h36m" / name; }

const std::string kWalk = "dataset-2_walk_normal_001.bvh";
const std::string kElderly = "dataset-2_walk_elderly_002.bvh";
const std::string kH36mWalking = "S5/walking_1.txt";

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using ::stylecast::sim::test::TempDir;
using ::stylecast::sim::test::write_text;

// One stylecast-sim process with its output files in a temporary directory.
class SimRun {
 public:
  explicit SimRun(std::vector<std::string> args) {
    std::vector<std::string> argv = {kSim.string()};
    argv.insert(argv.end(), args.begin(), args.end());
    for (const std::string& a : {std::string("--pub"), std::string("tcp://127.0.0.1:*"), std::string("--endpoint-file"),
                                 (dir_ / "endpoint").string(), std::string("--summary-json"),
                                 (dir_ / "summary.json").string(), std::string("--fault-log"),
                                 (dir_ / "faults.jsonl").string()})
      argv.push_back(a);
    process_ = std::make_unique<::stylecast::test::ChildProcess>(argv, dir_ / "stdout.txt", dir_ / "stderr.txt");
  }

  const TempDir& dir() const { return dir_; }
  ::stylecast::test::ChildProcess& process() { return *process_; }

  /// The bound endpoint, once the sim has written it; "" when it exited or took too long.
  std::string wait_for_endpoint(std::chrono::milliseconds timeout = 15s) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      if (std::filesystem::exists(dir_ / "endpoint")) {
        std::string text = read_text(dir_ / "endpoint");
        while (!text.empty() && (text.back() == '\n' || text.back() == '\r')) text.pop_back();
        started_at_ = Clock::now();
        return text;
      }
      if (process_->wait_for_exit(0ms)) return "";
      std::this_thread::sleep_for(5ms);
    }
    return "";
  }

  Clock::time_point started_at() const { return started_at_; }
  std::string stderr_text() const { return read_text(dir_ / "stderr.txt"); }
  nlohmann::json summary() const { return nlohmann::json::parse(read_text(dir_ / "summary.json")); }
  std::vector<nlohmann::json> fault_log() const {
    std::vector<nlohmann::json> records;
    std::ifstream in(dir_ / "faults.jsonl");
    for (std::string line; std::getline(in, line);)
      if (!line.empty()) records.push_back(nlohmann::json::parse(line));
    return records;
  }

 private:
  TempDir dir_;
  std::unique_ptr<::stylecast::test::ChildProcess> process_;
  Clock::time_point started_at_;
};

struct Arrival {
  Clock::time_point at;
  Result<Envelope, DecodeFailure> message;
};

const msgs::PoseFrame* pose_of(const Arrival& a) {
  return a.message ? std::get_if<msgs::PoseFrame>(&a.message->message) : nullptr;
}

// Receives until `until` returns true or the deadline passes.
template <typename Until>
std::vector<Arrival> collect(transport::Subscriber& subscriber, Clock::time_point deadline, Until until) {
  std::vector<Arrival> arrivals;
  while (Clock::now() < deadline && !until(arrivals)) {
    auto received = subscriber.receive(20ms);
    if (received) arrivals.push_back(Arrival{Clock::now(), std::move(*received)});
  }
  return arrivals;
}

// Receives until the sim has exited (and its last messages are in), at most `timeout`.
std::vector<Arrival> collect_until_exit(transport::Subscriber& subscriber, SimRun& sim, std::chrono::seconds timeout) {
  std::vector<Arrival> arrivals;
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    auto received = subscriber.receive(20ms);
    if (received) {
      arrivals.push_back(Arrival{Clock::now(), std::move(*received)});
    } else if (sim.process().wait_for_exit(0ms)) {
      break;
    }
  }
  while (auto received = subscriber.receive(100ms)) arrivals.push_back(Arrival{Clock::now(), std::move(*received)});
  return arrivals;
}

// Decoded pose frames of one subject, in arrival order.
std::vector<std::pair<Clock::time_point, msgs::PoseFrame>> poses(const std::vector<Arrival>& arrivals,
                                                                 const std::string& subject) {
  std::vector<std::pair<Clock::time_point, msgs::PoseFrame>> out;
  for (const Arrival& a : arrivals)
    if (const msgs::PoseFrame* p = pose_of(a); p && p->header().subject_id() == subject) out.emplace_back(a.at, *p);
  return out;
}

double seconds(Clock::duration d) { return std::chrono::duration<double>(d).count(); }
double seconds(const google::protobuf::Timestamp& t) { return static_cast<double>(t.seconds()) + t.nanos() * 1e-9; }

// Least-squares slope of arrival time (s) over frame index: the real frame period.
double fitted_period_s(const std::vector<std::pair<Clock::time_point, msgs::PoseFrame>>& frames) {
  const auto t0 = frames.front().first;
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  const double n = static_cast<double>(frames.size());
  for (const auto& [at, frame] : frames) {
    const double x = static_cast<double>(frame.frame_index());
    const double y = seconds(at - t0);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
  }
  return (n * sxy - sx * sy) / (n * sxx - sx * sx);
}

// Fault-log records of one kind and subject, by sequence.
std::map<std::uint64_t, nlohmann::json> faults_of(const std::vector<nlohmann::json>& log, const std::string& fault,
                                                  const std::string& subject) {
  std::map<std::uint64_t, nlohmann::json> out;
  for (const nlohmann::json& r : log)
    if (r.at("fault") == fault && r.value("subject", "") == subject) out[r.value("sequence", 0ull)] = r;
  return out;
}

std::set<std::uint64_t> in_range(const std::map<std::uint64_t, nlohmann::json>& records, std::uint64_t lo,
                                 std::uint64_t hi) {
  std::set<std::uint64_t> out;
  for (const auto& [sequence, r] : records)
    if (sequence >= lo && sequence <= hi) out.insert(sequence);
  return out;
}

std::unique_ptr<transport::Subscriber> subscribe(transport::Context& context, const std::string& endpoint,
                                                 const std::vector<std::string>& prefixes) {
  auto subscriber = std::make_unique<transport::Subscriber>(context);
  subscriber->connect(endpoint);
  for (const std::string& p : prefixes) subscriber->subscribe_prefix(p);
  return subscriber;
}

// ---------------------------------------------------------------------------------------

TEST(SimIntegration, FramesOfEverySubjectArriveInOrderAtTheirFileRate) {
  STYLECAST_REQUIRE_DATA("bandai2");
  STYLECAST_REQUIRE_DATA("h36m");
  SimRun sim({"--bvh", bandai(kWalk).string(), "--h36m", h36m(kH36mWalking).string(), "--loop", "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"pose/", "skeleton/"});

  const auto deadline = Clock::now() + 6s;
  Clock::time_point first_pose{};
  const auto arrivals = collect(*subscriber, deadline, [&](const std::vector<Arrival>& got) {
    if (first_pose == Clock::time_point{})
      for (const Arrival& a : got)
        if (pose_of(a)) first_pose = a.at;
    return first_pose != Clock::time_point{} && Clock::now() - first_pose > 2500ms;
  });

  std::map<std::string, double> frame_time_s;
  for (const Arrival& a : arrivals) {
    ASSERT_TRUE(a.message) << a.message.error().message;
    if (const auto* s = std::get_if<msgs::Skeleton>(&a.message->message))
      frame_time_s[s->header().subject_id()] = s->frame_time_s();
  }
  ASSERT_EQ(frame_time_s.size(), 2u);
  EXPECT_NEAR(frame_time_s.at("walking_1"), 0.04, 1e-12);  // H3.6M at the benchmark's 25 fps

  for (const auto& [subject, frame_time] : frame_time_s) {
    SCOPED_TRACE(subject);
    const auto frames = poses(arrivals, subject);
    ASSERT_GT(frames.size(), 50u);
    for (std::size_t i = 1; i < frames.size(); ++i) {
      const msgs::PoseFrame& a = frames[i - 1].second;
      const msgs::PoseFrame& b = frames[i].second;
      ASSERT_EQ(b.frame_index(), a.frame_index() + 1);
      ASSERT_EQ(b.header().sequence(), a.header().sequence() + 1);
      // Capture times are the deadlines: exactly one frame time apart (Timestamp rounding).
      EXPECT_NEAR(seconds(b.header().capture_time()) - seconds(a.header().capture_time()), frame_time, 2e-6);
    }
    const double period = fitted_period_s(frames);
    EXPECT_NEAR(period / frame_time, 1.0, 0.03) << "measured " << 1.0 / period << " fps over "
                                                 << seconds(frames.back().first - frames.front().first) << " s";
  }
}

TEST(SimIntegration, LateJoinerGetsTheSkeletonWithinOneSecond) {
  STYLECAST_REQUIRE_DATA("bandai2");
  SimRun sim({"--bvh", bandai(kWalk).string(), "--subject", "walker", "--loop", "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  // Join 2 s after the start: the skeleton's first publication is long gone.
  std::this_thread::sleep_until(sim.started_at() + 2s);
  transport::Context context;
  const auto joined = Clock::now();
  auto subscriber = subscribe(context, endpoint, {"skeleton/walker", "pose/walker"});
  const auto arrivals = collect(*subscriber, joined + 3s, [](const std::vector<Arrival>& got) {
    return std::any_of(got.begin(), got.end(), [](const Arrival& a) {
      return a.message && std::holds_alternative<msgs::Skeleton>(a.message->message);
    });
  });
  const auto skeleton = std::find_if(arrivals.begin(), arrivals.end(), [](const Arrival& a) {
    return a.message && std::holds_alternative<msgs::Skeleton>(a.message->message);
  });
  ASSERT_NE(skeleton, arrivals.end()) << "no skeleton within 3 s of joining";
  EXPECT_LT(seconds(skeleton->at - joined), 1.0);
  const auto& message = std::get<msgs::Skeleton>(skeleton->message->message);
  EXPECT_EQ(message.joints_size(), 22);
  EXPECT_EQ(message.header().sequence(), 1u) << "a re-send of the first publication, not a new skeleton";
  for (const auto& [at, frame] : poses(arrivals, "walker")) EXPECT_EQ(frame.skeleton_id(), message.stable_id());
}

TEST(SimIntegration, DropsDuplicatesAndReordersShowInTheSequenceNumbers) {
  STYLECAST_REQUIRE_DATA("h36m");
  SimRun sim({"--h36m", h36m(kH36mWalking).string(), "--h36m-fps", "50", "--rate", "2", "--subject", "actor",
              "--duration", "2.5", "--drop", "0.05", "--duplicate", "0.05", "--reorder", "0.05", "--seed", "7",
              "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"pose/"});
  const auto arrivals = collect_until_exit(*subscriber, sim, 10s);
  ASSERT_EQ(sim.process().wait_for_exit(5s), 0) << sim.stderr_text();

  std::vector<std::uint64_t> sequences;
  for (const auto& [at, frame] : poses(arrivals, "actor")) sequences.push_back(frame.header().sequence());
  ASSERT_GT(sequences.size(), 150u);
  // The subscriber joins after the first frames; a swap can straddle the ends of what it saw.
  const std::uint64_t lo = sequences.front() + 2;
  const std::uint64_t hi = *std::max_element(sequences.begin(), sequences.end()) - 2;

  std::set<std::uint64_t> missing, repeated, late;
  std::map<std::uint64_t, int> seen;
  for (std::size_t i = 0; i < sequences.size(); ++i) {
    const std::uint64_t s = sequences[i];
    if (s < lo || s > hi) continue;
    if (++seen[s] > 1) repeated.insert(s);
    else if (i > 0 && s < sequences[i - 1]) late.insert(s);
  }
  for (std::uint64_t s = lo; s <= hi; ++s)
    if (!seen.count(s)) missing.insert(s);

  const auto log = sim.fault_log();
  EXPECT_EQ(missing, in_range(faults_of(log, "drop", "actor"), lo, hi));
  EXPECT_EQ(repeated, in_range(faults_of(log, "duplicate", "actor"), lo, hi));
  EXPECT_EQ(late, in_range(faults_of(log, "reorder", "actor"), lo, hi));
  EXPECT_FALSE(missing.empty());
  EXPECT_FALSE(repeated.empty());
  EXPECT_FALSE(late.empty());

  // The summary counts the whole run, the log has one line per fault: they agree.
  const nlohmann::json summary = sim.summary();
  EXPECT_EQ(summary.at("end"), "duration");
  for (const std::string fault : {"drop", "duplicate", "reorder"})
    EXPECT_EQ(summary.at("faults").at(fault).get<std::size_t>(), faults_of(log, fault, "actor").size()) << fault;
  EXPECT_EQ(summary.at("pose_messages").get<std::uint64_t>(),
            summary.at("frames").get<std::uint64_t>() - summary.at("faults").at("drop").get<std::uint64_t>() +
                summary.at("faults").at("duplicate").get<std::uint64_t>());
  EXPECT_NE(sim.stderr_text().find("drop " + std::to_string(summary.at("faults").at("drop").get<int>())),
            std::string::npos)
      << "the summary line reports the counts: " << sim.stderr_text();
}

TEST(SimIntegration, CorruptFramesAreRejectedByTheDecoderWithTheirReason) {
  STYLECAST_REQUIRE_DATA("h36m");
  SimRun sim({"--h36m", h36m(kH36mWalking).string(), "--h36m-fps", "50", "--rate", "2", "--subject", "actor",
              "--duration", "2.5", "--nan", "0.05", "--truncate", "0.05", "--garbage", "0.05", "--seed", "11",
              "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"pose/"});
  const auto arrivals = collect_until_exit(*subscriber, sim, 10s);
  ASSERT_EQ(sim.process().wait_for_exit(5s), 0) << sim.stderr_text();

  // Nothing is dropped or reordered here, so a rejected message holds the sequence after the
  // previous one: that names the frame, and the fault log says what was done to it.
  std::map<std::uint64_t, std::optional<DecodeFailure>> outcome;
  std::optional<std::uint64_t> previous;
  for (const Arrival& a : arrivals) {
    if (const msgs::PoseFrame* frame = pose_of(a)) {
      previous = frame->header().sequence();
      outcome[*previous] = std::nullopt;
    } else if (!a.message && previous) {
      outcome[++*previous] = a.message.error();
    }
  }
  ASSERT_GT(outcome.size(), 150u);
  const std::uint64_t lo = outcome.begin()->first + 1;
  const std::uint64_t hi = outcome.rbegin()->first;
  const auto log = sim.fault_log();
  const auto nan = faults_of(log, "nan", "actor");
  const auto truncated = faults_of(log, "truncate", "actor");
  const auto garbage = faults_of(log, "garbage", "actor");
  int checked = 0;
  for (std::uint64_t s = lo; s <= hi; ++s) {
    SCOPED_TRACE("sequence " + std::to_string(s));
    ASSERT_TRUE(outcome.count(s)) << "sequence missing: nothing may be lost without --drop";
    const std::optional<DecodeFailure>& failure = outcome.at(s);
    if (nan.count(s)) {
      ASSERT_TRUE(failure);
      EXPECT_EQ(failure->error, DecodeError::kNonFinite) << failure->message;
      EXPECT_NE(failure->message.find(nan.at(s).at("detail").get<std::string>() + " is nan"), std::string::npos)
          << failure->message;
      ++checked;
    } else if (garbage.count(s)) {
      ASSERT_TRUE(failure);
      EXPECT_EQ(failure->error, DecodeError::kUnparsable) << failure->message;
      ++checked;
    } else if (truncated.count(s)) {
      ASSERT_TRUE(failure);
      EXPECT_TRUE(failure->error == DecodeError::kUnparsable || failure->error == DecodeError::kSizeMismatch ||
                  failure->error == DecodeError::kMissingField)
          << failure->message;
      ++checked;
    } else {
      EXPECT_FALSE(failure) << failure->message;
    }
  }
  EXPECT_GE(checked, 10);
  EXPECT_FALSE(in_range(nan, lo, hi).empty());
  EXPECT_FALSE(in_range(truncated, lo, hi).empty());
  EXPECT_FALSE(in_range(garbage, lo, hi).empty());
}

TEST(SimIntegration, PauseShowsAsAGapInTimeAndFrameIndexButNotInSequence) {
  STYLECAST_REQUIRE_DATA("bandai2");
  SimRun sim({"--bvh", bandai(kWalk).string(), "--subject", "walker", "--duration", "1.8", "--pause-every", "1.0",
              "--pause-for", "0.4", "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"pose/"});
  const auto arrivals = collect_until_exit(*subscriber, sim, 10s);
  ASSERT_EQ(sim.process().wait_for_exit(5s), 0) << sim.stderr_text();

  const auto frames = poses(arrivals, "walker");
  ASSERT_GT(frames.size(), 20u);
  int gaps = 0;
  for (std::size_t i = 1; i < frames.size(); ++i) {
    const msgs::PoseFrame& a = frames[i - 1].second;
    const msgs::PoseFrame& b = frames[i].second;
    ASSERT_EQ(b.header().sequence(), a.header().sequence() + 1) << "a freeze is not a loss";
    if (b.frame_index() == a.frame_index() + 1) continue;
    ++gaps;
    const double gap_s = seconds(b.header().capture_time()) - seconds(a.header().capture_time());
    // The last frame before the freeze is due up to one frame time before it starts, the first
    // after it up to one frame time after it ends.
    EXPECT_GT(gap_s, 0.4);
    EXPECT_LT(gap_s, 0.4 + 2.0 / 30);
    EXPECT_NEAR(seconds(frames[i].first - frames[i - 1].first), gap_s, 0.2);  // and arrives that much later
    const auto log = sim.fault_log();
    const auto skipped = std::find_if(log.begin(), log.end(), [](const nlohmann::json& r) { return r.at("fault") == "skipped"; });
    ASSERT_NE(skipped, log.end());
    EXPECT_EQ(skipped->at("frame_index").get<std::uint64_t>(), a.frame_index() + 1);
    EXPECT_EQ(skipped->at("frames").get<std::uint64_t>(), b.frame_index() - a.frame_index() - 1);
  }
  EXPECT_EQ(gaps, 1);
  EXPECT_EQ(sim.summary().at("faults").at("pause"), 1);
}

TEST(SimIntegration, JitterDelaysFramesWithoutReorderingThem) {
  STYLECAST_REQUIRE_DATA("bandai2");
  SimRun sim({"--bvh", bandai(kWalk).string(), "--subject", "walker", "--duration", "1.5", "--jitter-ms", "20",
              "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"pose/"});
  const auto arrivals = collect_until_exit(*subscriber, sim, 10s);
  ASSERT_EQ(sim.process().wait_for_exit(5s), 0) << sim.stderr_text();

  const auto frames = poses(arrivals, "walker");
  ASSERT_GT(frames.size(), 20u);
  double max_delay_ms = 0.0;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const msgs::Header& h = frames[i].second.header();
    const double delay_ms = (seconds(h.publish_time()) - seconds(h.capture_time())) * 1e3;
    EXPECT_GE(delay_ms, -0.5);
    EXPECT_LT(delay_ms, 20.0 + 250.0) << "jitter plus generous slack for a loaded machine";
    max_delay_ms = std::max(max_delay_ms, delay_ms);
    if (i > 0) {
      EXPECT_EQ(h.sequence(), frames[i - 1].second.header().sequence() + 1);
    }
  }
  EXPECT_GT(max_delay_ms, 5.0) << "jitter must be visible as publish_time - capture_time";
  EXPECT_GT(sim.summary().at("faults").at("jitter").get<int>(), 20);
}

TEST(SimIntegration, ScenarioSwitchesStylesAtTheirTimes) {
  STYLECAST_REQUIRE_DATA("bandai2");
  TempDir dir;
  // Paths relative to the scenario file, as users write them.
  const std::string walk = std::filesystem::relative(bandai(kWalk), dir.path()).string();
  const std::string elderly = std::filesystem::relative(bandai(kElderly), dir.path()).string();
  write_text(dir / "scenario.yaml",
             "subjects:\n"
             "  walker: {bvh: " + walk + ", loop: true}\n"
             "events:\n"
             "  - {at: 0.3, subject: walker, style_demo: {bvh: " + elderly + ", from: 0, to: 60}}\n"
             "  - {at: 0.6, subject: walker, style_preset: elderly}\n"
             "  - {at: 0.9, subject: walker, style_clear: true}\n");
  SimRun sim({"--scenario", (dir / "scenario.yaml").string(), "--duration", "1.3", "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"style/", "skeleton/"});
  const auto arrivals = collect_until_exit(*subscriber, sim, 10s);
  ASSERT_EQ(sim.process().wait_for_exit(5s), 0) << sim.stderr_text();

  std::uint64_t skeleton_id = 0;
  std::vector<std::pair<double, msgs::StyleDemo>> styles;  // new sequences only, with arrival time
  for (const Arrival& a : arrivals) {
    ASSERT_TRUE(a.message) << a.message.error().message;
    if (const auto* s = std::get_if<msgs::Skeleton>(&a.message->message)) skeleton_id = s->stable_id();
    if (const auto* demo = std::get_if<msgs::StyleDemo>(&a.message->message))
      if (styles.empty() || demo->header().sequence() != styles.back().second.header().sequence())
        styles.emplace_back(seconds(a.at - sim.started_at()), *demo);
  }
  ASSERT_EQ(styles.size(), 3u);
  EXPECT_EQ(styles[0].second.header().sequence(), 1u);
  ASSERT_TRUE(styles[0].second.has_demonstration());
  EXPECT_EQ(styles[0].second.demonstration().frame_count(), 60u);
  EXPECT_EQ(styles[0].second.demonstration().skeleton_id(), skeleton_id);
  EXPECT_EQ(styles[0].second.style_name(), "dataset-2_walk_elderly_002");
  EXPECT_EQ(styles[1].second.preset(), "elderly");
  EXPECT_TRUE(styles[2].second.has_clear());
  // At their times: capture_time is the event's deadline (exact), arrival follows it.
  auto capture_s = [&](int i) { return seconds(styles[i].second.header().capture_time()); };
  EXPECT_NEAR(capture_s(1) - capture_s(0), 0.3, 1e-6);
  EXPECT_NEAR(capture_s(2) - capture_s(1), 0.3, 1e-6);
  EXPECT_NEAR(styles[2].first - styles[0].first, 0.6, 0.25);
}

TEST(SimIntegration, BadInputsExitWithOneNamingFileAndLine) {
  TempDir dir;
  write_text(dir / "bad.bvh",
             "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation "
             "Xrotation Yrotation\n\tEnd Site\n\t{\n\t\tOFFSET 0 1 0\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: "
             "0.033333\n0 0 0 0 0 0\n0 0 0 0 0\n");
  write_text(dir / "scenario.yaml", "subjects:\n  walker:\n    bvh: bad.bvh\n    loops: true\n");
  struct Case {
    std::vector<std::string> args;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {{"--bvh", (dir / "absent.bvh").string()}, (dir / "absent.bvh").string() + ": no such file"},
      {{"--bvh", (dir / "bad.bvh").string()}, (dir / "bad.bvh").string() + ":15:"},
      {{"--scenario", (dir / "scenario.yaml").string()}, (dir / "scenario.yaml").string() + ":4: unknown key 'loops'"},
  };
  std::vector<Case> all = cases;
  if (std::filesystem::exists(bandai(kWalk)) && std::filesystem::exists(h36m(kH36mWalking)))
    all.push_back({{"--bvh", bandai(kWalk).string(), "--style-demo", h36m(kH36mWalking).string() + ":0:50"},
                   "--style-demo " + h36m(kH36mWalking).string() + ":0:50: style demo"});
  for (const Case& c : all) {
    SCOPED_TRACE(c.expected);
    SimRun sim(c.args);
    EXPECT_EQ(sim.process().wait_for_exit(10s), 1);
    EXPECT_NE(sim.stderr_text().find(c.expected), std::string::npos) << sim.stderr_text();
  }
}

TEST(SimIntegration, ExitsCleanlyOnSigintAndSigterm) {
  STYLECAST_REQUIRE_DATA("bandai2");
  for (const int signal_number : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(signal_number);
    SimRun sim({"--bvh", bandai(kWalk).string(), "--subject", "walker", "--loop"});
    const std::string endpoint = sim.wait_for_endpoint();
    ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
    transport::Context context;
    auto subscriber = subscribe(context, endpoint, {"pose/"});
    const auto arrivals =
        collect(*subscriber, Clock::now() + 5s, [](const std::vector<Arrival>& got) { return !got.empty(); });
    ASSERT_FALSE(arrivals.empty()) << "the sim is not publishing";
    sim.process().send_signal(signal_number);
    EXPECT_EQ(sim.process().wait_for_exit(3s), 0);
    EXPECT_NE(sim.stderr_text().find("done (signal)"), std::string::npos) << sim.stderr_text();
    EXPECT_EQ(sim.summary().at("end"), "signal");
  }
}

// The drift of the replay against the wall clock, from a subscriber: the frame index at
// arrival stays within one frame of the wall-clock frame position, and the fitted frame rate
// is the file's. Ten seconds in CI; the minute by hand:
//   build/bin/test_sim_integration --gtest_also_run_disabled_tests --gtest_filter='*Drift*'
void expect_no_drift(int seconds_to_run) {
  STYLECAST_REQUIRE_DATA("bandai2");
  SimRun sim({"--bvh", bandai(kWalk).string(), "--subject", "walker", "--loop", "--duration",
              std::to_string(seconds_to_run + 1), "--quiet"});
  const std::string endpoint = sim.wait_for_endpoint();
  ASSERT_FALSE(endpoint.empty()) << sim.stderr_text();
  transport::Context context;
  auto subscriber = subscribe(context, endpoint, {"pose/"});
  const auto arrivals = collect_until_exit(*subscriber, sim, std::chrono::seconds(seconds_to_run + 10));
  const auto frames = poses(arrivals, "walker");
  const double frame_time = 0.0333333;  // the file's Frame Time
  ASSERT_GT(frames.size(), static_cast<std::size_t>(seconds_to_run / frame_time * 0.9));
  const auto& [t0, first] = frames.front();
  std::vector<double> errors;  // |wall-clock frame position at arrival - frame index|, from the first frame
  for (const auto& [at, frame] : frames)
    errors.push_back(
        std::abs(seconds(at - t0) / frame_time - static_cast<double>(frame.frame_index() - first.frame_index())));
  std::sort(errors.begin(), errors.end());
  const double worst = errors.back();
  const double p99 = errors[errors.size() * 99 / 100];
  const auto& [t_last, last] = frames.back();
  const double final_error =
      seconds(t_last - t0) / frame_time - static_cast<double>(last.frame_index() - first.frame_index());
  const double fitted_fps = 1.0 / fitted_period_s(frames);
  std::cout << "frames " << frames.size() << " over " << seconds(t_last - t0) << " s; frame index vs wall clock at "
            << "the end: " << final_error << " frames (" << final_error * frame_time * 1e3 << " ms); worst "
            << worst << " frames, p99 " << p99 << ", median " << errors[errors.size() / 2] << "; fitted rate "
            << fitted_fps << " fps (file " << 1.0 / frame_time << ")\n"
            << "sim summary: " << sim.summary().dump() << "\n";
  EXPECT_LT(std::abs(final_error), 1.0);
  EXPECT_NEAR(fitted_fps * frame_time, 1.0, 1e-3);  // within 0.1 % of the file's rate
}

TEST(SimIntegration, NoDriftAfterTenSeconds) { expect_no_drift(10); }

TEST(SimIntegration, DISABLED_DriftAfterSixtySeconds) { expect_no_drift(60); }

}  // namespace
}  // namespace stylecast::sim
