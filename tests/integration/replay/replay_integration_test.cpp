// Replay tests: real recordings the shipped models never trained on, replayed live by
// stylecast-sim through stylecast-node, with a subscriber in the test that sees both the pose
// stream and the predictions.
//   1. Bandai-Namco test takes: every subject gets windows, none late, the node beats
//      zero-velocity (eval::LiveScorer, the logic of `stylecast topic score`).
//   2. H3.6M S5 walking: the node's windows equal the offline MotionModel's predictions on
//      the same frames (the node and the offline code compute the same thing).
//   3. A style demonstration mid-stream changes the windows from then on, and only then,
//      and the predicted walking speed moves toward the demonstration's.
//   4. Restarts: a simulator killed and restarted on the same endpoint, a node killed and
//      replaced; the survivors carry on.
// Child processes are ChildProcess (SIGKILLed and reaped by the destructor, also when an
// assertion returns early); free ports via tcp://127.0.0.1:* and --endpoint-file; deadlines,
// not sleeps. Skipped when the data or the models are absent.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "child_process.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/eval/live_score.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/motion_model.hpp"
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

const fs::path kH36mWalking = kData / "h36m" / "S5" / "walking_1.txt";
const fs::path kH36mModel = kModels / "h36m";

#define SKIP_UNLESS_EXISTS(path)                                              \
  do {                                                                        \
    if (!fs::exists(path)) GTEST_SKIP() << "absent: " << (path).string();     \
  } while (0)

// A scratch directory per test, with this suite's prefix.

double ms_between(const google::protobuf::Timestamp& later, const google::protobuf::Timestamp& earlier) {
  return std::chrono::duration<double, std::milli>(tr::to_system_time(later) - tr::to_system_time(earlier)).count();
}

/// Test takes (held out of the shipped model's training) of bandai2, by content and style.
std::vector<data::Take> test_takes(const std::string& content, const std::string& style) {
  std::vector<data::Take> out;
  for (const data::Take& t : data::split_takes(data::list_takes(kBandai)).test)
    if (t.labels.count("content") && t.labels.at("content") == content && t.labels.count("style") &&
        t.labels.at("style") == style)
      out.push_back(t);
  return out;
}

/// Processes of one test, each with its own files in one directory.
class Procs {
 public:
  /// stylecast-sim; returns its bound endpoint (throws when it did not start).
  std::string start_sim(const std::string& tag, std::vector<std::string> args, const std::string& pub = "tcp://127.0.0.1:*") {
    std::vector<std::string> a = {(kBin / "stylecast-sim").string(), "--pub", pub, "--endpoint-file",
                                  (dir.path() / (tag + ".ep")).string(), "--quiet",
                                  // ends by itself should the test process be killed before its destructors run
                                  "--duration", "90"};
    a.insert(a.end(), args.begin(), args.end());
    auto& p = procs[tag];
    p.reset();
    fs::remove(dir.path() / (tag + ".ep"));
    p = std::make_unique<test::ChildProcess>(a, dir.path() / (tag + ".out"), dir.path() / (tag + ".err"));
    const std::string ep = wait_endpoint(dir.path() / (tag + ".ep"), *p, 10s);
    if (ep.empty()) throw std::runtime_error(tag + " did not start: " + log(tag));
    return ep;
  }
  /// stylecast-node subscribed to `sub`; returns its bound endpoint.
  std::string start_node(const std::string& tag, const std::string& sub, const fs::path& model,
                         std::vector<std::string> args, const std::string& pub = "tcp://127.0.0.1:*") {
    std::vector<std::string> a = {(kBin / "stylecast-node").string(), "--sub", sub, "--pub", pub,
                                  "--endpoint-file", (dir.path() / (tag + ".ep")).string(), "--model",
                                  model.string(), "--name", tag, "--status-period", "0.25", "--log-period", "0"};
    a.insert(a.end(), args.begin(), args.end());
    auto& p = procs[tag];
    p.reset();
    fs::remove(dir.path() / (tag + ".ep"));
    p = std::make_unique<test::ChildProcess>(a, dir.path() / (tag + ".out"), dir.path() / (tag + ".err"));
    const std::string ep = wait_endpoint(dir.path() / (tag + ".ep"), *p, 20s);
    if (ep.empty()) throw std::runtime_error(tag + " did not start: " + log(tag));
    return ep;
  }
  test::ChildProcess& operator[](const std::string& tag) { return *procs.at(tag); }
  std::string log(const std::string& tag) const { return read_text(dir.path() / (tag + ".err")); }

  TempDir dir;
  std::map<std::string, std::unique_ptr<test::ChildProcess>> procs;
};

