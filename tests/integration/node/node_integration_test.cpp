// stylecast-sim and stylecast-node as child processes (killed by ChildProcess's destructor),
// a subscriber in the test: predictions for every subject, style switches, every fault of
// the simulator's fault injection survived and counted, bad input from a second publisher,
// subject timeout, clean shutdown, and a missing model. Free ports (tcp://127.0.0.1:* and
// --endpoint-file), deadlines instead of sleeps.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "child_process.hpp"
#include "float_rounding.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using namespace test;  // integration_paths.hpp, process_files.hpp


std::uint64_t reason_count(const msgs::SubjectStatus& s, msgs::RejectReason reason) {
  for (const auto& r : s.rejected())
    if (r.reason() == reason) return r.count();
  return 0;
}

/// A running simulator and node with a subscriber on the node.
class NodeRun {
 public:
  NodeRun(const std::vector<std::string>& sim_args, const std::vector<std::string>& node_args,
          const std::vector<std::string>& extra_subs = {}, const fs::path& model = kModel) {
    if (!fs::exists(model / "weights.pt")) throw std::runtime_error("no model at " + model.string());
    std::vector<std::string> s = {(kBin / "stylecast-sim").string(), "--pub", "tcp://127.0.0.1:*", "--endpoint-file",
                                  (dir.path() / "sim.ep").string(), "--quiet"};
    s.insert(s.end(), sim_args.begin(), sim_args.end());
    sim = std::make_unique<test::ChildProcess>(s, dir.path() / "sim.out", dir.path() / "sim.err");
    sim_endpoint = wait_endpoint(dir.path() / "sim.ep", *sim, 10s);
    if (sim_endpoint.empty()) throw std::runtime_error("sim did not start: " + read_text(dir.path() / "sim.err"));
    std::vector<std::string> n = {(kBin / "stylecast-node").string(), "--sub", sim_endpoint};
    n.insert(n.end(), extra_subs.begin(), extra_subs.end());
    const std::vector<std::string> rest = {"--pub", "tcp://127.0.0.1:*", "--endpoint-file",
                                           (dir.path() / "node.ep").string(), "--model", model.string(),
                                           "--status-period", "0.25", "--log-period", "0"};
    n.insert(n.end(), rest.begin(), rest.end());
    n.insert(n.end(), node_args.begin(), node_args.end());
    node = std::make_unique<test::ChildProcess>(n, dir.path() / "node.out", dir.path() / "node.err");
    node_endpoint = wait_endpoint(dir.path() / "node.ep", *node, 20s);
    if (node_endpoint.empty()) throw std::runtime_error("node did not start: " + read_text(dir.path() / "node.err"));
    sub.connect(node_endpoint);
    sub.subscribe_prefix("prediction/");
    sub.subscribe_prefix("status/");
  }

  /// Receives until `done` says so or the deadline passes; returns whether `done` did.
  bool receive_until(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline) {
      auto r = sub.receive(50ms);
      if (r && !*r) rejected.push_back(r->error().message);
      if (r && *r) {
        if (auto* w = std::get_if<msgs::PredictedWindow>(&(*r)->message)) windows[w->header().subject_id()].push_back(*w);
        if (auto* st = std::get_if<msgs::NodeStatus>(&(*r)->message)) status = *st, ++statuses;
      }
      if (done()) return true;
    }
    return done();
  }

  const msgs::SubjectStatus* subject_status(const std::string& subject) const {
    if (!status) return nullptr;
    for (const auto& s : status->subjects())
      if (s.subject_id() == subject) return &s;
    return nullptr;
  }

  std::string node_log() const { return read_text(dir.path() / "node.err"); }

  TempDir dir;
  std::unique_ptr<test::ChildProcess> sim, node;
  std::string sim_endpoint, node_endpoint;
  transport::Context context;
  transport::Subscriber sub{context};
  std::map<std::string, std::vector<msgs::PredictedWindow>> windows;
  std::optional<msgs::NodeStatus> status;
  int statuses = 0;
  std::vector<std::string> rejected;  // by the test's own decoder: the node sent something invalid
};

TEST(NodeIntegration, PredictionsArriveForEverySubjectAndShutdownIsClean) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  // Options from a config file, one of them overridden by a flag.
  TempDir config_dir;
  const fs::path config = config_dir.path() / "node.yaml";
  { std::ofstream(config) << "horizon: 15\nstride: 5\nname: cfg-node\n"; }
  NodeRun run({"--bvh", take("walk_normal_001").string(), take("walk_elderly_001").string(), "--loop"},
              {"--config", config.string(), "--horizon", "20"});
  const std::set<std::string> subjects = {"dataset-2_walk_normal_001", "dataset-2_walk_elderly_001"};
  ASSERT_TRUE(run.receive_until(
      [&] {
        for (const auto& s : subjects)
          if (run.windows[s].size() < 3) return false;
        return true;
      },
      15s))
      << run.node_log();
  for (const auto& s : subjects) {
    const msgs::PredictedWindow& w = run.windows[s].back();
    EXPECT_FALSE(transport::validate(w).has_value());
    EXPECT_EQ(w.frames().frame_count(), 20u);  // m = 10 rolled out to the horizon (the flag's 20)
    EXPECT_EQ(w.joint_positions_size(), 3 * 22 * 20);
    EXPECT_EQ(w.style().source(), msgs::STYLE_SOURCE_HISTORY);
    EXPECT_NE(w.model_id().find("bandai-locomotion@"), std::string::npos);
    // stride 5 from the file: windows 5 frames apart, most of them (a window is computed from
    // the frames there when the loop gets to it: one frame late under load makes steps of 4
    // and 6, and a node behind computes only the newest due window); the name from the file too.
    const auto& all = run.windows[s];
    std::size_t steps_of_five = 0;
    for (std::size_t i = 1; i < all.size(); ++i)
      steps_of_five += all[i].first_frame_index() - all[i - 1].first_frame_index() == 5;
    EXPECT_GE(2 * steps_of_five, all.size() - 1) << steps_of_five << " of " << all.size() - 1 << " steps of 5 frames";
    EXPECT_EQ(w.header().publisher_id(), "cfg-node");
    // World frame of the stream: the predicted root is near the subject's current position.
    EXPECT_GT(std::abs(w.frames().root_positions(1)), 10.0);  // hips height in cm, not canonical 0
  }
  // SIGTERM: the window in flight finished, a last status, exit 0. Statuses are 0.25 s apart:
  // the signal goes out right after one, so the next one within 0.2 s is the last one.
  ASSERT_TRUE(run.receive_until([&] { return run.statuses > 0; }, 5s));
  const int before = run.statuses;
  run.receive_until([&] { return run.statuses > before; }, 1s);
  run.node->send_signal(SIGTERM);
  const int at_signal = run.statuses;
  run.receive_until([&] { return run.statuses > at_signal; }, 3s);
  const auto code = run.node->wait_for_exit(10s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << run.node_log();
  EXPECT_GT(run.statuses, at_signal) << "no last status after SIGTERM\n" << run.node_log();
  EXPECT_TRUE(run.rejected.empty()) << run.rejected.front();
  EXPECT_NE(run.node_log().find("last status published"), std::string::npos);
}

