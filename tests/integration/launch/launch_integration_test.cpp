// `stylecast launch` end to end with small launch files of sh/sleep processes: output
// prefixes, a required process dying, --duration, SIGINT forwarding, nothing left behind.
// Every process records its pid in a file; after the launcher exits, kill(pid, 0) must fail.
// Waits are polls against deadlines; the launcher is killed by its guard if a test fails early.
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "process_files.hpp"
#include "child_process.hpp"

namespace stylecast::launch {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

const fs::path kStylecast = fs::path(STYLECAST_BIN_DIR) / "stylecast";
const fs::path kSource = STYLECAST_SOURCE_DIR;

fs::path data_dir() {
  if (const char* env = std::getenv("STYLECAST_DATA")) return env;
  return STYLECAST_DATA_DIR;
}

// Skips a test of the real pipeline when a piece of it is absent, saying which.
#define REQUIRE_PIPELINE(data_folder, model_dir)                                                          \
  do {                                                                                                  \
    for (const char* b : {"stylecast-sim", "stylecast-node"})                                           \
      if (!fs::exists(fs::path(STYLECAST_BIN_DIR) / b)) GTEST_SKIP() << b << " is not built";           \
    if (!fs::exists(data_dir() / (data_folder)))                                                        \
      GTEST_SKIP() << "motion data not found at " << data_dir() / (data_folder)                         \
                   << "; run scripts/fetch-data or set STYLECAST_DATA";                                 \
    if (!fs::exists(kSource / (model_dir) / "model.json")) GTEST_SKIP() << "no model in " << (model_dir); \
  } while (0)

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

using test::TempDir;

// A launch of `stylecast launch FILE ARGS...` in a temp dir, output to files.
class Launch {
 public:
  Launch(const TempDir& dir, const std::string& yaml, std::vector<std::string> extra = {})
      : dir_(dir), file_(dir / "test.yaml") {
    std::ofstream(file_) << yaml;
    std::vector<std::string> argv = {kStylecast.string(), "launch", file_.string()};
    argv.insert(argv.end(), extra.begin(), extra.end());
    process_ = std::make_unique<test::ChildProcess>(argv, dir / "out.txt", dir / "err.txt");
  }
  std::optional<int> wait(std::chrono::milliseconds timeout) { return process_->wait_for_exit(timeout); }
  void signal(int s) { process_->send_signal(s); }
  std::string out() const { return read_text(dir_ / "out.txt"); }
  std::string err() const { return read_text(dir_ / "err.txt"); }