/// What the test received: pose frames and skeletons (from simulators), windows and statuses
/// (from nodes), with their receive times.
struct Received {
  struct Pose {
    msgs::PoseFrame msg;
    Clock::time_point at;
  };
  struct Window {
    msgs::PredictedWindow msg;
    Clock::time_point at;
  };
  std::map<std::string, msgs::Skeleton> skeletons;
  std::map<std::string, std::vector<Pose>> poses;
  std::map<std::string, std::vector<Window>> windows;  // by subject, both nodes mixed (publisher_id)
  std::map<std::string, msgs::NodeStatus> status;      // by node name
  std::vector<std::string> rejected;
};

class Listener {
 public:
  Listener() {
    tr::SocketOptions o;
    o.receive_high_water_mark = 100000;
    sub.emplace(context, o);
    for (const char* p : {"pose/", "skeleton/", "prediction/", "status/"}) sub->subscribe_prefix(p);
  }
  void connect(const std::string& ep) { sub->connect(ep); }

  /// Receives until `done` or the deadline; `on_message` sees every message as it comes.
  bool receive_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      auto r = sub->receive(20ms);
      if (r && !*r) got.rejected.push_back(r->error().message);
      if (r && *r) {
        const Clock::time_point t = Clock::now();
        const tr::Envelope& env = **r;
        if (auto* p = std::get_if<msgs::PoseFrame>(&env.message)) got.poses[env.topic.name].push_back({*p, t});
        if (auto* k = std::get_if<msgs::Skeleton>(&env.message)) got.skeletons[env.topic.name] = *k;
        if (auto* w = std::get_if<msgs::PredictedWindow>(&env.message)) got.windows[env.topic.name].push_back({*w, t});
        if (auto* s = std::get_if<msgs::NodeStatus>(&env.message)) got.status[s->header().publisher_id()] = *s;
        if (on_message) on_message(env, t);
      }
      if (done()) return true;
    }
    return done();
  }
  void receive_for(std::chrono::milliseconds d) {
    receive_until([] { return false; }, d);
  }

  const msgs::SubjectStatus* subject_status(const std::string& node, const std::string& subject) const {
    auto it = got.status.find(node);
    if (it == got.status.end()) return nullptr;
    for (const auto& s : it->second.subjects())
      if (s.subject_id() == subject) return &s;
    return nullptr;
  }

  tr::Context context;
  std::optional<tr::Subscriber> sub;
  Received got;
  std::function<void(const tr::Envelope&, Clock::time_point)> on_message;
};

/// A stream's decoding state (skeleton, layout, units), from its Skeleton message.
struct Stream {
  kinematics::Skeleton skeleton;
  tr::PoseLayout layout;
  double mm_per_unit = 1.0;
  double frame_time_s = 0.0;
};
std::optional<Stream> stream_of(const msgs::Skeleton& msg) {
  auto k = tr::skeleton_from_msg(msg);
  if (!k) return std::nullopt;
  Stream s;
  s.mm_per_unit = kinematics::millimetres_per_unit(k->length_unit);
  s.layout = tr::PoseLayout::of(*k);
  s.frame_time_s = msg.frame_time_s();
  s.skeleton = std::move(*k);
  return s;
}

double max_abs_diff(const msgs::PredictedWindow& a, const msgs::PredictedWindow& b) {
  if (a.joint_positions_size() != b.joint_positions_size()) return 1e30;
  double d = 0;
  for (int i = 0; i < a.joint_positions_size(); ++i) d = std::max(d, std::abs(a.joint_positions(i) - b.joint_positions(i)));
  return d;
}

// ---------------------------------------------------------------------------------------
// 1. Bandai-Namco test takes through sim -> node, scored live.

