// bench_soak: a bounded soak of stylecast-node under faults (a program, not a test; the ctest
// soak_smoke runs 60 s of it with pass/fail bounds). Starts stylecast-sim with N subjects at
// 30 fps with faults on (every kind, rig freezes included) and stylecast-node, subscribes to
// both, and every --period seconds records:
//   - the node's resident memory (VmRSS of /proc/<pid>/status),
//   - windows received vs expected: expected = frames the simulator produced in the period
//     (the growth of each subject's header.sequence, drops included, freezes not) / stride,
//     and windows published (the node's own windows_out, from its status),
//   - latency p50/p99: the simulator's publish_time of the last observed frame (a window's
//     first_frame_index - 1) to the window's receipt here, one clock.
// Prints a row per period as it goes, then a JSON summary (stdout, and --json FILE).
// Memory "start" is the first sample after one period of serving (the subjects' state and
// queues are built by then), "end" the last one.
//
// Usage: bench_soak [--minutes M (10)] [--seconds S] [--subjects N (50)] [--period S (30)]
//                   [--stride K (10)] [--no-faults] [--take FILE.bvh] [--model DIR] [--json FILE]
//                   [--max-rss-growth-mib X] [--min-window-fraction F] [--keep-logs DIR]
// Exit codes: 0 done (and within the bounds given), 1 a bound missed or a process died,
// 2 bad command line, 77 take or model absent (the ctest counts it as skipped).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "child_process.hpp"
#include "process_files.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace fs = std::filesystem;
using namespace stylecast;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using SysClock = std::chrono::system_clock;