 private:
  const TempDir& dir_;
  fs::path file_;
  std::unique_ptr<test::ChildProcess> process_;
};

// Waits until the file holds a pid (a line ending in '\n'); 0 on timeout.
pid_t wait_for_pid(const fs::path& path, std::chrono::milliseconds timeout = 10s) {
  const auto deadline = Clock::now() + timeout;
  for (;;) {
    const std::string text = read_text(path);
    if (!text.empty() && text.back() == '\n') return static_cast<pid_t>(std::stol(text));
    if (Clock::now() >= deadline) return 0;
    std::this_thread::sleep_for(10ms);
  }
}

bool alive(pid_t pid) { return ::kill(pid, 0) == 0 || errno != ESRCH; }

// A process gone from the table (reaped: the launcher waits for its children; an orphaned
// grandchild is reaped by init, which may take a moment after SIGKILL).
bool gone_soon(pid_t pid, std::chrono::milliseconds timeout = 10s) {
  if (pid <= 0) return false;  // no pid recorded
  const auto deadline = Clock::now() + timeout;
  while (alive(pid)) {
    if (Clock::now() >= deadline) return false;
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

// sh that writes its pid to FILE, then runs BODY.
std::string sh_process(const std::string& name, const fs::path& pid_file, const std::string& body,
                       const std::string& extra = "") {
  return "  - name: " + name + "\n    exec: sh\n    args: [-c, 'echo $$ > " + pid_file.string() + "; " + body +
         "']\n" + extra;
}

TEST(LaunchIntegration, RequiredProcessExitingNonZeroStopsEverythingAndIsNamed) {
  TempDir dir;
  Launch sut(dir,
             "processes:\n" + sh_process("steady", dir / "steady.pid", "exec sleep 100") +
                 sh_process("worker", dir / "worker.pid", "echo hello; echo oops >&2; sleep 0.5; exit 7"));
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value()) << "launcher still running\n" << sut.err();
  EXPECT_EQ(*code, 3) << sut.err();
  EXPECT_NE(sut.err().find("launch: required process 'worker' exited with 7"), std::string::npos) << sut.err();
  EXPECT_NE(sut.out().find("[worker] hello\n"), std::string::npos) << sut.out();
  EXPECT_NE(sut.err().find("[worker] oops\n"), std::string::npos) << sut.err();
  const pid_t steady = wait_for_pid(dir / "steady.pid", 0ms);
  const pid_t worker = wait_for_pid(dir / "worker.pid", 0ms);
  ASSERT_GT(steady, 0);
  ASSERT_GT(worker, 0);
  EXPECT_TRUE(gone_soon(steady)) << "steady (pid " << steady << ") left behind";
  EXPECT_TRUE(gone_soon(worker));
}

TEST(LaunchIntegration, EveryLineIsPrefixedAndAPartialLastLineIsKept) {
  TempDir dir;
  Launch sut(dir, "processes:\n"
                  "  - {name: talker, exec: sh, required: false, args: [-c, 'printf \"one\\ntwo\\nthree\"']}\n"
                  "  - {name: py, exec: /bin/sh, required: false, args: [-c, 'echo x; echo y >&2'], env: {A: b}}\n");
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << sut.err();
  EXPECT_NE(sut.out().find("[talker] one\n[talker] two\n"), std::string::npos) << sut.out();
  EXPECT_NE(sut.out().find("[talker] three\n"), std::string::npos) << sut.out();  // flushed at end of output
  EXPECT_NE(sut.out().find("[py] x\n"), std::string::npos) << sut.out();
  EXPECT_NE(sut.err().find("[py] y\n"), std::string::npos) << sut.err();
  EXPECT_NE(sut.err().find("launch: done (finished)"), std::string::npos) << sut.err();
}

TEST(LaunchIntegration, ProcessKilledBySignalIsNamedWithTheSignal) {
  TempDir dir;
  Launch sut(dir, "processes:\n" + sh_process("crash", dir / "crash.pid", "kill -SEGV $$"));
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 3);
  EXPECT_NE(sut.err().find("launch: required process 'crash' was killed by signal 11 (SIGSEGV)"), std::string::npos)
      << sut.err();
}

TEST(LaunchIntegration, NotRequiredProcessEndingLeavesTheOthersRunningUntilDuration) {
  TempDir dir;
  const auto start = Clock::now();
  Launch sut(dir,
             "processes:\n" + sh_process("long", dir / "long.pid", "exec sleep 100") +
                 sh_process("short", dir / "short.pid", "exit 2", "    required: false\n"),
             {"--duration", "1.5"});
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << sut.err();
  EXPECT_GE(Clock::now() - start, 1400ms);  // 'short' ending did not stop the launch
  EXPECT_NE(sut.err().find("process 'short' exited with 2 (not required"), std::string::npos) << sut.err();
  EXPECT_NE(sut.err().find("--duration 1.5 s reached"), std::string::npos) << sut.err();
  EXPECT_TRUE(gone_soon(wait_for_pid(dir / "long.pid", 0ms)));
}

TEST(LaunchIntegration, DurationStopsEveryProcessAndTheirChildren) {
  TempDir dir;
  const auto start = Clock::now();
  // 'parent' leaves a background child in its process group; SIGTERM to the group reaches it.
  Launch sut(dir,
             "processes:\n" + sh_process("a", dir / "a.pid", "exec sleep 100") +
                 sh_process("parent", dir / "parent.pid",
                            "sleep 100 & echo $! > " + (dir / "grandchild.pid").string() + "; wait"),
             {"--duration", "1"});
  const pid_t grandchild = wait_for_pid(dir / "grandchild.pid");
  ASSERT_GT(grandchild, 0);
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << sut.err();
  EXPECT_LT(Clock::now() - start, 10s);  // stopped by SIGTERM, not after the grace period
  EXPECT_TRUE(gone_soon(wait_for_pid(dir / "a.pid", 0ms)));
  EXPECT_TRUE(gone_soon(wait_for_pid(dir / "parent.pid", 0ms)));
  EXPECT_TRUE(gone_soon(grandchild)) << "grandchild " << grandchild << " left behind";
}

TEST(LaunchIntegration, SigintIsForwardedToEveryProcess) {
  TempDir dir;
  // 'polite' exits 0 only on SIGINT (SIGTERM would end it without the line).
  Launch sut(dir, "processes:\n" +
                      sh_process("polite", dir / "polite.pid",
                                 "trap \"echo got-int; exit 0\" INT; while :; do sleep 0.05; done") +
                      sh_process("plain", dir / "plain.pid", "exec sleep 100"));
  const pid_t polite = wait_for_pid(dir / "polite.pid");
  const pid_t plain = wait_for_pid(dir / "plain.pid");
  ASSERT_GT(polite, 0);
  ASSERT_GT(plain, 0);
  sut.signal(SIGINT);
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << sut.err();
  EXPECT_NE(sut.out().find("[polite] got-int\n"), std::string::npos) << sut.out() << sut.err();
  EXPECT_NE(sut.err().find("SIGINT received"), std::string::npos) << sut.err();
  EXPECT_TRUE(gone_soon(polite));
  EXPECT_TRUE(gone_soon(plain));
}

TEST(LaunchIntegration, ProcessIgnoringSigtermIsKilledAfterTheGracePeriod) {
  TempDir dir;
  const auto start = Clock::now();
  Launch sut(dir,
             "processes:\n" + sh_process("stubborn", dir / "stubborn.pid",
                                         "trap \"\" TERM INT; while :; do sleep 0.05; done"),
             {"--duration", "0.5", "--grace", "0.5"});
  const pid_t stubborn = wait_for_pid(dir / "stubborn.pid");
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0);
  EXPECT_LT(Clock::now() - start, 10s);
  EXPECT_NE(sut.err().find("'stubborn' did not stop within 0.5 s; sending SIGKILL"), std::string::npos) << sut.err();
  EXPECT_TRUE(gone_soon(stubborn));
}