TEST(ReplayIntegration, BandaiTestTakesAreServedInTimeAndBeatZeroVelocity) {
  SKIP_UNLESS_EXISTS(kBandai);
  SKIP_UNLESS_EXISTS(kModel / "weights.pt");
  std::vector<std::string> takes;
  for (const char* style : {"normal", "elderly", "active"}) {
    const auto t = test_takes("walk", style);
    ASSERT_FALSE(t.empty()) << "no test take of walk/" << style;
    takes.push_back(t.front().path.string());
  }
  Procs procs;
  Listener in;
  std::vector<std::string> sim_args = {"--bvh"};
  sim_args.insert(sim_args.end(), takes.begin(), takes.end());
  sim_args.push_back("--loop");
  const std::string sim_ep = procs.start_sim("sim", sim_args);
  in.connect(sim_ep);
  const std::string node_ep = procs.start_node("node", sim_ep, kModel, {"--stride", "10"});
  in.connect(node_ep);

  // The scorer, fed as `stylecast topic score` feeds it (FK of the real poses, mm).
  eval::LiveScorer scorer;
  std::map<std::string, Stream> streams;
  int late = 0, windows = 0, undecodable = 0;
  double max_latency_ms = 0, max_lead_violation_ms = -1e9;
  in.on_message = [&](const tr::Envelope& env, Clock::time_point t) {
    const std::string& subject = env.topic.name;
    if (const auto* k = std::get_if<msgs::Skeleton>(&env.message)) {
      if (!streams.count(subject))
        if (auto s = stream_of(*k)) streams[subject] = std::move(*s);
    } else if (const auto* p = std::get_if<msgs::PoseFrame>(&env.message)) {
      auto it = streams.find(subject);
      if (it == streams.end()) return;
      auto pose = tr::pose_from_msg(it->second.layout, *p);
      if (!pose) return void(++undecodable);
      eval::ObservedFrame f;
      f.frame_index = p->frame_index();
      f.frame_time_s = it->second.frame_time_s;
      f.positions_mm = kinematics::forward_kinematics(it->second.skeleton, *pose) * it->second.mm_per_unit;
      scorer.add_observed(subject, std::move(f), t);
    } else if (const auto* w = std::get_if<msgs::PredictedWindow>(&env.message)) {
      auto it = streams.find(subject);
      if (it == streams.end()) return;
      auto wp = tr::window_from_msg(it->second.layout, *w);
      if (!wp) return void(++undecodable);
      ++windows;
      // Late: published at or after the time its first predicted frame is due.
      const double lead_violation = ms_between(w->header().publish_time(), w->first_frame_time());
      max_lead_violation_ms = std::max(max_lead_violation_ms, lead_violation);
      if (lead_violation >= 0) ++late;
      eval::PredictionSample s;
      s.first_frame_index = w->first_frame_index();
      s.frame_time_s = w->frames().frame_time_s();
      for (auto& jp : wp->joint_positions) s.positions_mm.push_back(jp * it->second.mm_per_unit);
      s.window_latency_ms = ms_between(w->header().publish_time(), w->header().capture_time());
      max_latency_ms = std::max(max_latency_ms, *s.window_latency_ms);
      scorer.add_prediction(subject, std::move(s), t);
    }
  };
  in.receive_for(6500ms);
  // Let the real frames of the last windows arrive (333 ms ahead).
  in.receive_for(500ms);
  const auto totals = scorer.totals();

  EXPECT_TRUE(in.got.rejected.empty()) << in.got.rejected.front();
  EXPECT_EQ(undecodable, 0);
  std::set<std::string> subjects;
  for (const auto& t : takes) subjects.insert(fs::path(t).stem().string());
  std::printf("windows %d, late %d, max window latency %.2f ms, max publish - first_frame_time %.2f ms\n", windows,
              late, max_latency_ms, max_lead_violation_ms);
  ASSERT_EQ(totals.size(), subjects.size()) << procs.log("node");
  // Mean over the subjects' windows, per horizon: model and zero-velocity.
  std::vector<double> model_sum(3, 0), zero_sum(3, 0);
  std::vector<std::size_t> n(3, 0);
  for (const eval::SubjectScore& s : totals) {
    EXPECT_TRUE(subjects.count(s.subject)) << s.subject;
    // ~6 s at 30 fps, stride 10: ~15 windows per subject once the node has joined.
    EXPECT_GE(s.windows, 10u) << s.subject;
    EXPECT_EQ(s.rejected, 0u) << s.subject;
    ASSERT_EQ(s.horizons.size(), 3u);
    for (std::size_t h = 0; h < 3; ++h) {
      const eval::HorizonScore& hs = s.horizons[h];
      std::printf("%-28s %4.0f ms (%d frames): samples %zu  model %6.1f mm  zero-velocity %6.1f mm\n",
                  s.subject.c_str(), hs.horizon_ms, hs.frames, hs.samples, hs.model_mm.value_or(-1),
                  hs.zero_velocity_mm.value_or(-1));
      EXPECT_GE(hs.samples, 5u) << s.subject << " @" << hs.horizon_ms;
      if (hs.model_mm && hs.zero_velocity_mm) {
        model_sum[h] += *hs.model_mm * static_cast<double>(hs.samples);
        zero_sum[h] += *hs.zero_velocity_mm * static_cast<double>(hs.samples);
        n[h] += hs.samples;
      }
    }
    // Per subject, the model beats zero-velocity at 200 and 333 ms. Measured over 6 runs, two
    // versions of models/bandai-locomotion (model vs zero-velocity, mm): 200 ms active 69-101
    // vs 293-300, elderly 28-35 vs 146, normal 51-79 vs 231-237; 333 ms active 82-111 vs
    // 468-474, elderly 29-40 vs 242, normal 56-83 vs 384-392. At 100 ms the per-subject margin
    // is thinner and varies from run to run (active 77-115 vs 152-156, normal 64-89 vs 116-119:
    // it depends on where the node's window grid falls), so 100 ms is asserted only over all
    // subjects, below.
    for (std::size_t h : {1u, 2u}) {
      ASSERT_TRUE(s.horizons[h].model_mm && s.horizons[h].zero_velocity_mm) << s.subject;
      EXPECT_LT(*s.horizons[h].model_mm, *s.horizons[h].zero_velocity_mm)
          << s.subject << " @" << s.horizons[h].horizon_ms << " ms";
    }
  }
  for (std::size_t h = 0; h < 3; ++h) {
    std::printf("all subjects @%d: model %.1f mm, zero-velocity %.1f mm\n", h == 0 ? 100 : h == 1 ? 200 : 333,
                model_sum[h] / std::max<std::size_t>(n[h], 1), zero_sum[h] / std::max<std::size_t>(n[h], 1));
    // Over all subjects' windows. Measured ratios model / zero-velocity: 100 ms 0.53-0.66,
    // 200 ms 0.23-0.30, 333 ms 0.15-0.19. Asserted: below zero-velocity at 100 ms, below half of
    // it at 200 and 333 ms.
    ASSERT_GT(n[h], 0u);
    EXPECT_LT(model_sum[h], (h == 0 ? 1.0 : 0.5) * zero_sum[h]) << "horizon " << (h == 0 ? 100 : h == 1 ? 200 : 333);
  }
  // No window published after its first predicted frame was due.
  EXPECT_GT(windows, 30);
  EXPECT_EQ(late, 0) << "max publish - first_frame_time " << max_lead_violation_ms << " ms";
  EXPECT_FALSE(procs["node"].wait_for_exit(0ms).has_value()) << procs.log("node");
}