TEST(NodeIntegration, AStyleSwitchChangesTheWindowsFromTheNextWindowOn) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  // Two nodes on one stream, one with a style library: they predict identically until the
  // preset arrives, then only the one that knows the preset changes its windows.
  TempDir lib;
  fs::create_symlink(take("walk_elderly_002"), lib.path() / "elderly.bvh");
  const fs::path scenario = lib.path() / "scenario.yaml";
  {
    std::ofstream os(scenario);
    os << "subjects:\n  walker: {bvh: " << take("walk_normal_001").string() << ", loop: true}\n"
       << "events:\n  - {at: 9.0, subject: walker, style_preset: elderly}\n"
       << "  - {at: 10.5, subject: walker, style_demo: {bvh: " << take("walk_elderly_001").string()
       << ", from: 0, to: 60, name: old}}\n";
  }
  NodeRun styled({"--scenario", scenario.string()},
                 {"--stride", "1", "--style-library", lib.path().string(), "--name", "styled", "--adapt-steps", "0"});
  // The second node subscribes to the same simulator.
  TempDir dir2;
  test::ChildProcess plain({(kBin / "stylecast-node").string(), "--sub", styled.sim_endpoint, "--pub",
                            "tcp://127.0.0.1:*", "--endpoint-file", (dir2.path() / "node.ep").string(), "--model",
                            kModel.string(), "--stride", "1", "--name", "plain", "--status-period", "0.25"},
                           dir2.path() / "out", dir2.path() / "err");
  const std::string plain_ep = wait_endpoint(dir2.path() / "node.ep", plain, 20s);
  ASSERT_FALSE(plain_ep.empty()) << read_text(dir2.path() / "err");
  styled.sub.connect(plain_ep);

  std::map<std::uint64_t, std::pair<const msgs::PredictedWindow*, const msgs::PredictedWindow*>> by_frame;
  ASSERT_TRUE(styled.receive_until(
      [&] {
        for (const auto& w : styled.windows["walker"])
          if (w.style().source() == msgs::STYLE_SOURCE_DEMONSTRATION) return true;
        return false;
      },
      20s))
      << styled.node_log();
  // Pair the windows of both nodes by first frame (publisher_id tells the nodes apart).
  std::map<std::uint64_t, msgs::PredictedWindow> a, b;
  for (const auto& w : styled.windows["walker"]) (w.header().publisher_id() == "styled" ? a : b)[w.first_frame_index()] = w;
  // The first window under the preset; before it, once both nodes have a full history and
  // have re-encoded the style from it, both predict the same. A node that started late (the
  // plain one starts second, and loading takes seconds on a loaded machine) has both 90
  // frames after its first window: the 60 frames b is encoded from, then the next 30-frame
  // re-encoding (its epochs are the same on both nodes).
  ASSERT_FALSE(a.empty());
  ASSERT_FALSE(b.empty());
  const std::uint64_t settled = std::max(a.begin()->first, b.begin()->first) + 90;
  std::uint64_t first_styled = 0;
  for (const auto& [frame, w] : a)
    if (w.style().source() != msgs::STYLE_SOURCE_HISTORY && first_styled == 0) first_styled = frame;
  ASSERT_GT(first_styled, settled + 15) << "the nodes started too late to be compared before the switch";
  int same_before = 0, differ_after = 0, compared_after = 0;
  for (const auto& [frame, wa] : a) {
    auto it = b.find(frame);
    if (it == b.end() || frame < settled) continue;
    const msgs::PredictedWindow& pa = wa;  // structured bindings cannot be captured in C++17 (clang)
    const msgs::PredictedWindow& pb = it->second;
    const auto d = test::difference(pa.joint_positions_size(), [&](int i) { return pa.joint_positions(i); },
                                    [&](int i) { return pb.joint_positions(i); });
    const double diff = d.max_abs_diff;
    if (frame < first_styled) {
      EXPECT_EQ(wa.style().source(), msgs::STYLE_SOURCE_HISTORY);
      // Float rounding only (tests/support/float_rounding.hpp): a few ulps of the largest
      // coordinate, which grows as the looped walk goes on; a style switch moves the windows
      // by more than ten times that (below).
      EXPECT_LE(diff, d.tolerance()) << "frame " << frame << ": same input, same style, different windows";
      ++same_before;
    } else {
      EXPECT_EQ(it->second.style().source(), msgs::STYLE_SOURCE_HISTORY);  // the plain node has no presets
      ++compared_after;
      if (diff > 10 * d.tolerance()) ++differ_after;
    }
  }
  EXPECT_GE(same_before, 15);
  EXPECT_GT(compared_after, 10);
  EXPECT_GT(differ_after, compared_after * 9 / 10) << differ_after << " of " << compared_after;
  // The preset came first, then the demonstration; both shown in windows and status.
  bool saw_preset = false;
  for (const auto& [frame, w] : a) {
    if (w.style().source() == msgs::STYLE_SOURCE_PRESET) {
      saw_preset = true;
      EXPECT_EQ(w.style().name(), "elderly");
    }
    if (w.style().source() == msgs::STYLE_SOURCE_DEMONSTRATION) {
      EXPECT_TRUE(saw_preset);
      EXPECT_EQ(w.style().name(), "old");
      EXPECT_EQ(w.style().request_publisher_id(), "sim");
    }
  }
  EXPECT_TRUE(saw_preset);
  ASSERT_TRUE(styled.receive_until(
      [&] {
        const auto* s = styled.subject_status("walker");
        return styled.status && styled.status->header().publisher_id() == "styled" && s &&
               s->current_style().source() == msgs::STYLE_SOURCE_DEMONSTRATION;
      },
      5s));
  // The plain node counted the unknown preset, once (the latched re-sends are not new requests).
  ASSERT_TRUE(styled.receive_until(
      [&] {
        const auto* s = styled.subject_status("walker");
        return styled.status->header().publisher_id() == "plain" && s &&
               reason_count(*s, msgs::REJECT_REASON_UNKNOWN_PRESET) == 1;
      },
      5s));
}