TEST(LaunchIntegration, EndpointsAreFreeDistinctPortsAndTheSameForTheSameName) {
  TempDir dir;
  Launch sut(dir,
             "processes:\n"
             "  - {name: a, exec: sh, required: false, args: [-c, 'echo ${endpoint:sim} ${endpoint:node}']}\n"
             "  - {name: b, exec: sh, required: false, args: [-c, 'echo ${endpoint:sim}']}\n",
             {"--duration", "5"});
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << sut.err();  // every process ended
  const std::string out = sut.out();
  std::smatch a, b;
  ASSERT_TRUE(std::regex_search(out, a, std::regex(R"(\[a\] tcp://127\.0\.0\.1:(\d+) tcp://127\.0\.0\.1:(\d+))")))
      << out;
  ASSERT_TRUE(std::regex_search(out, b, std::regex(R"(\[b\] tcp://127\.0\.0\.1:(\d+))"))) << out;
  EXPECT_NE(a[1].str(), a[2].str());
  EXPECT_EQ(a[1].str(), b[1].str());
}

TEST(LaunchIntegration, BadLaunchFileNamesFileAndLineAndStartsNothing) {
  TempDir dir;
  Launch sut(dir, "processes:\n  - name: a\n    exec: sh\n    args: [-c, 'touch " + (dir / "ran").string() +
                      "']\n    arguments: [x]\n");
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 1);
  EXPECT_NE(sut.err().find("test.yaml:5: unknown key 'arguments' in a process"), std::string::npos) << sut.err();
  EXPECT_FALSE(fs::exists(dir / "ran"));
}