// ---------------------------------------------------------------------------------------
// 2. H3.6M S5 walking: the node's windows are the offline model's predictions on the same frames.

TEST(ReplayIntegration, H36mWalkingWindowsEqualTheOfflineModelOnTheSameFrames) {
  SKIP_UNLESS_EXISTS(kH36mWalking);
  SKIP_UNLESS_EXISTS(kH36mModel / "weights.pt");
  const model::MotionModel model = model::MotionModel::load(kH36mModel);
  const model::ModelConfig& cfg = model.info().config;
  Procs procs;
  Listener in;
  const std::string sim_ep = procs.start_sim("sim", {"--h36m", kH36mWalking.string(), "--loop"});
  in.connect(sim_ep);  // before the node: the test sees every frame the node sees
  const std::string node_ep = procs.start_node("node", sim_ep, kH36mModel, {});
  in.connect(node_ep);
  ASSERT_TRUE(in.receive_until(
      [&] {
        for (const auto& [subject, w] : in.got.windows)
          if (w.size() >= 14) return true;
        return false;
      },
      15s))
      << procs.log("node");
  ASSERT_EQ(in.got.windows.size(), 1u);
  const std::string subject = in.got.windows.begin()->first;
  ASSERT_TRUE(in.receive_until([&] { return in.subject_status("node", subject) != nullptr; }, 3s));
  const msgs::SubjectStatus st = *in.subject_status("node", subject);
  ASSERT_EQ(st.history_resets(), 0u);
  ASSERT_EQ(st.frames_bridged(), 0u);
  const std::uint64_t first = st.first_frame_index();  // the node's first accepted frame
  ASSERT_TRUE(in.got.skeletons.count(subject));
  const auto stream = stream_of(in.got.skeletons.at(subject));
  ASSERT_TRUE(stream);
  EXPECT_NEAR(stream->frame_time_s, 0.04, 1e-6);  // 25 fps

  // The frames as the node decoded them (canonical convention, from the sim stream).
  std::map<std::uint64_t, Eigen::VectorXd> frames;
  for (const auto& p : in.got.poses[subject]) {
    auto pose = tr::pose_from_msg(stream->layout, p.msg);
    ASSERT_TRUE(pose) << pose.error().message;
    frames[p.msg.frame_index()] = *pose;
  }
  ASSERT_TRUE(frames.count(first)) << "the test missed the node's first frame " << first;

  // The node's HISTORY style: b re-encoded from the subject's last demo_length frames at the
  // first frame of every epoch, epoch = (frame + phase) / 30 (runtime/subject_tracker).
  const int refresh = 30;
  const std::uint64_t phase = fnv1a64(subject) % refresh;
  auto epoch = [&](std::uint64_t last) { return (last + phase) / refresh; };
  std::map<std::uint64_t, const msgs::PredictedWindow*> by_last;  // by last observed frame
  for (const auto& w : in.got.windows[subject]) by_last[w.msg.first_frame_index() - 1] = &w.msg;

  // Replay the node's frames offline: MotionModel::observe one at a time (this model trained on
  // one history length: the encoder reads the last 50 frames, ModelConfig::history_max),
  // rollout under b at each window.
  model::PolicyState state = model.new_state();
  Eigen::VectorXf b;
  // b: the node takes its clip as the first frame of each epoch arrives (the demo_length frames
  // up to it; a clip needs 2 frames, so at the very start the second frame's) and encodes it at
  // its next window (SubjectTracker::take_history_style_clip): it depends on frames alone.
  kinematics::PoseSequence clip;
  std::uint64_t clip_epoch = ~std::uint64_t{0};
  bool clip_due = false;
  int compared = 0;
  double max_mm = 0, max_rot = 0;
  const std::uint64_t last_window = by_last.rbegin()->first;
  for (std::uint64_t f = first; f <= last_window; ++f) {
    ASSERT_TRUE(frames.count(f)) << "the test missed frame " << f;
    model.observe(state, frames.at(f));
    const std::uint64_t n = std::min<std::uint64_t>(f - first + 1, static_cast<std::uint64_t>(cfg.demo_length));
    if (epoch(f) != clip_epoch && n >= 2) {
      clip.resize(static_cast<Eigen::Index>(n), frames.at(f).size());
      for (std::uint64_t i = 0; i < n; ++i) clip.row(static_cast<Eigen::Index>(i)) = frames.at(f - n + 1 + i).transpose();
      clip_epoch = epoch(f);
      clip_due = true;
    }
    auto it = by_last.find(f);
    if (it == by_last.end()) continue;
    const msgs::PredictedWindow& w = *it->second;
    EXPECT_EQ(w.style().source(), msgs::STYLE_SOURCE_HISTORY);
    if (clip_due) {
      b = model.encode_behavior(clip);
      clip_due = false;
    }
    ASSERT_EQ(b.size(), cfg.latent) << "a window before the second frame";
    const kinematics::PoseSequence offline = model.rollout(state, b, static_cast<int>(w.frames().frame_count()));
    auto live = tr::window_from_msg(stream->layout, w);
    ASSERT_TRUE(live) << live.error().message;
    ASSERT_EQ(live->poses.rows(), offline.rows());
    for (Eigen::Index k = 0; k < offline.rows(); ++k) {
      const kinematics::JointPositions p = kinematics::forward_kinematics(stream->skeleton, offline.row(k).transpose());
      max_mm = std::max(max_mm, (p - live->joint_positions[static_cast<std::size_t>(k)]).cwiseAbs().maxCoeff() *
                                    stream->mm_per_unit);
      // Rotations via FK of each's own pose as well: the wire's quaternions, decoded.
      const kinematics::JointPositions q = kinematics::forward_kinematics(stream->skeleton, live->poses.row(k).transpose());
      max_rot = std::max(max_rot, (p - q).cwiseAbs().maxCoeff() * stream->mm_per_unit);
    }
    ++compared;
  }
  std::printf("subject %s, node's first frame %llu, %d windows compared, max joint-position difference %.4f mm "
              "(%.4f mm via the window's rotations)\n",
              subject.c_str(), static_cast<unsigned long long>(first), compared, max_mm, max_rot);
  EXPECT_GE(compared, 6);
  // Eigen (node) vs libtorch (offline) agree to ~1e-5 in the latents (eigen_policy_test); over
  // joint positions in mm that is far below 1 mm.
  EXPECT_LT(max_mm, 1.0);
  EXPECT_LT(max_rot, 1.0);
}