TEST(NodeIntegration, AStreamOnAnotherRigsSkeletonIsRetargetedAndItsWindowsComeBackOnIt) {
  // The same take twice: as recorded, and as another rig would name its joints (Mixamo's
  // names; the sim sends that skeleton). The node retargets the second onto the model's
  // skeleton and its windows back onto the rig's: the same motion, the same windows.
  if (!fs::exists(take("walk_normal_001"))) GTEST_SKIP() << "absent: " << take("walk_normal_001");
  TempDir dir;
  bvh::Motion rig = bvh::read_file(take("walk_normal_001"));
  for (auto& name : rig.skeleton.joint_names)
    if (name != "joint_Root") {
      std::string n = name;
      const bool left = n.size() > 2 && n.compare(n.size() - 2, 2, "_L") == 0, right = n.size() > 2 && n.compare(n.size() - 2, 2, "_R") == 0;
      if (left || right) n = (left ? "Left" : "Right") + n.substr(0, n.size() - 2);
      const std::map<std::string, std::string> mixamo = {
          {"UpperLeg", "UpLeg"}, {"LowerLeg", "Leg"}, {"Toes", "ToeBase"}, {"UpperArm", "Arm"}, {"LowerArm", "ForeArm"}, {"Chest", "Spine1"}};
      for (const auto& [from, to] : mixamo)
        if (const auto at = n.find(from); at != std::string::npos) n.replace(at, from.size(), to);
      name = "mixamorig:" + n;
    }
  const fs::path rig_file = dir.path() / "rig.bvh";
  bvh::write_file(rig_file, rig);
  // One simulator and node per stream, the subject named alike (its name staggers when the
  // node re-encodes the history style): only the skeleton differs. A window every frame, so
  // both nodes have windows on the same frames whichever frame each heard first; compared once
  // both have 90 frames behind their first window (the 60 frames b is encoded from, then 30 of
  // the policy's history), when what they predict no longer depends on when they started.
  NodeRun original({"--bvh", take("walk_normal_001").string(), "--subject", "walker", "--loop"}, {"--stride", "1"});
  NodeRun run({"--bvh", rig_file.string(), "--subject", "walker", "--loop"}, {"--stride", "1"});
  std::map<std::uint64_t, const msgs::PredictedWindow*> walker, rigged;
  std::uint64_t settled = 0;  // first frame compared
  auto pairs = [&] {
    walker.clear();
    rigged.clear();
    for (const auto& w : original.windows["walker"]) walker[w.first_frame_index()] = &w;
    for (const auto& w : run.windows["walker"]) rigged[w.first_frame_index()] = &w;
    if (walker.empty() || rigged.empty()) return 0;
    settled = std::max(walker.begin()->first, rigged.begin()->first) + 90;
    int both = 0;
    for (const auto& [f, w] : rigged) both += walker.count(f) > 0 && f >= settled;
    return both;
  };
  ASSERT_TRUE(run.receive_until(
      [&] {
        original.receive_until([] { return false; }, 20ms);
        return pairs() >= 10;
      },
      60s))
      << run.node_log();
  EXPECT_NE(run.node_log().find("retargeted onto the model's skeleton: joint_Root <- joint_Root, Hips <- mixamorig:Hips"),
            std::string::npos)
      << run.node_log();
  const auto* status = run.subject_status("walker");
  ASSERT_NE(status, nullptr);
  EXPECT_EQ(reason_count(*status, msgs::REJECT_REASON_SKELETON_MISMATCH), 0u);
  double worst = 0;
  int compared = 0;
  for (const auto& [f, w] : rigged) {
    if (!walker.count(f) || f < settled) continue;
    const msgs::PredictedWindow& a = *walker.at(f);
    ASSERT_EQ(w->joint_positions_size(), a.joint_positions_size());
    EXPECT_EQ(w->frames().skeleton_id(), transport::PoseLayout::of(bvh::to_pose_clip(rig).skeleton).skeleton_id);  // the rig's
    for (int i = 0; i < a.joint_positions_size(); ++i) worst = std::max(worst, std::abs(w->joint_positions(i) - a.joint_positions(i)));
    ++compared;
  }
  EXPECT_GE(compared, 10);
  std::printf("retargeted stream: windows within %.2g cm of the original stream's over %d windows\n", worst, compared);
  // Retargeting a renamed skeleton is exact to rounding (measured 8e-14 cm); the bound leaves
  // room for float32 inference on inputs that differ in their last bits.
  EXPECT_LT(worst, 1e-3) << "cm, over " << compared << " windows";
}