namespace {

struct Options {
  double seconds = 600;
  int subjects = 50;
  double period_s = 30;
  int stride = 10;
  bool faults = true;
  fs::path take = fs::path(STYLECAST_DATA_DIR) / "bandai2" / "dataset-2_walk_normal_001.bvh";
  fs::path model = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  fs::path json;
  fs::path keep_logs;
  std::optional<double> max_rss_growth_mib, min_window_fraction;
};

constexpr const char* kUsage =
    "usage: bench_soak [--minutes M (10)] [--seconds S] [--subjects N (50)] [--period S (30)] [--stride K (10)]\n"
    "                  [--no-faults] [--take FILE.bvh] [--model DIR] [--json FILE]\n"
    "                  [--max-rss-growth-mib X] [--min-window-fraction F] [--keep-logs DIR]\n";

/// The simulator's faults during the soak: every kind at a few percent, a 0.5 s freeze of the
/// rig every 30 s.
const std::vector<std::string> kFaults = {"--drop",   "0.02", "--duplicate", "0.02", "--reorder",     "0.02",
                                          "--nan",    "0.01", "--nan-burst", "2",    "--truncate",    "0.01",
                                          "--garbage", "0.01", "--jitter-ms", "5",   "--pause-every", "30",
                                          "--pause-for", "0.5", "--seed",     "7"};

std::optional<long> rss_kib(pid_t pid) {
  std::ifstream is("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(is, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return std::nullopt;
}

/// The smallest sample with at least a fraction q of the samples at or below it; NaN if none.
double percentile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(q * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

/// A row of the table: one period.
struct Row {
  double t_s = 0;
  double rss_mib = 0;
  std::uint64_t received = 0, published = 0;
  double expected = 0;
  double p50_ms = 0, p99_ms = 0, max_ms = 0;
};

/// What the subscriber has seen so far.
struct Observed {
  // Per subject: the highest pose sequence (frames produced, drops included), and the recent
  // frames' publish times by frame index, for the latency of the windows predicted from them.
  std::map<std::string, std::uint64_t> max_sequence;
  std::map<std::string, std::deque<std::pair<std::uint64_t, SysClock::time_point>>> published_at;
  std::uint64_t windows = 0, windows_without_frame = 0, non_finite_windows = 0;
  std::vector<double> latency_ms;  ///< of the current period
  std::optional<msgs::NodeStatus> status;
};

std::uint64_t windows_out(const msgs::NodeStatus& s) {
  std::uint64_t n = 0;
  for (const auto& x : s.subjects()) n += x.windows_out();
  for (const auto& x : s.dropped_subjects()) n += x.windows_out();
  return n;
}

std::uint64_t frames_produced(const Observed& o) {
  std::uint64_t n = 0;
  for (const auto& [subject, seq] : o.max_sequence) n += seq;
  return n;
}

void observe(Observed& o, const transport::Envelope& env, SysClock::time_point at) {
  const std::string& subject = env.topic.name;
  if (const auto* p = std::get_if<msgs::PoseFrame>(&env.message)) {
    auto& seq = o.max_sequence[subject];
    seq = std::max(seq, p->header().sequence());
    auto& recent = o.published_at[subject];
    recent.emplace_back(p->frame_index(), transport::to_system_time(p->header().publish_time()));
    while (recent.size() > 120) recent.pop_front();  // 4 s of frames: far more than a window's delay
  } else if (const auto* w = std::get_if<msgs::PredictedWindow>(&env.message)) {
    ++o.windows;
    for (double v : w->joint_positions())
      if (!std::isfinite(v)) {
        ++o.non_finite_windows;
        break;
      }
    const std::uint64_t last_observed = w->first_frame_index() - 1;
    const auto& recent = o.published_at[subject];
    auto it = std::find_if(recent.rbegin(), recent.rend(), [&](const auto& f) { return f.first == last_observed; });
    if (it == recent.rend()) {
      ++o.windows_without_frame;
      return;
    }
    o.latency_ms.push_back(std::chrono::duration<double, std::milli>(at - it->second).count());
  } else if (const auto* s = std::get_if<msgs::NodeStatus>(&env.message)) {
    o.status = *s;
  }
}

int run(const Options& opt) {
  if (!fs::exists(opt.take) || !fs::exists(opt.model / "weights.pt")) {
    std::fprintf(stderr, "bench_soak: skipped: needs %s and %s\n", opt.take.c_str(), (opt.model / "weights.pt").c_str());
    return 77;
  }
  test::TempDir dir("stylecast_soak_");
  const fs::path logs = opt.keep_logs.empty() ? dir.path() : opt.keep_logs;
  fs::create_directories(logs);
  const fs::path bin = STYLECAST_BIN_DIR;

  // N subjects on the same take, each from another frame (different phases of the walk).
  const fs::path scenario = dir.path() / "soak.yaml";
  {
    std::ofstream os(scenario);
    os << "subjects:\n";
    for (int i = 0; i < opt.subjects; ++i)
      os << "  s" << i << ": {bvh: " << fs::absolute(opt.take).string() << ", loop: true, start_frame: " << (i * 37) % 240
         << "}\n";
  }
  std::vector<std::string> sim_args = {(bin / "stylecast-sim").string(), "--scenario", scenario.string(), "--pub",
                                       "tcp://127.0.0.1:*", "--endpoint-file", (dir.path() / "sim.ep").string(),
                                       "--quiet", "--duration", std::to_string(opt.seconds + 120), "--summary-json",
                                       (logs / "sim-summary.json").string()};
  if (opt.faults) sim_args.insert(sim_args.end(), kFaults.begin(), kFaults.end());
  test::ChildProcess sim(sim_args, logs / "sim.out", logs / "sim.err");
  const std::string sim_ep = test::wait_endpoint(dir.path() / "sim.ep", sim, 20s);
  if (sim_ep.empty()) {
    std::fprintf(stderr, "bench_soak: the simulator did not start:\n%s", test::read_text(logs / "sim.err").c_str());
    return 1;
  }
  test::ChildProcess node({(bin / "stylecast-node").string(), "--sub", sim_ep, "--pub", "tcp://127.0.0.1:*",
                           "--endpoint-file", (dir.path() / "node.ep").string(), "--model", opt.model.string(),
                           "--stride", std::to_string(opt.stride), "--status-period", "1", "--log-period", "10",
                           "--quiet"},
                          logs / "node.out", logs / "node.err");
  const std::string node_ep = test::wait_endpoint(dir.path() / "node.ep", node, 60s);
  if (node_ep.empty()) {
    std::fprintf(stderr, "bench_soak: the node did not start:\n%s", test::read_text(logs / "node.err").c_str());
    return 1;
  }

  transport::Context context;
  transport::SocketOptions so;
  so.receive_high_water_mark = 1000000;  // the soak measures the node, not this subscriber's queue
  transport::Subscriber sub(context, so);
  for (const char* p : {"pose/", "prediction/", "status/"}) sub.subscribe_prefix(p);
  sub.connect(sim_ep);
  sub.connect(node_ep);
  Observed seen;
  auto pump_until = [&](Clock::time_point until) {
    while (Clock::now() < until) {
      auto r = sub.receive(std::chrono::milliseconds(20));
      if (r && *r) observe(seen, **r, SysClock::now());
    }
  };
  // Warm-up (not counted): every subject's windows come.
  const auto warm_deadline = Clock::now() + 60s;
  while (Clock::now() < warm_deadline &&
         !(seen.status && seen.status->subjects_size() == opt.subjects &&
           std::all_of(seen.status->subjects().begin(), seen.status->subjects().end(),
                       [](const msgs::SubjectStatus& s) { return s.windows_out() > 0; })))
    pump_until(Clock::now() + 100ms);
  if (!seen.status || seen.status->subjects_size() != opt.subjects) {
    std::fprintf(stderr, "bench_soak: the node did not serve all %d subjects within 60 s\n%s", opt.subjects,
                 test::read_text(logs / "node.err").c_str());
    return 1;
  }
  const long rss_serving = rss_kib(node.pid()).value_or(0);
  std::printf("bench_soak: %d subjects at 30 fps, stride %d, faults %s, %.0f s, a row every %.0f s (node pid %d)\n",
              opt.subjects, opt.stride, opt.faults ? "on" : "off", opt.seconds, opt.period_s, node.pid());
  std::printf("%8s %9s %9s %9s %9s %8s %8s %8s %8s\n", "t_s", "rss_MiB", "received", "published", "expected",
              "fraction", "p50_ms", "p99_ms", "max_ms");

  std::vector<Row> rows;
  std::vector<double> all_latency;
  const auto start = Clock::now();
  std::uint64_t frames_before = frames_produced(seen), windows_before = seen.windows,
                published_before = windows_out(*seen.status);
  seen.latency_ms.clear();
  bool died = false;
  for (int k = 1; k * opt.period_s <= opt.seconds + 1e-9; ++k) {
    pump_until(start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(k * opt.period_s)));
    if (node.wait_for_exit(0ms) || sim.wait_for_exit(0ms)) {
      died = true;
      break;
    }
    Row r;
    r.t_s = k * opt.period_s;
    r.rss_mib = static_cast<double>(rss_kib(node.pid()).value_or(0)) / 1024.0;
    const std::uint64_t frames = frames_produced(seen), published = windows_out(*seen.status);
    r.received = seen.windows - windows_before;
    r.published = published - published_before;
    r.expected = static_cast<double>(frames - frames_before) / opt.stride;
    r.p50_ms = percentile(seen.latency_ms, 0.50);
    r.p99_ms = percentile(seen.latency_ms, 0.99);
    r.max_ms = seen.latency_ms.empty() ? std::nan("") : *std::max_element(seen.latency_ms.begin(), seen.latency_ms.end());
    all_latency.insert(all_latency.end(), seen.latency_ms.begin(), seen.latency_ms.end());
    seen.latency_ms.clear();
    frames_before = frames;
    windows_before = seen.windows;
    published_before = published;
    rows.push_back(r);
    std::printf("%8.0f %9.1f %9llu %9llu %9.0f %8.3f %8.1f %8.1f %8.1f\n", r.t_s, r.rss_mib,
                static_cast<unsigned long long>(r.received), static_cast<unsigned long long>(r.published), r.expected,
                r.expected > 0 ? static_cast<double>(r.received) / r.expected : 0.0, r.p50_ms, r.p99_ms, r.max_ms);
    std::fflush(stdout);
  }
  const msgs::NodeStatus last_status = *seen.status;
  node.send_signal(SIGINT);
  sim.send_signal(SIGINT);
  const auto node_exit = node.wait_for_exit(10s);
  const auto sim_exit = sim.wait_for_exit(10s);

  // Summary.
  nlohmann::json j;
  double received = 0, published = 0, expected = 0;
  for (const Row& r : rows) received += r.received, published += r.published, expected += r.expected;
  j["subjects"] = opt.subjects;
  j["stride"] = opt.stride;
  j["faults"] = opt.faults;
  j["seconds"] = rows.empty() ? 0.0 : rows.back().t_s;
  j["rss_mib"] = {{"serving", rss_serving / 1024.0},
                  {"start", rows.empty() ? 0.0 : rows.front().rss_mib},
                  {"end", rows.empty() ? 0.0 : rows.back().rss_mib},
                  {"max", rows.empty() ? 0.0 : std::max_element(rows.begin(), rows.end(), [](const Row& a, const Row& b) {
                                                  return a.rss_mib < b.rss_mib;
                                                })->rss_mib}};
  const double growth = rows.empty() ? 0.0 : rows.back().rss_mib - rows.front().rss_mib;
  j["rss_mib"]["growth"] = growth;
  j["windows"] = {{"received", received},
                  {"published", published},
                  {"expected", expected},
                  {"received_fraction", expected > 0 ? received / expected : 0.0},
                  {"published_fraction", expected > 0 ? published / expected : 0.0},
                  {"non_finite", seen.non_finite_windows},
                  {"without_frame", seen.windows_without_frame}};
  j["latency_ms"] = {{"p50", percentile(all_latency, 0.50)}, {"p99", percentile(all_latency, 0.99)},
                     {"max", all_latency.empty() ? 0.0 : *std::max_element(all_latency.begin(), all_latency.end())},
                     {"samples", all_latency.size()}};
  nlohmann::json per_period = nlohmann::json::array();
  for (const Row& r : rows)
    per_period.push_back({{"t_s", r.t_s},
                          {"rss_mib", r.rss_mib},
                          {"received", r.received},
                          {"published", r.published},
                          {"expected", r.expected},
                          {"p50_ms", r.p50_ms},
                          {"p99_ms", r.p99_ms}});
  j["periods"] = per_period;
  std::map<std::string, std::uint64_t> rejected;
  for (const auto& s : last_status.subjects())
    for (const auto& r : s.rejected()) rejected[msgs::RejectReason_Name(r.reason())] += r.count();
  j["node_rejected"] = rejected;
  std::uint64_t resets = 0, bridged = 0, skipped = 0;
  for (const auto& s : last_status.subjects())
    resets += s.history_resets(), bridged += s.gaps_bridged(), skipped += s.windows_skipped();
  j["node"] = {{"history_resets", resets}, {"gaps_bridged", bridged}, {"windows_skipped", skipped},
               {"exit", node_exit ? *node_exit : -1}};
  try {
    j["sim_faults"] = nlohmann::json::parse(test::read_text(logs / "sim-summary.json")).at("faults");
  } catch (const std::exception&) {
    j["sim_faults"] = nullptr;
  }
  std::printf("%s\n", j.dump(2).c_str());
  if (!opt.json.empty()) std::ofstream(opt.json) << j.dump(2) << "\n";

  int code = 0;
  if (died || rows.empty()) {
    std::fprintf(stderr, "bench_soak: FAIL: a process died during the soak\nnode:\n%s\nsim:\n%s",
                 test::read_text(logs / "node.err").c_str(), test::read_text(logs / "sim.err").c_str());
    code = 1;
  }
  if (opt.max_rss_growth_mib && growth > *opt.max_rss_growth_mib) {
    std::fprintf(stderr, "bench_soak: FAIL: node memory grew %.1f MiB (bound %.1f)\n", growth, *opt.max_rss_growth_mib);
    code = 1;
  }
  if (opt.min_window_fraction && !(expected > 0 && received / expected >= *opt.min_window_fraction)) {
    std::fprintf(stderr, "bench_soak: FAIL: %.0f windows received of %.0f expected (bound %.2f)\n", received, expected,
                 *opt.min_window_fraction);
    code = 1;
  }
  if (seen.non_finite_windows > 0) {
    std::fprintf(stderr, "bench_soak: FAIL: %llu windows with non-finite values\n",
                 static_cast<unsigned long long>(seen.non_finite_windows));
    code = 1;
  }
  if (!node_exit || *node_exit != 0 || !sim_exit || *sim_exit != 0) {
    std::fprintf(stderr, "bench_soak: FAIL: exit codes node %d, sim %d\n", node_exit.value_or(-1), sim_exit.value_or(-1));
    code = 1;
  }
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto next = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
        return argv[++i];
      };
      if (a == "--minutes") opt.seconds = 60 * std::stod(next());
      else if (a == "--seconds") opt.seconds = std::stod(next());
      else if (a == "--subjects") opt.subjects = std::stoi(next());
      else if (a == "--period") opt.period_s = std::stod(next());
      else if (a == "--stride") opt.stride = std::stoi(next());
      else if (a == "--no-faults") opt.faults = false;
      else if (a == "--take") opt.take = next();
      else if (a == "--model") opt.model = next();
      else if (a == "--json") opt.json = next();
      else if (a == "--keep-logs") opt.keep_logs = next();
      else if (a == "--max-rss-growth-mib") opt.max_rss_growth_mib = std::stod(next());
      else if (a == "--min-window-fraction") opt.min_window_fraction = std::stod(next());
      else if (a == "--help" || a == "-h") {
        std::printf("%s", kUsage);
        return 0;
      } else throw std::invalid_argument("unknown option " + a);
    }
    if (!(opt.seconds > 0) || opt.subjects < 1 || !(opt.period_s > 0) || opt.stride < 1 || opt.period_s > opt.seconds)
      throw std::invalid_argument("need --seconds > 0, --subjects >= 1, 0 < --period <= the duration, --stride >= 1");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_soak: %s\n%s", e.what(), kUsage);
    return 2;
  }
  return run(opt);
}