// ---------------------------------------------------------------------------------------
// 3. A style demonstration at t = 4 s changes the windows of that subject from then on.

TEST(ReplayIntegration, AStyleDemoMidStreamChangesTheWindowsOnlyFromTheSwitchOn) {
  SKIP_UNLESS_EXISTS(kBandai);
  SKIP_UNLESS_EXISTS(kModel / "weights.pt");
  const auto normal = test_takes("walk", "normal"), elderly = test_takes("walk", "elderly");
  ASSERT_FALSE(normal.empty());
  ASSERT_FALSE(elderly.empty());
  // Two subjects replay the same take in step; only "walker" gets the demonstration. The twin's
  // name is chosen so that both re-encode their history style at the same frames (phase =
  // fnv1a64(name) % 30): before the switch the two must get identical windows.
  const std::string walker = "walker";
  std::string twin;
  for (int i = 0; twin.empty(); ++i) {
    const std::string name = "twin" + std::to_string(i);
    if (fnv1a64(name) % 30 == fnv1a64(walker) % 30) twin = name;
  }
  const double switch_s = 4.0;
  Procs procs;
  const fs::path scenario = procs.dir.path() / "scenario.yaml";
  {
    std::ofstream os(scenario);
    os << "subjects:\n"
       << "  " << walker << ": {bvh: " << normal.front().path.string() << ", loop: true}\n"
       << "  " << twin << ": {bvh: " << normal.front().path.string() << ", loop: true}\n"
       << "events:\n"
       << "  - {at: " << switch_s << ", subject: " << walker << ", style_demo: {bvh: "
       << elderly.front().path.string() << ", from: 0, to: 60, name: old}}\n";
  }
  Listener in;
  const std::string sim_ep = procs.start_sim("sim", {"--scenario", scenario.string()});
  in.connect(sim_ep);
  // b alone (no adaptation): the switch at the next window is what this test times; the
  // adapted path is NodeIntegration.AnUnseenStyleDemoIsAdaptedToOffTheReceiveLoop.
  const std::string node_ep = procs.start_node("node", sim_ep, kModel, {"--stride", "2", "--adapt-steps", "0"});
  in.connect(node_ep);
  auto demo_windows = [&] {
    int n = 0;
    for (const auto& w : in.got.windows[walker]) n += w.msg.style().source() == msgs::STYLE_SOURCE_DEMONSTRATION;
    return n;
  };
  ASSERT_TRUE(in.receive_until([&] { return demo_windows() >= 30; }, 15s)) << procs.log("node");
  ASSERT_TRUE(in.receive_until([&] { return in.subject_status("node", walker) != nullptr; }, 2s));
  const std::uint64_t joined = std::max(in.subject_status("node", walker)->first_frame_index(),
                                        in.subject_status("node", twin)->first_frame_index());
  std::map<std::uint64_t, const msgs::PredictedWindow*> a, b;
  for (const auto& w : in.got.windows[walker]) a[w.msg.first_frame_index()] = &w.msg;
  for (const auto& w : in.got.windows[twin]) b[w.msg.first_frame_index()] = &w.msg;
  std::uint64_t first_demo = 0;
  for (const auto& [f, w] : a)
    if (w->style().source() == msgs::STYLE_SOURCE_DEMONSTRATION) {
      first_demo = f;
      break;
    }
  ASSERT_GT(first_demo, 0u);
  // The switch is at 4 s = frame 120 of the motion; applied from the next window (measured:
  // first demo window at frame 121-122; a few frames of slack either side for a loaded machine).
  EXPECT_GE(first_demo, 116u);
  EXPECT_LE(first_demo, 135u);
  // Before: both have full histories of the same frames (demo_length 60 frames after the later
  // first frame), the same style source and schedule: identical windows.
  int same_before = 0, compared_before = 0, differ_after = 0, compared_after = 0;
  double max_before = 0, min_after = 1e30;
  for (const auto& [f, wa] : a) {
    auto it = b.find(f);
    if (it == b.end()) continue;
    const double d = max_abs_diff(*wa, *it->second);
    if (f < first_demo && f > joined + 60) {
      EXPECT_EQ(wa->style().source(), msgs::STYLE_SOURCE_HISTORY);
      ++compared_before;
      same_before += d < 1e-3;
      max_before = std::max(max_before, d);
    } else if (f >= first_demo) {
      EXPECT_EQ(wa->style().source(), msgs::STYLE_SOURCE_DEMONSTRATION) << f;
      EXPECT_EQ(wa->style().name(), "old");
      EXPECT_EQ(it->second->style().source(), msgs::STYLE_SOURCE_HISTORY) << f;
      ++compared_after;
      differ_after += d > 0.1;  // cm
      min_after = std::min(min_after, d);
    }
  }
  std::printf("joined %llu, first demo window %llu; before: %d/%d identical (max diff %.2e cm); after: %d/%d "
              "differ by > 1 mm (min max-diff %.3f cm)\n",
              static_cast<unsigned long long>(joined), static_cast<unsigned long long>(first_demo), same_before,
              compared_before, max_before, differ_after, compared_after, min_after);
  // Toward the demonstration: the elderly demo walks slower (2.47 cm/frame) than the replayed
  // take (3.73); after the switch the walker's predicted root speed is below the twin's.
  // Measured: 3.97-3.99 vs 4.08-4.11 cm/frame with the shipped (contrastive) model in 7 runs,
  // 4.018-4.035 vs 4.030-4.048 with the earlier L2 model in 6 runs (same direction, 0.3 %).
  // Only the speed is asserted; the joint spread (40.14 vs 40.36 cm, demo 39.38; earlier model
  // 40.36 vs 40.37) is printed, its margin on the earlier model being 0.01 cm.
  // Statistics: horizontal root speed (cm/frame) and mean joint distance
  // from the hips (cm) of the predicted frames after the switch, walker vs twin, and of the
  // demonstration and the replayed take.
  auto window_stats = [](const msgs::PredictedWindow& w) {
    const int frames = static_cast<int>(w.frames().frame_count());
    const int joints = w.joint_positions_size() / (3 * frames);
    double speed = 0, spread = 0;
    for (int k = 0; k < frames; ++k) {
      const int base = 3 * joints * k;
      for (int j = 2; j < joints; ++j) {  // joint 0: the translation joint (origin), 1: the hips
        double d2 = 0;
        for (int c = 0; c < 3; ++c) d2 += std::pow(w.joint_positions(base + 3 * j + c) - w.joint_positions(base + 3 + c), 2);
        spread += std::sqrt(d2) / (joints - 2);
      }
      if (k > 0)
        speed += std::hypot(w.frames().root_positions(3 * k) - w.frames().root_positions(3 * k - 3),
                            w.frames().root_positions(3 * k + 2) - w.frames().root_positions(3 * k - 1));
    }
    return std::make_pair(speed / (frames - 1), spread / frames);
  };
  auto clip_stats = [](const kinematics::PoseClip& clip, int from, int to) {
    double speed = 0, spread = 0;
    for (int k = from; k < to; ++k) {
      const kinematics::JointPositions p = kinematics::forward_kinematics(clip.skeleton, clip.poses.row(k).transpose());
      for (Eigen::Index j = 2; j < p.rows(); ++j) spread += (p.row(j) - p.row(1)).norm() / static_cast<double>(p.rows() - 2);
      if (k > from) speed += std::hypot(clip.poses(k, 0) - clip.poses(k - 1, 0), clip.poses(k, 2) - clip.poses(k - 1, 2));
    }
    return std::make_pair(speed / (to - from - 1), spread / (to - from));
  };
  double sa = 0, sb = 0, pa = 0, pb = 0;
  int ns = 0;
  for (const auto& [f, wa] : a) {
    auto it = b.find(f);
    if (f < first_demo || it == b.end()) continue;
    const auto x = window_stats(*wa), y = window_stats(*it->second);
    sa += x.first, pa += x.second, sb += y.first, pb += y.second, ++ns;
  }
  const auto demo = clip_stats(data::load_take(elderly.front()), 0, 60);
  const kinematics::PoseClip take_clip = data::load_take(normal.front());
  const auto take = clip_stats(take_clip, 0, static_cast<int>(take_clip.poses.rows()));
  std::printf("after the switch: root speed walker %.3f twin %.3f (demo %.3f, take %.3f) cm/frame; joint spread "
              "walker %.2f twin %.2f (demo %.2f, take %.2f) cm\n",
              sa / ns, sb / ns, demo.first, take.first, pa / ns, pb / ns, demo.second, take.second);

  ASSERT_GT(ns, 10);
  EXPECT_LT(demo.first, take.first);  // the premise: the demonstration is the slower walk
  EXPECT_LT(std::abs(sa / ns - demo.first), std::abs(sb / ns - demo.first)) << "root speed did not move toward the demo";

  EXPECT_GE(compared_before, 5);
  EXPECT_EQ(same_before, compared_before);
  EXPECT_GE(compared_after, 25);
  EXPECT_GE(differ_after * 10, compared_after * 9);
}