TEST(NodeIntegration, AnH36mStreamAt50HzDrivesTheLocomotionModelAndGetsWindowsOnItsSkeletonAndRate) {
  // H3.6M's 32 joints at its 50 Hz into the Bandai-Namco locomotion model (22 joints, 30 fps):
  // mapped by what the joint names mean, resampled, and the windows come back on H3.6M's
  // skeleton at 50 Hz. (Not scored: H3.6M's files carry no path across the floor, which the
  // locomotion model predicts.)
  const fs::path walking = kData / "h36m" / "S5" / "walking_1.txt";
  if (!fs::exists(walking)) GTEST_SKIP() << "absent: " << walking;
  NodeRun run({"--h36m", walking.string(), "--h36m-fps", "50", "--loop", "--subject", "h36m"}, {"--stride", "5"});
  ASSERT_TRUE(run.receive_until([&] { return run.windows["h36m"].size() >= 5; }, 20s)) << run.node_log();
  for (const msgs::PredictedWindow& w : run.windows["h36m"]) {
    EXPECT_FALSE(transport::validate(w).has_value());
    EXPECT_EQ(w.frames().joint_count(), 32u);
    EXPECT_NEAR(w.frames().frame_time_s(), 0.02, 1e-9);
    // The window's 10 model frames (1/3 s) at 50 Hz, from the stream's newest frame on: 15 or
    // 16 frames by where that falls between two model frames.
    EXPECT_GE(w.frames().frame_count(), 15u);
    EXPECT_LE(w.frames().frame_count(), 16u);
  }
  const std::string log = run.node_log();
  EXPECT_NE(log.find("retargeted onto the model's skeleton"), std::string::npos) << log;
  EXPECT_NE(log.find("50 fps resampled to the model's 30 fps"), std::string::npos) << log;
  EXPECT_TRUE(run.rejected.empty()) << run.rejected.front();
}

TEST(NodeIntegration, AnUnseenStyleDemoIsAdaptedToOffTheReceiveLoop) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  // The model that never saw 'elderly' (models/bandai-locomotion-unseen); the simulator sends
  // walker an elderly demonstration at 3 s. The node adapts in its worker (default
  // --adapt-steps): walker keeps its history style meanwhile, then switches to the adapted
  // demonstration, and the status says so. The twin replays the same take without a demo.
  const fs::path unseen = kModels / "bandai-locomotion-unseen";
  TempDir dir;
  const fs::path scenario = dir.path() / "scenario.yaml";
  {
    std::ofstream os(scenario);
    os << "subjects:\n  walker: {bvh: " << take("walk_normal_001").string() << ", loop: true}\n"
       << "  twin: {bvh: " << take("walk_normal_001").string() << ", loop: true}\n"
       << "events:\n  - {at: 3.0, subject: walker, style_demo: {bvh: " << take("walk_elderly_001").string()
       << ", from: 0, to: 60, name: old}}\n";
  }
  // No time budget: under ASan adaptation takes ~2 s and the default 2-s budget cut it short
  // (fewer steps, a weaker style); the status reports the steps taken, asserted below.
  // 1-s windows: the first frames follow the history, the style shows in the later ones.
  NodeRun run({"--scenario", scenario.string()}, {"--stride", "2", "--horizon", "30", "--adapt-max-seconds", "0"}, {},
              unseen);
  auto adapted_windows = [&] {
    int n = 0;
    for (const auto& w : run.windows["walker"]) n += w.style().adapted();
    return n;
  };
  // Bounded at 100 s: adapting takes 0.7 s alone, 15 s under ASan beside other tests, and more
  // than 55 s in a full ctest -j2 beside a training (session 16).
  ASSERT_TRUE(run.receive_until([&] { return adapted_windows() >= 40 && run.statuses > 0 && run.status->adaptations_done() > 0; }, 100s))
      << run.node_log();
  // Until the adapted style is ready the subject keeps its history style: no window in between
  // under the demonstration's b alone.
  std::uint64_t first_adapted = 0;
  double adapt_seconds = 0;
  unsigned adapt_steps = 0;
  for (const auto& w : run.windows["walker"]) {
    if (w.style().adapted()) {
      if (!first_adapted)
        first_adapted = w.first_frame_index(), adapt_seconds = w.style().adapt_seconds(), adapt_steps = w.style().adapt_steps();
      EXPECT_EQ(w.style().source(), msgs::STYLE_SOURCE_DEMONSTRATION);
      EXPECT_EQ(w.style().name(), "old");
    } else {
      EXPECT_EQ(first_adapted, 0u) << "an unadapted window after the adapted ones";
      EXPECT_EQ(w.style().source(), msgs::STYLE_SOURCE_HISTORY) << "frame " << w.first_frame_index();
    }
  }
  EXPECT_GT(first_adapted, 90u);  // the demo comes at 3 s = frame 90
  EXPECT_GT(adapt_seconds, 0.0);
  EXPECT_LT(adapt_seconds, 60.0);  // 1-2 s in Release, 11-15 s under ASan: a sanity bound only
  EXPECT_EQ(adapt_steps, 60u) << "the default --adapt-steps, all taken without a budget";
  EXPECT_EQ(run.status->adaptations_done(), 1u);
  EXPECT_EQ(run.status->adapted_subjects(), 1u);
  EXPECT_GT(run.status->adapted_bytes(), 100000u);
  EXPECT_EQ(run.status->adaptations_refused(), 0u);
  const auto* walker = run.subject_status("walker");
  ASSERT_NE(walker, nullptr);
  EXPECT_TRUE(walker->current_style().adapted());
  EXPECT_NE(run.node_log().find("adapted in"), std::string::npos) << run.node_log();
  // Toward the demonstration: elderly walks slower (2.5 cm/frame) than the replayed take (3.7):
  // the walker's predicted root speed after the switch, over the second half of each window, is
  // below the twin's on the same frames.
  auto root_speed = [](const msgs::PredictedWindow& w) {
    const int n = static_cast<int>(w.frames().frame_count());
    double d = 0;
    for (int f = n / 2 + 1; f < n; ++f)
      d += std::hypot(w.frames().root_positions(3 * f) - w.frames().root_positions(3 * f - 3),
                      w.frames().root_positions(3 * f + 2) - w.frames().root_positions(3 * f - 1));
    return d / std::max(1, n - 1 - n / 2);
  };
  std::map<std::uint64_t, double> twin;
  for (const auto& w : run.windows["twin"]) twin[w.first_frame_index()] = root_speed(w);
  double walker_speed = 0, twin_speed = 0;
  int compared = 0;
  for (const auto& w : run.windows["walker"])
    if (w.style().adapted() && twin.count(w.first_frame_index())) {
      walker_speed += root_speed(w);
      twin_speed += twin[w.first_frame_index()];
      ++compared;
    }
  ASSERT_GE(compared, 30);
  std::printf("adapted after %.2f s; predicted root speed, adapted walker %.2f vs twin %.2f cm/frame over %d windows\n",
              adapt_seconds, walker_speed / compared, twin_speed / compared, compared);
  EXPECT_LT(walker_speed, 0.9 * twin_speed);  // measured 0.80 of it in 6 runs beside another test
}

