// CURVE access control across processes: keys from `stylecast keygen`, a node that admits one
// publisher key and one subscriber key, a listed simulator and an unlisted one, subscribers
// with and without the keys. A second node with the same key that hears only the listed
// simulator is the reference: the guarded node's windows must equal it, window for window, so
// nothing of the intruder got in. Free ports (--endpoint-file), deadlines instead of sleeps,
// children killed by their destructors.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>

#include "child_process.hpp"
#include "float_rounding.hpp"
#include "integration_paths.hpp"
#include "process_files.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast_cli.hpp"

namespace stylecast {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using namespace test;  // integration_paths.hpp, process_files.hpp


#define REQUIRE_INPUTS()                                                                           \
  do {                                                                                             \
    if (!fs::exists(kModel / "weights.pt")) GTEST_SKIP() << "no model at " << kModel;              \
    if (!fs::exists(take("walk_normal_001"))) GTEST_SKIP() << "motion data not found at " << kBandai; \
  } while (0)

// `stylecast keygen` into dir; the public key it wrote.
std::string keygen(const fs::path& dir, const std::string& name) {
  const test::CommandResult r = test::run_stylecast("keygen --out '" + dir.string() + "' --name " + name);
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return transport::load_public_key(dir / (name + ".pub"));
}

struct Received {
  // "node/subject" -> first frame -> window
  std::map<std::string, std::map<std::uint64_t, msgs::PredictedWindow>> windows;
  std::map<std::string, msgs::NodeStatus> status;                                 // node -> latest
  int messages = 0;
};

// Everything queued, after waiting up to `wait` for the first message.
void take_in(transport::Subscriber& sub, Received& into, std::chrono::milliseconds wait = 0ms) {
  for (auto r = sub.receive(wait); r; r = sub.receive(0ms)) {
    ++into.messages;
    if (!*r) continue;
    if (auto* w = std::get_if<msgs::PredictedWindow>(&(*r)->message))
      into.windows[w->header().publisher_id() + "/" + w->header().subject_id()][w->first_frame_index()] = *w;
    if (auto* s = std::get_if<msgs::NodeStatus>(&(*r)->message)) into.status[s->header().publisher_id()] = *s;
  }
}

const msgs::SubjectStatus* subject_status(const msgs::NodeStatus& status, const std::string& subject) {
  for (const auto& s : status.subjects())
    if (s.subject_id() == subject) return &s;
  return nullptr;
}

TEST(SecurityIntegration, OnlyTheListedPublisherIsHeardAndOnlyTheListedSubscriberServed) {
  REQUIRE_INPUTS();
  TempDir dir;
  const fs::path keys = dir.path() / "keys", publishers = dir.path() / "publishers", subscribers = dir.path() / "subscribers";
  const std::string node_key = keygen(keys, "node");
  const std::string sim_a_key = keygen(keys, "sim-a");
  const std::string sim_b_key = keygen(keys, "sim-b");
  const std::string viewer_key = keygen(keys, "viewer");
  const std::string stranger_key = keygen(keys, "stranger");
  fs::create_directories(publishers);
  fs::create_directories(subscribers);
  fs::copy_file(keys / "sim-a.pub", publishers / "sim-a.pub");
  fs::copy_file(keys / "viewer.pub", subscribers / "viewer.pub");

  // The listed simulator: walker walks. The unlisted one: its own subject, walker poses of
  // another take and, from 0.5 s, a style demonstration for walker (latched: re-sent 4 times a
  // second), everything the node would act on if it heard it.
  auto start_sim = [&](const std::string& name, std::vector<std::string> args) {
    std::vector<std::string> argv = {(kBin / "stylecast-sim").string(), "--pub", "tcp://127.0.0.1:*", "--endpoint-file",
                                     (dir.path() / (name + ".ep")).string(), "--publisher-id", name, "--quiet",
                                     "--curve-key", (keys / (name + ".key")).string(), "--curve-server-key",
                                     (keys / "node.pub").string()};
    argv.insert(argv.end(), args.begin(), args.end());
    return std::make_unique<test::ChildProcess>(argv, dir.path() / (name + ".out"), dir.path() / (name + ".err"));
  };
  auto sim_a = start_sim("sim-a", {"--bvh", take("walk_normal_001").string(), "--subject", "walker", "--loop"});
  const fs::path scenario = dir.path() / "intruder.yaml";
  std::ofstream(scenario) << "subjects:\n  intruder: {bvh: " << take("walk_active_001").string() << ", loop: true}\n"
                          << "  walker: {bvh: " << take("walk_elderly_001").string() << ", loop: true}\n"
                          << "events:\n  - {at: 0.5, subject: walker, style_demo: {bvh: "
                          << take("walk_elderly_002").string() << ", from: 0, to: 60, name: hijacked}}\n";
  auto sim_b = start_sim("sim-b", {"--scenario", scenario.string()});
  const std::string ep_a = wait_endpoint(dir.path() / "sim-a.ep", *sim_a, 10s);
  const std::string ep_b = wait_endpoint(dir.path() / "sim-b.ep", *sim_b, 10s);
  ASSERT_FALSE(ep_a.empty()) << read_text(dir.path() / "sim-a.err");
  ASSERT_FALSE(ep_b.empty()) << read_text(dir.path() / "sim-b.err");

  auto start_node = [&](const std::string& name, std::vector<std::string> args) {
    std::vector<std::string> argv = {(kBin / "stylecast-node").string(), "--name", name, "--pub", "tcp://127.0.0.1:*",
                                     "--endpoint-file", (dir.path() / (name + ".ep")).string(), "--model",
                                     kModel.string(), "--stride", "1", "--status-period", "0.25", "--log-period", "0",
                                     "--curve-key", (keys / "node.key").string(), "--allow-publishers",
                                     publishers.string()};
    argv.insert(argv.end(), args.begin(), args.end());
    return std::make_unique<test::ChildProcess>(argv, dir.path() / (name + ".out"), dir.path() / (name + ".err"));
  };
  // The guarded node hears both simulators; the reference (same key, any subscriber) only the listed one.
  auto guarded = start_node("guarded", {"--sub", ep_a, ep_b, "--allow-subscribers", subscribers.string()});
  auto reference = start_node("reference", {"--sub", ep_a});
  const std::string ep_guarded = wait_endpoint(dir.path() / "guarded.ep", *guarded, 20s);
  const std::string ep_reference = wait_endpoint(dir.path() / "reference.ep", *reference, 20s);
  ASSERT_FALSE(ep_guarded.empty()) << read_text(dir.path() / "guarded.err");
  ASSERT_FALSE(ep_reference.empty()) << read_text(dir.path() / "reference.err");

  // Subscribers: the listed viewer (of both nodes), a stranger who has the node's public key
  // but is not listed, and one without CURVE.
  transport::Context context;
  auto subscriber = [&](std::optional<std::string> own, const std::vector<std::string>& endpoints) {
    transport::SocketOptions options;
    if (own) options.curve = transport::curve_client_options(transport::load_key_pair(keys / (*own + ".key")), node_key);
    auto sub = std::make_unique<transport::Subscriber>(context, options);
    for (const auto& e : endpoints) sub->connect(e);
    sub->subscribe_prefix("prediction/");
    sub->subscribe_prefix("status/");
    return sub;
  };
  auto viewer = subscriber("viewer", {ep_guarded, ep_reference});
  auto stranger = subscriber("stranger", {ep_guarded});
  auto plain = subscriber(std::nullopt, {ep_guarded});

  Received seen, unlisted_seen, plain_seen;
  auto guarded_log = [&] { return read_text(dir.path() / "guarded.err"); };
  // Windows of walker from both nodes (--stride 1: one per frame, so both have every frame's),
  // compared once both have the same state: the style of a HISTORY subject is encoded from its
  // last 60 frames (the model's demo_length) and re-encoded every 30 frames on frames the
  // nodes agree on, so 100 frames after the later node joined.
  constexpr std::uint64_t kWarmUpFrames = 100;
  auto comparable = [&] {
    auto& g = seen.windows["guarded/walker"];
    auto& r = seen.windows["reference/walker"];
    if (g.empty() || r.empty()) return 0;
    const std::uint64_t from = std::max(g.begin()->first, r.begin()->first) + kWarmUpFrames;
    int n = 0;
    for (const auto& [frame, w] : g)
      if (frame >= from && r.count(frame)) ++n;
    return n;
  };
  auto done = [&] {
    const auto it = seen.status.find("guarded");
    return comparable() >= 15 && it != seen.status.end() && it->second.auth().publishers_rejected() > 0 &&
           it->second.auth().subscribers_rejected() > 0 && stranger->handshake_failure_count() > 0 &&
           plain->handshake_failure_count() > 0 && it->second.auth().subscriber_handshake_failures() > 0 &&
           guarded_log().find("a subscriber's handshake on tcp://") != std::string::npos &&
           guarded_log().find(sim_b_key) != std::string::npos &&
           guarded_log().find(stranger_key) != std::string::npos;
  };
  const auto deadline = Clock::now() + 40s;
  while (Clock::now() < deadline && !done()) {
    take_in(*viewer, seen, 20ms);
    // Receiving is what lets the refused ones notice and retry (with back-off).
    take_in(*stranger, unlisted_seen);
    take_in(*plain, plain_seen);
  }
  const std::string log = guarded_log();
  // On a timeout the checks below still say what was wrong.
  EXPECT_TRUE(done()) << comparable() << " comparable windows\n--- guarded:\n"
                      << log << "\n--- reference:\n" << read_text(dir.path() / "reference.err");

  // The listed publisher is heard, the unlisted one never: no intruder, walker's windows are the
  // reference's, its style never switched.
  const auto& guarded_windows = seen.windows["guarded/walker"];
  const auto& reference_windows = seen.windows["reference/walker"];
  EXPECT_EQ(seen.windows.size(), 2u) << "windows of a subject other than walker";
  EXPECT_EQ(seen.windows.count("guarded/intruder"), 0u);
  ASSERT_FALSE(guarded_windows.empty());
  ASSERT_FALSE(reference_windows.empty());
  for (const auto& [frame, w] : guarded_windows) {
    EXPECT_EQ(w.style().source(), msgs::STYLE_SOURCE_HISTORY) << "frame " << frame << ": style " << w.style().name();
  }
  const std::uint64_t from = std::max(guarded_windows.begin()->first, reference_windows.begin()->first) + kWarmUpFrames;
  int compared = 0;
  for (const auto& [frame, w] : guarded_windows) {
    const auto it = reference_windows.find(frame);
    if (frame < from || it == reference_windows.end()) continue;
    ++compared;
    ASSERT_EQ(w.joint_positions_size(), it->second.joint_positions_size());
    const msgs::PredictedWindow& pa = w;  // structured bindings cannot be captured in C++17 (clang)
    const msgs::PredictedWindow& pb = it->second;
    const auto d = test::difference(pa.joint_positions_size(), [&](int i) { return pa.joint_positions(i); },
                                    [&](int i) { return pb.joint_positions(i); });
    // Float rounding only (tests/support/float_rounding.hpp): a few ulps of the largest
    // coordinate. An intruder's frames moved the windows by ~170 cm when its key was listed.
    EXPECT_LE(d.max_abs_diff, d.tolerance()) << "frame " << frame << ": the guarded node's window differs from the reference's";
  }
  EXPECT_GE(compared, 15);

  const msgs::NodeStatus& status = seen.status["guarded"];
  EXPECT_EQ(status.subjects_size(), 1) << status.ShortDebugString();
  const msgs::SubjectStatus* walker = subject_status(status, "walker");
  ASSERT_NE(walker, nullptr);
  EXPECT_EQ(walker->current_style().source(), msgs::STYLE_SOURCE_HISTORY);
  EXPECT_EQ(walker->rejected_size(), 0) << walker->ShortDebugString();
  EXPECT_EQ(subject_status(status, "intruder"), nullptr);
  EXPECT_EQ(status.unattributed_rejected_size(), 0);
  EXPECT_GE(status.auth().publishers_accepted(), 1u);
  EXPECT_GE(status.auth().publishers_rejected(), 1u);
  EXPECT_GE(status.auth().subscribers_accepted(), 1u);
  EXPECT_GE(status.auth().subscribers_rejected(), 1u);
  EXPECT_EQ(status.auth().allowed_publishers(), 1u);
  EXPECT_EQ(status.auth().allowed_subscribers(), 1u);
  EXPECT_FALSE(status.auth().last_rejected_key().empty());
  // The sockets' own events: sim-b's refusal on the subscription; on the publishing side the
  // stranger's refusal and the plain subscriber, which never reached the authenticator.
  EXPECT_GE(status.auth().publisher_handshake_failures(), 1u);
  EXPECT_GE(status.auth().subscriber_handshake_failures(), 1u);

  // The rejections are in the log, with the keys; the listed keys were accepted.
  EXPECT_NE(log.find("CURVE: rejected publisher key " + sim_b_key), std::string::npos) << log;
  EXPECT_NE(log.find("CURVE: rejected subscriber key " + stranger_key), std::string::npos) << log;
  EXPECT_NE(log.find("CURVE: accepted publisher 'sim-a' (key " + sim_a_key + ")"), std::string::npos) << log;
  EXPECT_NE(log.find("CURVE: accepted subscriber 'viewer' (key " + viewer_key + ")"), std::string::npos) << log;
  EXPECT_NE(log.find("a subscriber's handshake on tcp://127.0.0.1:"), std::string::npos) << log;

  // The subscribers without a listed key (or without CURVE) got nothing at all.
  take_in(*stranger, unlisted_seen);
  take_in(*plain, plain_seen);
  EXPECT_EQ(unlisted_seen.messages, 0);
  EXPECT_EQ(plain_seen.messages, 0);
  ASSERT_TRUE(stranger->last_handshake_failure());
  EXPECT_NE(stranger->last_handshake_failure()->reason.find("refused"), std::string::npos)
      << stranger->last_handshake_failure()->reason;

  // A clean stop: the authenticator's thread ends with the node.
  guarded->send_signal(SIGTERM);
  const auto code = guarded->wait_for_exit(10s);
  ASSERT_TRUE(code.has_value()) << "the guarded node did not stop";
  EXPECT_EQ(*code, 0) << guarded_log();
}

TEST(SecurityIntegration, BadSecuritySettingsStopTheProcessesWithAClearMessage) {
  TempDir dir;
  keygen(dir.path(), "node");
  const fs::path corrupt = dir.path() / "corrupt.key";
  std::ofstream(corrupt) << "curve\n    public-key = \"tooshort\"\n";

  auto run = [&](const std::string& program, const std::vector<std::string>& args) {
    std::vector<std::string> argv = {(kBin / program).string()};
    argv.insert(argv.end(), args.begin(), args.end());
    test::ChildProcess p(argv, dir.path() / "out", dir.path() / "err");
    const auto code = p.wait_for_exit(30s);
    return std::make_pair(code.value_or(-1), read_text(dir.path() / "err"));
  };
  const std::string node_key = (dir.path() / "node.key").string();
  {
    const auto [code, err] = run("stylecast-node", {"--curve-key", node_key});
    EXPECT_EQ(code, 2);
    EXPECT_NE(err.find("--curve-key needs --allow-publishers"), std::string::npos) << err;
  }
  {
    const auto [code, err] = run("stylecast-node", {"--allow-publishers", dir.path().string()});
    EXPECT_EQ(code, 2);
    EXPECT_NE(err.find("an allow-list needs --curve-key"), std::string::npos) << err;
  }
  if (fs::exists(kModel / "weights.pt")) {
    const auto [code, err] = run("stylecast-node", {"--model", kModel.string(), "--pub", "tcp://127.0.0.1:*",
                                                    "--curve-key", corrupt.string(), "--allow-publishers",
                                                    (dir.path() / "node.pub").string()});
    EXPECT_EQ(code, 1);
    EXPECT_NE(err.find(corrupt.string() + ":2: public-key"), std::string::npos) << err;
  }
  {
    const auto [code, err] = run("stylecast-sim", {"--bvh", take("walk_normal_001").string(), "--curve-key", node_key});
    EXPECT_EQ(code, 2);
    EXPECT_NE(err.find("needs both --curve-key"), std::string::npos) << err;
  }
}

}  // namespace
}  // namespace stylecast