// ---------------------------------------------------------------------------------------
// 4. Restarts: sim killed and restarted on the same endpoint; node killed and replaced.

TEST(ReplayIntegration, SimAndNodeRestartsAreSurvivedOnTheSameEndpoint) {
  SKIP_UNLESS_EXISTS(kBandai);
  SKIP_UNLESS_EXISTS(kModel / "weights.pt");
  const auto normal = test_takes("walk", "normal");
  ASSERT_FALSE(normal.empty());
  const std::vector<std::string> sim_args = {"--bvh", normal.front().path.string(), "--subject", "walker", "--loop"};
  Procs procs;
  Listener in;
  const std::string sim_ep = procs.start_sim("sim1", sim_args);
  in.connect(sim_ep);
  const std::string node_ep = procs.start_node("node1", sim_ep, kModel, {"--stride", "10"});
  in.connect(node_ep);
  auto windows_from = [&](const std::string& node, SysClock::time_point captured_after) {
    int n = 0;
    for (const auto& w : in.got.windows["walker"])
      n += w.msg.header().publisher_id() == node && tr::to_system_time(w.msg.header().capture_time()) > captured_after;
    return n;
  };
  ASSERT_TRUE(in.receive_until([&] { return windows_from("node1", {}) >= 5; }, 15s)) << procs.log("node1");
  // Let the first stream run > 1 s past 30 frames so the new one's indices are far back.
  in.receive_for(500ms);

  // SIGKILL the simulator; a new one binds the same endpoint.
  std::vector<SysClock::time_point> node1_status_times;  // publish times: the node never blocks
  in.on_message = [&](const tr::Envelope& env, Clock::time_point) {
    if (const auto* s = std::get_if<msgs::NodeStatus>(&env.message))
      if (s->header().publisher_id() == "node1") node1_status_times.push_back(tr::to_system_time(s->header().publish_time()));
  };
  procs["sim1"].send_signal(SIGKILL);
  ASSERT_TRUE(procs["sim1"].wait_for_exit(5s).has_value());
  const SysClock::time_point killed = SysClock::now();
  in.receive_for(600ms);
  // Without a publisher the node keeps its status going (every 0.25 s).
  EXPECT_GE(std::count_if(node1_status_times.begin(), node1_status_times.end(),
                          [&](SysClock::time_point t) { return t > killed; }),
            2);
  in.on_message = nullptr;
  const std::string sim2_ep = procs.start_sim("sim2", sim_args, sim_ep);
  ASSERT_EQ(sim2_ep, sim_ep);
  // The new stream's start: capture_time of frame n minus n frame times (its frame 0's deadline).
  std::optional<SysClock::time_point> sim2_start;
  auto new_start = [&]() -> std::optional<SysClock::time_point> {
    for (const auto& p : in.got.poses["walker"]) {
      const auto t = tr::to_system_time(p.msg.header().capture_time());
      if (t > killed)
        return t - std::chrono::duration_cast<SysClock::duration>(
                       std::chrono::duration<double>(static_cast<double>(p.msg.frame_index()) / 30.0));
    }
    return std::nullopt;
  };
  ASSERT_TRUE(in.receive_until(
      [&] {
        sim2_start = new_start();
        return sim2_start && windows_from("node1", *sim2_start) >= 3;
      },
      5s))
      << procs.log("node1");
  std::optional<SysClock::time_point> resumed;
  for (const auto& w : in.got.windows["walker"])
    if (tr::to_system_time(w.msg.header().capture_time()) > *sim2_start) {
      resumed = tr::to_system_time(w.msg.header().publish_time());
      break;
    }
  ASSERT_TRUE(resumed);
  const double resume_ms = std::chrono::duration<double, std::milli>(*resumed - *sim2_start).count();
  std::printf("node resumed %.0f ms after the new simulator's first frame\n", resume_ms);
  EXPECT_LT(resume_ms, 1000.0);
  EXPECT_FALSE(procs["node1"].wait_for_exit(0ms).has_value()) << "the node died\n" << procs.log("node1");
  // The restart was taken as one (the history reset, the old stream's windows not continued)
  // and none of the new stream's frames was rejected as out of order or duplicate.
  {
    const msgs::SubjectStatus* st = nullptr;
    ASSERT_TRUE(in.receive_until(
        [&] {
          st = in.subject_status("node1", "walker");
          return st && st->history_resets() >= 1;
        },
        3s))
        << procs.log("node1");
    for (const auto& r : st->rejected())
      EXPECT_TRUE(r.reason() != msgs::REJECT_REASON_OUT_OF_ORDER && r.reason() != msgs::REJECT_REASON_DUPLICATE)
          << st->DebugString();
  }

  // SIGKILL the node: the simulator keeps publishing; a new node on the same endpoint picks the
  // stream up, and this listener receives from it without connecting again (ZeroMQ's reconnect).
  procs["node1"].send_signal(SIGKILL);
  ASSERT_TRUE(procs["node1"].wait_for_exit(5s).has_value());
  const std::size_t poses_at_kill = in.got.poses["walker"].size();
  in.receive_for(500ms);
  EXPECT_FALSE(procs["sim2"].wait_for_exit(0ms).has_value()) << procs.log("sim2");
  EXPECT_GE(in.got.poses["walker"].size(), poses_at_kill + 10) << "the simulator stopped publishing";
  const SysClock::time_point node_killed = SysClock::now();
  const std::string node2_ep = procs.start_node("node2", sim_ep, kModel, {"--stride", "10"}, node_ep);
  ASSERT_EQ(node2_ep, node_ep);
  // Bound and serving from here (the model is loaded before the endpoint file is written).
  const SysClock::time_point node2_ready = SysClock::now();
  ASSERT_TRUE(in.receive_until([&] { return windows_from("node2", node_killed) >= 3; }, 10s)) << procs.log("node2");
  // Recovery: node2's first window within 1 s of its start-up (the skeleton's latch period,
  // one stride of frames and the listener's reconnect interval), by publish_time; a first
  // window this listener missed only makes the recovery look slower.
  std::optional<SysClock::time_point> node2_first;
  for (const auto& w : in.got.windows["walker"])
    if (w.msg.header().publisher_id() == "node2") {
      const auto t = tr::to_system_time(w.msg.header().publish_time());
      if (!node2_first || t < *node2_first) node2_first = t;
    }
  ASSERT_TRUE(node2_first);
  const double node_recovery_ms = std::chrono::duration<double, std::milli>(*node2_first - node2_ready).count();
  std::printf("replacement node's first window %.0f ms after it was up\n", node_recovery_ms);
  EXPECT_LT(node_recovery_ms, 1000.0);
  EXPECT_FALSE(procs["sim2"].wait_for_exit(0ms).has_value());
  EXPECT_TRUE(in.got.rejected.empty()) << in.got.rejected.front();
}

}  // namespace
}  // namespace stylecast