TEST(NodeIntegration, ADemoBeyondTheAdaptedSubjectLimitIsServedWithBAloneAndCounted) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  // --max-adapted 0: no subject may hold an adapted decoder, so the demonstration applies at
  // the next window with b alone, counted as refused, and nothing is adapted.
  TempDir dir;
  const fs::path scenario = dir.path() / "scenario.yaml";
  {
    std::ofstream os(scenario);
    os << "subjects:\n  walker: {bvh: " << take("walk_normal_001").string() << ", loop: true}\n"
       << "events:\n  - {at: 1.5, subject: walker, style_demo: {bvh: " << take("walk_elderly_001").string()
       << ", from: 0, to: 60, name: old}}\n";
  }
  NodeRun run({"--scenario", scenario.string()}, {"--stride", "2", "--max-adapted", "0"});
  auto demo_windows = [&] {
    int n = 0;
    for (const auto& w : run.windows["walker"]) n += w.style().source() == msgs::STYLE_SOURCE_DEMONSTRATION;
    return n;
  };
  ASSERT_TRUE(run.receive_until(
      [&] { return demo_windows() >= 5 && run.status && run.status->adaptations_refused() > 0; }, 20s))
      << run.node_log();
  for (const auto& w : run.windows["walker"]) EXPECT_FALSE(w.style().adapted()) << "frame " << w.first_frame_index();
  EXPECT_EQ(run.status->adaptations_refused(), 1u);
  EXPECT_EQ(run.status->adaptations_done(), 0u);
  EXPECT_EQ(run.status->adapted_subjects(), 0u);
  EXPECT_EQ(run.status->adapted_bytes(), 0u);
  EXPECT_NE(run.node_log().find("not adapted"), std::string::npos) << run.node_log();
}

TEST(NodeIntegration, EveryInjectedFaultIsSurvivedAndCounted) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  TempDir out;
  const fs::path summary = out.path() / "summary.json", fault_log = out.path() / "faults.jsonl";
  // The sim starts before the node, whose start (loading the model) takes seconds under ASan and
  // beside other tests: every count below is of what came after the node's first accepted frame.
  NodeRun run({"--bvh", take("walk_normal_001").string(), "--subject", "walker", "--loop", "--duration", "10",
               "--drop", "0.04", "--duplicate", "0.04", "--reorder", "0.04", "--nan", "0.03", "--truncate", "0.03",
               "--garbage", "0.03", "--jitter-ms", "3", "--pause-every", "3", "--pause-for", "1", "--seed", "5",
               "--summary-json", summary.string(), "--fault-log", fault_log.string()},
              {"--stride", "1", "--subject-timeout", "30"});
  ASSERT_TRUE(run.sim->wait_for_exit(20s).has_value());
  const auto sim = nlohmann::json::parse(read_text(summary));
  const auto last_index = sim.at("subjects").at(0).at("last_frame_index").get<std::uint64_t>();
  // The node's status catches up with the end of the stream (and it is still serving): the same
  // last frame in two statuses in a row, 0.25 s apart, published after the stream ended. The
  // statuses queued while the sim ran are read first (a frame the sim held for a swap at the
  // last freeze went out only when it stopped).
  run.receive_until([] { return false; }, 1s);
  std::uint64_t previous_last = 0;
  ASSERT_TRUE(run.receive_until(
      [&] {
        const auto* s = run.subject_status("walker");
        if (!s) return false;
        const bool settled = s->last_frame_index() == previous_last && run.statuses > 2;
        previous_last = s->last_frame_index();
        return settled && s->last_frame_index() + 2 >= last_index;
      },
      10s))
      << (run.status ? run.status->DebugString() : "no status");
  const msgs::SubjectStatus s = *run.subject_status("walker");
  // The faults injected after the node joined the stream (its first accepted frame); a corrupt
  // frame just before it may also have reached the node.
  std::map<std::string, std::uint64_t> after, around;
  std::istringstream lines(read_text(fault_log));
  for (std::string line; std::getline(lines, line);) {
    const auto j = nlohmann::json::parse(line);
    const std::string fault = j.at("fault").get<std::string>();
    const auto f = j.value("frame_index", std::uint64_t{0});
    if (fault == "skipped") {  // a freeze: seen as a gap only when the stream resumes after it
      if (f > s.first_frame_index() && f + j.at("frames").get<std::uint64_t>() + 2 < last_index) ++after["pause"];
      continue;
    }
    if (f > s.first_frame_index()) ++after[fault];
    else if (f + 5 > s.first_frame_index()) ++around[fault];
  }
  auto expect_counted = [&](std::uint64_t node, std::uint64_t expected, std::uint64_t slack, const char* what) {
    EXPECT_GE(node, expected) << what;
    EXPECT_LE(node, expected + slack) << what;
  };
  // Stride 1: a window for nearly every accepted frame (not while the history refills).
  const std::uint64_t frames_seen = last_index - s.first_frame_index();
  EXPECT_GT(s.windows_out(), frames_seen / 2) << frames_seen << " frames since the node joined";
  for (const char* fault : {"drop", "duplicate", "reorder", "nan", "garbage"})
    EXPECT_GT(after[fault], 0u) << "no " << fault << " injected after the node joined: change the seed";
  expect_counted(reason_count(s, msgs::REJECT_REASON_NON_FINITE), after["nan"], around["nan"], "nan");
  expect_counted(reason_count(s, msgs::REJECT_REASON_UNPARSABLE) + reason_count(s, msgs::REJECT_REASON_SIZE_MISMATCH) +
                     reason_count(s, msgs::REJECT_REASON_MISSING_FIELD),
                 after["garbage"] + after["truncate"], around["garbage"] + around["truncate"], "garbage/truncate");
  expect_counted(reason_count(s, msgs::REJECT_REASON_DUPLICATE), after["duplicate"], around["duplicate"], "duplicate");
  // A late frame whose successor was lost (dropped, corrupt) is in order by the time it comes.
  EXPECT_GE(reason_count(s, msgs::REJECT_REASON_OUT_OF_ORDER), 1u);
  EXPECT_LE(reason_count(s, msgs::REJECT_REASON_OUT_OF_ORDER), after["reorder"] + around["reorder"]);
  // Drops and the frames lost to corruption leave short gaps, bridged; each 1 s freeze a long
  // one, which resets the history.
  EXPECT_GE(s.gaps_bridged(), 1u);
  EXPECT_GE(after["pause"], 1u);
  EXPECT_GE(s.history_resets(), after["pause"]);
  EXPECT_NE(run.node_log().find("rejected (non_finite)"), std::string::npos);
  EXPECT_NE(run.node_log().find("history reset"), std::string::npos);
  EXPECT_FALSE(run.node->wait_for_exit(0ms).has_value()) << "the node died";
}