TEST(LaunchIntegration, MissingExecutableStopsTheOthers) {
  TempDir dir;
  Launch sut(dir, "processes:\n" + sh_process("first", dir / "first.pid", "exec sleep 100") +
                      "  - {name: second, exec: ./no-such-binary}\n");
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 1);
  EXPECT_NE(sut.err().find("process 'second': " + (dir / "no-such-binary").string() + " does not exist"),
            std::string::npos)
      << sut.err();
  EXPECT_FALSE(fs::exists(dir / "first.pid"));  // checked before anything started
}

TEST(LaunchIntegration, MissingDataIsOneLineSayingWhereToGetIt) {
  TempDir dir;
  ::setenv("STYLECAST_DATA", (dir / "no-data").c_str(), 1);
  Launch sut(dir, "requires_data: [bandai2]\nprocesses:\n  - {name: a, exec: sh, args: [-c, 'exit 0']}\n");
  ::unsetenv("STYLECAST_DATA");
  const auto code = sut.wait(20s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 4);
  const std::string err = sut.err();
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_NE(err.find("'bandai2'"), std::string::npos) << err;
  EXPECT_NE(err.find("scripts/fetch-data"), std::string::npos) << err;
  EXPECT_NE(err.find("STYLECAST_DATA"), std::string::npos) << err;
}