TEST(NodeIntegration, BadInputFromASecondPublisherIsCountedAndDisturbsNoOneElse) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  transport::Context ctx;
  transport::Publisher rogue(ctx, "rogue");
  const std::string rogue_ep = rogue.bind("tcp://127.0.0.1:*");
  NodeRun run({"--bvh", take("walk_normal_001").string(), "--subject", "walker", "--loop"},
              {"--max-message-bytes", "65536", "--subject-timeout", "1.5"}, {rogue_ep});
  // A skeleton that is not the model's, poses for it, a too-short demonstration for the walker,
  // an oversize payload, a bad topic and a message of the wrong type.
  kinematics::Skeleton other;
  other.joint_names = {"Hips", "Spine"};
  other.parents = {-1, 0};
  other.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 10, 0)};
  other.end_sites = {std::nullopt, std::nullopt};
  other.rotation_orders = {kinematics::EulerOrder::kZXY, kinematics::EulerOrder::kZXY};
  const auto layout = transport::PoseLayout::of(other);
  std::uint64_t frame = 1;
  auto send_bad = [&] {
    msgs::Skeleton k = transport::skeleton_to_msg(other, 1.0 / 30.0);
    k.mutable_header()->set_subject_id("robot");
    rogue.stamp("skeleton/robot", *k.mutable_header());
    rogue.publish("skeleton/robot", k);
    msgs::PoseFrame p = transport::pose_to_msg(layout, Eigen::VectorXd::Zero(9), frame++);
    p.mutable_header()->set_subject_id("robot");
    rogue.stamp("pose/robot", *p.mutable_header());
    *p.mutable_header()->mutable_capture_time() = p.header().publish_time();
    rogue.publish("pose/robot", p);
    rogue.publish_raw({"pose/walker", "stylecast.msgs.PoseFrame", std::string(100000, 'x')});
    rogue.publish_raw({"pose/not a name!", "stylecast.msgs.PoseFrame", "y"});
    rogue.publish_raw({"style/walker", "stylecast.msgs.PoseFrame", ""});
  };
  bool sent_demo = false;
  ASSERT_TRUE(run.receive_until(
      [&] {
        send_bad();
        const auto* w = run.subject_status("walker");
        if (w && w->frames_in() > 0 && !sent_demo) {
          // The walker's skeleton is known now: a demonstration of 5 frames (too short).
          const auto clip = bvh::to_pose_clip(bvh::read_file(take("walk_normal_001")));
          msgs::StyleDemo demo;
          demo.mutable_header()->set_subject_id("walker");
          rogue.stamp("style/walker", *demo.mutable_header());
          *demo.mutable_demonstration() = transport::clip_to_msg(transport::PoseLayout::of(clip.skeleton),
                                                                 clip.poses.topRows(5), clip.frame_time_s);
          rogue.publish("style/walker", demo);
          sent_demo = true;
        }
        const auto* r = run.subject_status("robot");
        return w && r && reason_count(*r, msgs::REJECT_REASON_SKELETON_MISMATCH) >= 2 &&
               reason_count(*w, msgs::REJECT_REASON_OVERSIZE) >= 2 &&
               reason_count(*w, msgs::REJECT_REASON_WRONG_TYPE) >= 2 && run.status->unattributed_rejected_size() > 0 &&
               reason_count(*w, msgs::REJECT_REASON_DEMO_TOO_SHORT) == 1 &&
               run.windows["walker"].size() >= 5;
      },
      15s))
      << (run.status ? run.status->DebugString() : "no status");
  const auto* r = run.subject_status("robot");
  EXPECT_EQ(r->frames_in(), 0u);
  EXPECT_NE(r->rejected(0).last_message().find("does not match"), std::string::npos);
  // The walker was served all along: windows keep coming 10 frames apart.
  const auto& w = run.windows["walker"];
  for (std::size_t i = 1; i < w.size(); ++i) EXPECT_EQ(w[i].first_frame_index() - w[i - 1].first_frame_index(), 10u);
  // The rogue goes quiet: its subject is dropped after the timeout and reported.
  ASSERT_TRUE(run.receive_until([&] { return run.status->subjects_dropped() >= 1; }, 10s)) << run.node_log();
  EXPECT_EQ(run.status->dropped_subjects(0).subject_id(), "robot");
  EXPECT_NE(run.subject_status("walker"), nullptr);
  EXPECT_TRUE(run.receive_until([&] { return run.node_log().find("subject robot dropped") != std::string::npos; }, 2s));
}

TEST(NodeIntegration, MissingOrCorruptModelIsAOneLineErrorNamingTheFile) {
  TempDir dir;
  {
    test::ChildProcess node({(kBin / "stylecast-node").string(), "--model", (dir.path() / "nope").string()},
                            dir.path() / "out", dir.path() / "err");
    const auto code = node.wait_for_exit(20s);
    ASSERT_TRUE(code.has_value());
    EXPECT_EQ(*code, 1);
    const std::string err = read_text(dir.path() / "err");
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_NE(err.find((dir.path() / "nope").string()), std::string::npos) << err;
  }
  fs::create_directories(dir.path() / "bad");
  fs::copy_file(kModel / "model.json", dir.path() / "bad" / "model.json");
  { std::ofstream(dir.path() / "bad" / "weights.pt") << "not a zip"; }
  test::ChildProcess node({(kBin / "stylecast-node").string(), "--model", (dir.path() / "bad").string()},
                          dir.path() / "out2", dir.path() / "err2");
  const auto code = node.wait_for_exit(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 1);
  const std::string err = read_text(dir.path() / "err2");
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_NE(err.find("weights.pt"), std::string::npos) << err;
}

// Shards behind a proxy: one simulator with 20 subjects, stylecast proxy, two nodes with
// --shard 0/2 and 1/2. Every subject is served by exactly the node its FNV-1a hash names, and
// by no other; each node says its shard and how many messages of the other shard it ignored.
// Killing node 1 stops only its subjects; a new node 1 serves them again.
TEST(NodeIntegration, TwoShardedNodesBehindAProxyServeEverySubjectExactlyOnce) {
  STYLECAST_SKIP_WITHOUT_BANDAI();
  TempDir dir;
  const fs::path scenario = dir.path() / "crowd.yaml";
  std::vector<std::string> ids;
  {
    std::ofstream os(scenario);
    os << "subjects:\n";
    for (int i = 0; i < 20; ++i) {
      ids.push_back("person-" + std::to_string(i));
      os << "  " << ids.back() << ": {bvh: " << take("walk_normal_001").string() << ", loop: true}\n";
    }
  }
  auto shard = [](const std::string& id) { return static_cast<int>(fnv1a64(id) % 2); };
  std::set<int> shards;
  for (const auto& id : ids) shards.insert(shard(id));
  ASSERT_EQ(shards.size(), 2u) << "both shards must have subjects";

  auto start = [&](const std::string& name, std::vector<std::string> argv) {
    argv.push_back("--endpoint-file");
    argv.push_back((dir.path() / (name + ".ep")).string());
    fs::remove(dir.path() / (name + ".ep"));
    auto p = std::make_unique<test::ChildProcess>(argv, dir.path() / (name + ".out"), dir.path() / (name + ".err"));
    const std::string ep = wait_endpoint(dir.path() / (name + ".ep"), *p, 20s);
    if (ep.empty()) throw std::runtime_error(name + " did not start: " + read_text(dir.path() / (name + ".err")));
    return std::make_pair(std::move(p), ep);
  };
  auto sim = start("sim", {(kBin / "stylecast-sim").string(), "--scenario", scenario.string(), "--pub",
                                     "tcp://127.0.0.1:*", "--quiet"});
  const std::string sim_ep = sim.second;
  auto proxy = start("proxy", {(kBin / "stylecast").string(), "proxy", "--sub", sim_ep, "--pub",
                                           "tcp://127.0.0.1:*", "--quiet"});
  const std::string proxy_ep = proxy.second;
  // Known endpoints (ipc paths in the scratch directory), so that each node can be given its
  // peer's before the peer runs, and a restarted node comes back where it was.
  auto node_ep = [&](int i) { return "ipc://" + (dir.path() / ("node-" + std::to_string(i) + ".sock")).string(); };
  auto node = [&](int i) {
    return start("node-" + std::to_string(i),
                 {(kBin / "stylecast-node").string(), "--sub", proxy_ep, "--sub", node_ep(1 - i), "--pub", node_ep(i),
                  "--model", kModel.string(), "--shard", std::to_string(i) + "/2", "--name",
                  "node-" + std::to_string(i), "--status-period", "0.25", "--adapt-steps", "0", "--quiet"});
  };
  auto node0 = node(0);
  auto node1 = node(1);
  ASSERT_EQ(node1.second, node_ep(1));

  transport::Context context;
  transport::Subscriber sub(context);
  sub.connect(node0.second);
  sub.connect(node1.second);
  sub.subscribe_prefix("prediction/");
  sub.subscribe_prefix("status/");
  std::map<std::string, std::map<std::string, int>> windows;  // subject -> node -> windows
  std::map<std::string, msgs::NodeStatus> status;
  auto receive_until = [&](const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto deadline = Clock::now() + timeout;
    while (Clock::now() < deadline && !done()) {
      auto r = sub.receive(50ms);
      if (!r || !*r) continue;
      if (auto* w = std::get_if<msgs::PredictedWindow>(&(*r)->message))
        ++windows[w->header().subject_id()][w->header().publisher_id()];
      if (auto* st = std::get_if<msgs::NodeStatus>(&(*r)->message)) status[st->header().publisher_id()] = *st;
    }
    return done();
  };
  auto all_served = [&](int at_least) {
    for (const auto& id : ids)
      if (windows[id]["node-" + std::to_string(shard(id))] < at_least) return false;
    return true;
  };
  // Each node hears the other: nothing unserved.
  auto none_unserved = [&] {
    for (const char* n : {"node-0", "node-1"}) {
      const auto it = status.find(n);
      if (it == status.end() || it->second.peer_shards_heard() != 1 || it->second.unserved_subject_count() != 0)
        return false;
    }
    return true;
  };
  ASSERT_TRUE(receive_until([&] { return all_served(3) && none_unserved(); }, 30s))
      << read_text(dir.path() / "node-0.err") << read_text(dir.path() / "node-1.err");
  for (const auto& id : ids)
    for (const auto& [from, n] : windows[id])
      EXPECT_EQ(from, "node-" + std::to_string(shard(id))) << id << ": " << n << " window(s) from the other shard";
  for (int i = 0; i < 2; ++i) {
    const msgs::NodeStatus& st = status["node-" + std::to_string(i)];
    EXPECT_EQ(st.shard_index(), static_cast<std::uint32_t>(i));
    EXPECT_EQ(st.shard_count(), 2u);
    EXPECT_GT(st.other_shard_messages(), 0u);
    for (const auto& subject : st.subjects()) EXPECT_EQ(shard(subject.subject_id()), i) << subject.subject_id();
  }

  // Node 1 killed: node 0 reports shard 1's subjects unserved within 1 s (by its status's own
  // publish time); shard 0 keeps its windows, shard 1 gets none; a new node 1 takes over.
  std::set<std::string> shard1;
  for (const auto& id : ids)
    if (shard(id) == 1) shard1.insert(id);
  node1.first->send_signal(SIGKILL);
  ASSERT_TRUE(node1.first->wait_for_exit(5s).has_value());
  const auto killed = std::chrono::system_clock::now();
  std::optional<double> reported_s;
  ASSERT_TRUE(receive_until(
      [&] {
        const msgs::NodeStatus& st = status["node-0"];
        if (st.unserved_subject_count() != shard1.size()) return false;
        const std::set<std::string> listed(st.unserved_subjects().begin(), st.unserved_subjects().end());
        if (listed != shard1) return false;
        reported_s = std::chrono::duration<double>(transport::to_system_time(st.header().publish_time()) - killed).count();
        return true;
      },
      5s))
      << "node 0 never reported shard 1's subjects unserved: " << status["node-0"].ShortDebugString();
  std::printf("node 0 reported shard 1 unserved %.0f ms after node 1 was killed\n", 1e3 * *reported_s);
  EXPECT_LT(*reported_s, 1.0);
  EXPECT_EQ(status["node-0"].peer_shards_heard(), 0u);
  receive_until([] { return false; }, 300ms);  // what node 1 sent before it died
  windows.clear();
  receive_until([] { return false; }, 1500ms);
  for (const auto& id : ids) {
    if (shard(id) == 0) {
      EXPECT_GT(windows[id]["node-0"], 0) << id;
    } else {
      EXPECT_EQ(windows[id].size(), 0u) << id;
    }
  }
  // Back on the same endpoint: this subscriber and node 0 reconnect by themselves, and shard
  // 1's subjects are served and heard again.
  auto node1b = node(1);
  windows.clear();
  status.erase("node-1");
  EXPECT_TRUE(receive_until([&] { return all_served(2) && none_unserved(); }, 20s))
      << read_text(dir.path() / "node-1.err") << status["node-0"].ShortDebugString();
  EXPECT_FALSE(proxy.first->wait_for_exit(0ms).has_value()) << read_text(dir.path() / "proxy.err");
}