// The live scorer against a real simulator + node: every horizon is scored, and latencies
// are reported. The scorer is the required process: its --duration ends the launch.
TEST(LaunchPipeline, ScorerScoresALiveNodeAgainstZeroVelocity) {
  REQUIRE_PIPELINE("bandai2", "models/bandai-locomotion");
  TempDir dir;
  const std::string take = (data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh").string();
  Launch sut(dir,
             "processes:\n"
             "  - name: sim\n"
             "    exec: ${bin}/stylecast-sim\n"
             "    args: [--bvh, \"" + take + "\", --subject, walker, --loop, --pub, \"${endpoint:sim}\", --quiet]\n"
             "    required: false\n"
             "  - name: node\n"
             "    exec: ${bin}/stylecast-node\n"
             "    args: [--sub, \"${endpoint:sim}\", --pub, \"${endpoint:node}\", --quiet, --model, \"" +
                 (kSource / "models" / "bandai-locomotion").string() + "\"]\n"
             "    required: false\n"
             "  - name: score\n"
             "    exec: ${bin}/stylecast\n"
             "    args: [topic, score, --json, --quiet, --duration, 6, --sub, \"${endpoint:sim}\", --sub, \"${endpoint:node}\"]\n",
             {"--duration", "30"});
  const auto code = sut.wait(60s);
  ASSERT_TRUE(code.has_value());
  EXPECT_EQ(*code, 0) << sut.err();
  std::istringstream lines(sut.out());
  std::string line;
  int rolling = 0;
  std::optional<nlohmann::json> total;
  while (std::getline(lines, line)) {
    const std::string prefix = "[score] ";
    if (line.rfind(prefix, 0) != 0) continue;
    const auto j = nlohmann::json::parse(line.substr(prefix.size()));
    EXPECT_EQ(j.at("subject"), "walker");
    if (j.at("record") == "rolling") ++rolling;
    if (j.at("record") == "total") total = j;
  }
  EXPECT_GE(rolling, 3) << sut.out();
  ASSERT_TRUE(total.has_value()) << sut.out();
  EXPECT_GT(total->at("windows").get<int>(), 5);
  ASSERT_EQ(total->at("horizons").size(), 3u);
  const std::vector<int> frames = {3, 6, 10};  // 100/200/333 ms at 30 fps
  for (std::size_t h = 0; h < 3; ++h) {
    const auto& horizon = total->at("horizons")[h];
    EXPECT_EQ(horizon.at("frames").get<int>(), frames[h]);
    EXPECT_GT(horizon.at("samples").get<int>(), 0) << horizon;
    EXPECT_TRUE(horizon.at("model_mm").is_number()) << horizon;
    EXPECT_TRUE(horizon.at("zero_velocity_mm").is_number()) << horizon;
    EXPECT_GT(horizon.at("zero_velocity_mm").get<double>(), 0.0);  // a walk moves
  }
  // A third of a second into a walk the model is nearer the real pose than holding it still.
  const auto& far = total->at("horizons")[2];
  EXPECT_LT(far.at("model_mm").get<double>(), far.at("zero_velocity_mm").get<double>()) << far;
  // Latencies are measured: a window leaves after its last frame arrived, within the 100 ms
  // a window of 10 frames at 30 fps leaves for it (on this machine a few ms; ASan tens).
  for (const char* latency : {"window_latency_ms", "compute_latency_ms"}) {
    const auto& l = total->at(latency);
    EXPECT_GT(l.at("samples").get<int>(), 0) << latency;
    EXPECT_GT(l.at("mean").get<double>(), 0.0) << latency;
    EXPECT_LT(l.at("mean").get<double>(), 100.0) << latency;
  }
}

// The one-command demo runs, switches styles and prints score rows for both subjects.
TEST(LaunchPipeline, DemoLaunchFileRunsAndScoresBothSubjects) {
  REQUIRE_PIPELINE("bandai2", "models/bandai-locomotion");
  const fs::path demo = kSource / "launch" / "demo.yaml";
  TempDir dir;
  test::ChildProcess sut({kStylecast.string(), "launch", demo.string(), "--duration", "10"}, dir / "out.txt",
                         dir / "err.txt");
  const auto code = sut.wait_for_exit(60s);
  ASSERT_TRUE(code.has_value());
  const std::string out = read_text(dir / "out.txt"), err = read_text(dir / "err.txt");
  EXPECT_EQ(*code, 0) << err;
  EXPECT_TRUE(std::regex_search(out, std::regex(R"(\[score\] +[0-9.]+ +walker +\S+ +[0-9]+ +[0-9]+ \|)"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex(R"(\[score\] +[0-9.]+ +strider +elderly)"))) << out;
  // The 5 s switch reaches the node; the demonstrations applied once adapted (the first ones at
  // least: under ASan an adaptation takes its whole 2-s budget, and the 10 s may end first).
  EXPECT_NE(err.find("adapting to demonstration 'active'"), std::string::npos) << err;
  EXPECT_NE(err.find("style now STYLE_SOURCE_DEMONSTRATION 'elderly', adapted in"), std::string::npos) << err;
  EXPECT_NE(err.find("launch: done (duration): sim exited with 0, node exited with 0, score exited with 0, "
                     "view exited with 0"),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("Foxglove: open ws://127.0.0.1:8765"), std::string::npos) << err;  // the view says where
  EXPECT_NE(err.find("page: http://127.0.0.1:8765/"), std::string::npos) << err;        // and the page
}

// The H3.6M launch file: one subject at 25 fps, horizons in whole frames (80/200/320 ms).
TEST(LaunchPipeline, H36mLaunchFileRunsAndScores) {
  REQUIRE_PIPELINE("h36m", "models/h36m");
  const fs::path file = kSource / "launch" / "h36m.yaml";
  TempDir dir;
  test::ChildProcess sut({kStylecast.string(), "launch", file.string(), "--duration", "7"}, dir / "out.txt",
                         dir / "err.txt");
  const auto code = sut.wait_for_exit(60s);
  ASSERT_TRUE(code.has_value());
  const std::string out = read_text(dir / "out.txt"), err = read_text(dir / "err.txt");
  EXPECT_EQ(*code, 0) << err;
  EXPECT_NE(out.find("[score] horizons of S5: 2/5/8 frames ahead = 80/200/320 ms (25 fps)"), std::string::npos) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex(R"(\[score\] +[0-9.]+ +S5 +\S+ +[0-9]+ +[0-9]+ \| +[0-9.]+ +[0-9.]+ +[0-9.]+ \|)")))
      << out;
}

}  // namespace
}  // namespace stylecast::launch