// Every bad option value, on the command line or in the config file: one line on stderr that
// names the option and says what is allowed, exit code 2, nothing started.
TEST(NodeIntegration, EveryBadOptionIsOneLineNamingItAndExitsTwo) {
  TempDir dir;
  { std::ofstream(dir.path() / "bad.yaml") << "stride: -4\n"; }
  const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
      {{"--name", "bad/name"}, "--name: 'bad/name': use 1-64 characters of [A-Za-z0-9_.-]"},
      {{"--subjects", "ok", "no/slash"}, "--subjects: subject 'no/slash'"},
      {{"--status-period", "0"}, "--status-period: must be > 0 (seconds), got 0"},
      {{"--window", "-3"}, "--window: must be >= 0, got -3"},
      {{"--threads", "65"}, "--threads: must be in [1, 64], got 65"},
      {{"--max-message-bytes", "10"}, "--max-message-bytes: must be in [1024, 1073741824], got 10"},
      {{"--pub-hwm", "many"}, "--pub-hwm: 'many' is not a number"},
      {{"--adapt-max-seconds", "-1"}, "--adapt-max-seconds: must be in [0, 3600], got -1"},
      {{"--no-such-flag"}, "--no-such-flag"},
      {{"--shard", "2/2"}, "--shard: '2/2': the count N must be in [1, 4096] and the index I in [0, N-1]"},
      {{"--shard", "half"}, "--shard: 'half': write the shard as I/N"},
      {{"--config", (dir.path() / "bad.yaml").string()}, "bad.yaml: stride: must be >= 0, got -4"},
  };
  int i = 0;
  for (const auto& [args, expected] : cases) {
    std::vector<std::string> argv = {(kBin / "stylecast-node").string(), "--sub", "tcp://127.0.0.1:9", "--pub",
                                     "tcp://127.0.0.1:*"};
    argv.insert(argv.end(), args.begin(), args.end());
    const fs::path out = dir.path() / ("out" + std::to_string(i)), err_file = dir.path() / ("err" + std::to_string(i));
    ++i;
    test::ChildProcess node(argv, out, err_file);
    const auto code = node.wait_for_exit(20s);
    ASSERT_TRUE(code.has_value()) << args[0];
    EXPECT_EQ(*code, 2) << args[0];
    const std::string err = read_text(err_file);
    EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
    EXPECT_EQ(err.rfind("stylecast-node: error: ", 0), 0u) << err;
    EXPECT_NE(err.find(expected), std::string::npos) << err;
    EXPECT_EQ(err.find("terminate"), std::string::npos) << err;
  }
}

}  // namespace
}  // namespace stylecast
