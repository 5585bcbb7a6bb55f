// bench_node: the node's performance figures, side by side, in one run (not a timed test).
//  1. compute per window (m = 10), single thread, p50/p99: the naive path (libtorch
//     re-running the encoder over the history each window: MotionModel::rollout(history)),
//     the incremental libtorch path (MotionModel::observe/rollout(state)) and the Eigen path
//     (observe + rollout, batch 1), for the locomotion model and the H3.6M model; the behavior
//     encoder, and adaptation to a 2-s demonstration on both paths;
//  2. end-to-end latency over loopback TCP and over ipc://: stylecast-sim publishes a take at 30 Hz, stylecast-node
//     (K = 1) predicts, a subscriber here receives: sim publish_time of the last observed frame
//     to the prediction's receipt, p50/p99/max;
//  3. capacity: subjects at 30 fps served with a fresh window every frame (K = 1): per frame
//     tick, decode every subject's PoseFrame, update the state machine, compute all windows
//     (batched) and serialise them; the largest N whose p99 tick stays under the frame time.
// Usage: bench_node [--model DIR] [--h36m-model DIR] [--take FILE.bvh] [--e2e-seconds S]
//                   [--capacity N,N,...] [--skip-e2e] [--threads T] [--compute-only]
//                   [--windows N] [--instrument naive|incremental|eigen] [--default-heap]
//                   [--e2e-trace FILE.csv]
// The heap is kept resident as stylecast-node keeps it (runtime/resident_heap.hpp);
// --default-heap measures glibc's default instead (the difference: page faults every tick).
// --instrument P runs only path P of figure 1 (for a profiler: callgrind or perf).
// Wall-clock figures move with the load of a shared machine; instruction counts do not:
//   valgrind --tool=callgrind --collect-atstart=no build/bin/bench_node --compute-only
//            --windows 50 --instrument naive   (then eigen; divide the Ir total by 50)
// collects only inside the chosen path's calls (callgrind client requests, no-ops natively).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <valgrind/callgrind.h>

#include "child_process.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/runtime/eigen_policy.hpp"
#include "stylecast/runtime/resident_heap.hpp"
#include "stylecast/runtime/torch_predictor.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/runtime/subject_tracker.hpp"
#include "stylecast/transport/convert.hpp"
#include "wire.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace fs = std::filesystem;
using namespace stylecast;
using Clock = std::chrono::steady_clock;

namespace {

struct Percentiles {
  double p50 = 0, p99 = 0, max = 0, mean = 0;
  std::size_t n = 0;
};

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.n = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto at = [&](double q) { return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))]; };
  p.p50 = at(0.50);
  p.p99 = at(0.99);
  p.max = v.back();
  double s = 0;
  for (double x : v) s += x;
  p.mean = s / v.size();
  return p;
}

double us_since(Clock::time_point t) { return std::chrono::duration<double, std::micro>(Clock::now() - t).count(); }

kinematics::PoseSequence synthetic_motion(const model::ModelInfo& info, int frames) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0.0, 1.0);
  kinematics::PoseSequence poses = kinematics::PoseSequence::Zero(frames, info.pose_dim());
  const auto& n = info.normalisation;
  Eigen::VectorXd offset = Eigen::VectorXd::Zero(n.dims.size());
  for (int f = 0; f < frames; ++f)
    for (std::size_t i = 0; i < n.dims.size(); ++i) {
      if (n.dims[i] >= info.pose_dim()) continue;  // the heading of local-motion models: not a pose value
      offset[i] = 0.98 * offset[i] + 0.3 * noise(rng) * n.velocity_std[i];
      poses(f, n.dims[i]) = n.mean[i] + offset[i];
    }
  return poses;
}

// ---- 1. compute per window ------------------------------------------------------------

std::string g_instrument;  // --instrument: the only path run, and the one callgrind collects
std::string g_e2e_trace;   // --e2e-trace: every end-to-end window's figures, as CSV

/// Whether path `name` runs: all of them, or only the instrumented one (a profiler then sees
/// nothing else, callgrind or perf alike).
bool runs(const char* name) { return g_instrument.empty() || g_instrument == name; }

/// Collection on for the calls of path `name` when it is the instrumented one.
struct Collect {
  explicit Collect(const char* name) : on(g_instrument == name) {
    if (on) CALLGRIND_TOGGLE_COLLECT;
  }
  ~Collect() {
    if (on) CALLGRIND_TOGGLE_COLLECT;
  }
  bool on;
};

void bench_compute(const std::string& label, const fs::path& dir, const kinematics::PoseSequence* real, int windows) {
  if (!fs::exists(dir / "weights.pt")) {
    std::printf("  %-18s (no model at %s)\n", label.c_str(), dir.c_str());
    return;
  }
  auto model = std::make_shared<model::MotionModel>(model::MotionModel::load(dir));
  const auto& info = model->info();
  const int m = info.config.window;
  const int frames_needed = info.config.history + m * windows + m;
  kinematics::PoseSequence motion = real ? *real : synthetic_motion(info, frames_needed);
  auto frame = [&](int f) { return motion.row(f % motion.rows()).transpose().eval(); };
  const Eigen::VectorXf b = model->encode_behavior(motion.topRows(std::min<Eigen::Index>(motion.rows(), 60)));
  auto torch_path = runtime::make_torch_predictor(model, "m");
  auto eigen_path = runtime::make_eigen_predictor(model::load_model_parameters(dir), "m", 1);

  // Warm-up: a full history in each state.
  std::vector<double> naive, incremental, eigen;
  kinematics::PoseSequence history(0, info.pose_dim());
  auto ts = torch_path->new_state();
  auto es = eigen_path->new_state();
  int f = 0;
  for (; f < info.config.history; ++f) {
    torch_path->observe(*ts, frame(f));
    eigen_path->observe(*es, frame(f));
  }
  for (int w = 0; w < windows; ++w) {
    const int first = f;
    f += m;
    // naive: the history buffer, then the encoder over all of it.
    auto t = Clock::now();
    if (runs("naive")) {
      for (int k = 0; k < m; ++k) {
        history.conservativeResize(std::min<Eigen::Index>(history.rows() + 1, info.config.history), Eigen::NoChange);
        if (history.rows() == info.config.history) {
          kinematics::PoseSequence shifted = history.bottomRows(history.rows() - 1);
          history.topRows(history.rows() - 1) = shifted;
        }
        history.row(history.rows() - 1) = frame(first + k).transpose();
      }
      Collect c("naive");
      auto out_naive = model->rollout(history, b, m);
      naive.push_back(us_since(t));
    }
    if (runs("incremental")) {
      t = Clock::now();
      Collect c("incremental");
      for (int k = 0; k < m; ++k) torch_path->observe(*ts, frame(first + k));
      auto out_inc = torch_path->rollout(*ts, b, m);
      incremental.push_back(us_since(t));
    }
    if (runs("eigen")) {
      t = Clock::now();
      Collect c("eigen");
      for (int k = 0; k < m; ++k) eigen_path->observe(*es, frame(first + k));
      auto out_eigen = eigen_path->rollout(*es, b, m);
      eigen.push_back(us_since(t));
    }
  }
  const auto pn = percentiles(naive), pi = percentiles(incremental), pe = percentiles(eigen);
  std::printf("  %-18s canonicalise=%-5s history=%d hidden=%d  (%d windows)\n", label.c_str(),
              info.config.canonicalise ? "true" : "false", info.config.history, info.config.hidden, windows);
  if (!g_instrument.empty()) {  // one path: no ratios, no encoder timings
    const auto& only = g_instrument == "naive" ? pn : g_instrument == "incremental" ? pi : pe;
    std::printf("    %-44s p50 %8.1f us  p99 %8.1f us\n", g_instrument.c_str(), only.p50, only.p99);
    return;
  }
  std::printf("    %-44s p50 %8.1f us  p99 %8.1f us\n", "naive libtorch (encoder over history)", pn.p50, pn.p99);
  std::printf("    %-44s p50 %8.1f us  p99 %8.1f us  (%.1fx)\n", "incremental libtorch (observe/rollout)", pi.p50,
              pi.p99, pn.p50 / pi.p50);
  std::printf("    %-44s p50 %8.1f us  p99 %8.1f us  (%.1fx)\n", "eigen (observe/rollout, batch 1)", pe.p50, pe.p99,
              pn.p50 / pe.p50);
  // The style latent from the subject's own history, re-encoded once per second in HISTORY mode.
  std::vector<double> enc_t, enc_e;
  const kinematics::PoseSequence demo = motion.topRows(std::min<Eigen::Index>(motion.rows(), info.config.demo_length));
  for (int i = 0; i < 50; ++i) {
    auto t = Clock::now();
    (void)torch_path->encode_behavior(demo);
    enc_t.push_back(us_since(t));
    t = Clock::now();
    (void)eigen_path->encode_behavior(demo);
    enc_e.push_back(us_since(t));
  }
  std::printf("    %-44s libtorch p50 %7.1f us, eigen p50 %7.1f us\n",
              ("behavior encoder (" + std::to_string(demo.rows()) + " frames)").c_str(), percentiles(enc_t).p50,
              percentiles(enc_e).p50);
  // Adaptation to a 2-s demonstration with the node's defaults (30 steps, no time budget).
  const int demo_2s = static_cast<int>(std::lround(2.0 / info.frame_time_s));
  if (motion.rows() >= demo_2s) {
    model::AdaptOptions ao = model::AdaptOptions::with_steps(30);
    ao.max_seconds = 0;
    const kinematics::PoseSequence demo2 = motion.topRows(demo_2s);
    std::vector<double> ad_t, ad_e;
    for (int i = 0; i < 3; ++i) {
      auto t = Clock::now();
      (void)torch_path->adapt(demo2, ao);
      ad_t.push_back(us_since(t));
      t = Clock::now();
      (void)eigen_path->adapt(demo2, ao);
      ad_e.push_back(us_since(t));
    }
    std::printf("    %-44s libtorch p50 %7.1f ms, eigen p50 %7.1f ms\n",
                ("adaptation (" + std::to_string(demo_2s) + "-frame demo, 30 steps)").c_str(), percentiles(ad_t).p50 / 1e3,
                percentiles(ad_e).p50 / 1e3);
  }
}

// ---- 2. end to end --------------------------------------------------------------------

std::string read_endpoint(const fs::path& file, std::chrono::seconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (Clock::now() < deadline) {
    std::ifstream is(file);
    std::string e;
    if (is >> e && !e.empty()) return e;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  throw InputError(file.string(), "no endpoint written within the timeout (did the process start?)");
}

/// `transport`: "tcp" (loopback) or "ipc" (Unix domain sockets in a scratch directory).
void bench_e2e(const fs::path& bin, const fs::path& model_dir, const fs::path& take, double seconds,
               const std::string& transport) {
  const fs::path work = fs::temp_directory_path() / ("bench_node_" + std::to_string(::getpid()) + "_" + transport);
  fs::create_directories(work);
  const bool ipc = transport == "ipc";
  const std::string sim_pub = ipc ? "ipc://" + (work / "sim.sock").string() : "tcp://127.0.0.1:*";
  const std::string node_pub = ipc ? "ipc://" + (work / "node.sock").string() : "tcp://127.0.0.1:*";
  test::ChildProcess sim({(bin / "stylecast-sim").string(), "--bvh", take.string(), "--loop", "--subject", "walker",
                          "--pub", sim_pub, "--endpoint-file", (work / "sim.ep").string(), "--quiet"},
                         work / "sim.out", work / "sim.err");
  const std::string sim_ep = read_endpoint(work / "sim.ep", std::chrono::seconds(10));
  test::ChildProcess node({(bin / "stylecast-node").string(), "--sub", sim_ep, "--pub", node_pub,
                           "--endpoint-file", (work / "node.ep").string(), "--model", model_dir.string(), "--stride",
                           "1", "--quiet"},
                          work / "node.out", work / "node.err");
  const std::string node_ep = read_endpoint(work / "node.ep", std::chrono::seconds(20));
  transport::Context ctx;
  transport::Subscriber sub(ctx);
  sub.connect(sim_ep);
  sub.connect(node_ep);
  sub.subscribe("pose/walker");
  sub.subscribe("prediction/walker");
  std::map<std::uint64_t, std::chrono::system_clock::time_point> published;  // frame index -> sim publish time
  std::vector<double> latency_us, compute_us, at_s;  // at_s: receipt, seconds after warm-up
  const auto warm_until = Clock::now() + std::chrono::seconds(2);
  const auto until = warm_until + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  while (Clock::now() < until) {
    auto r = sub.receive(std::chrono::milliseconds(50));
    const auto now_wall = std::chrono::system_clock::now();
    if (!r || !*r) continue;
    if (auto* p = std::get_if<msgs::PoseFrame>(&(*r)->message)) {
      published[p->frame_index()] = transport::to_system_time(p->header().publish_time());
      while (published.size() > 1000) published.erase(published.begin());
    } else if (auto* w = std::get_if<msgs::PredictedWindow>(&(*r)->message)) {
      if (Clock::now() < warm_until) continue;
      auto it = published.find(w->first_frame_index() - 1);
      if (it == published.end()) continue;
      latency_us.push_back(std::chrono::duration<double, std::micro>(now_wall - it->second).count());
      at_s.push_back(std::chrono::duration<double>(Clock::now() - warm_until).count());
      compute_us.push_back(std::chrono::duration<double, std::micro>(
                               transport::to_nanoseconds(w->compute_latency()))
                               .count());
    }
  }
  node.send_signal(SIGINT);
  node.wait_for_exit(std::chrono::seconds(5));
  if (!g_e2e_trace.empty()) {  // appended: one file for both transports
    std::FILE* f = std::fopen(g_e2e_trace.c_str(), "a");
    if (!f) throw std::runtime_error("--e2e-trace: cannot write " + g_e2e_trace);
    for (std::size_t i = 0; i < latency_us.size(); ++i)
      std::fprintf(f, "%s,%.6f,%.1f,%.1f\n", transport.c_str(), at_s[i], latency_us[i], compute_us[i]);
    std::fclose(f);
  }
  const auto p = percentiles(latency_us), c = percentiles(compute_us);
  std::printf("  %s %zu windows: sim publish -> prediction received  p50 %7.1f us  p99 %7.1f us  max %7.1f us\n",
              transport.c_str(), p.n, p.p50, p.p99, p.max);
  std::printf("  %-14s (node's compute_latency, receipt -> publish:         p50 %7.1f us  p99 %7.1f us)\n", "",
              c.p50, c.p99);
  fs::remove_all(work);
}

// ---- 3. capacity ----------------------------------------------------------------------

struct CapacityResult {
  int subjects;
  Percentiles tick_ms;
  bool real_time;
};

CapacityResult capacity_run(const runtime::Predictor& predictor, const kinematics::PoseClip& take, int subjects,
                            int ticks) {
  runtime::TrackerOptions opt;
  opt.stride = 1;
  opt.subject_timeout = std::chrono::hours(1);
  runtime::SubjectTracker tracker(predictor, opt);
  const auto layout = transport::PoseLayout::of(take.skeleton);
  auto t0 = Clock::now();
  std::vector<std::string> names;
  for (int s = 0; s < subjects; ++s) {
    names.push_back("S" + std::to_string(s));
    msgs::Skeleton k = transport::skeleton_to_msg(take.skeleton, take.frame_time_s);
    k.mutable_header()->set_publisher_id("sim");
    k.mutable_header()->set_sequence(1);
    k.mutable_header()->set_subject_id(names.back());
    tracker.on_skeleton(node::wire::skeleton_input(k), t0);
  }
  auto frame_msg = [&](int s, int f) {
    msgs::PoseFrame m = transport::pose_to_msg(layout, take.poses.row((f + 7 * s) % take.poses.rows()).transpose(),
                                               static_cast<std::uint64_t>(f + 1));
    m.mutable_header()->set_publisher_id("sim");
    m.mutable_header()->set_sequence(static_cast<std::uint64_t>(f + 1));
    m.mutable_header()->set_subject_id(names[s]);
    *m.mutable_header()->mutable_capture_time() = transport::now_timestamp();
    *m.mutable_header()->mutable_publish_time() = m.header().capture_time();
    return transport::encode(transport::pose_topic(names[s]), m);
  };
  std::vector<double> tick_ms;
  const int warm = 35;  // a full history (and a first style encoding) per subject
  for (int f = 0; f < warm + ticks; ++f) {
    std::vector<transport::Multipart> wire;
    wire.reserve(subjects);
    for (int s = 0; s < subjects; ++s) wire.push_back(frame_msg(s, f));
    const auto t = Clock::now();
    for (const auto& mp : wire) {
      auto d = transport::decode(mp);
      if (d) node::wire::feed(tracker, *d, Clock::now());
    }
    std::size_t bytes = 0;
    for (const auto& w : tracker.compute_due()) {
      msgs::PredictedWindow window = node::wire::window(w);
      window.mutable_header()->set_publisher_id("node");
      window.mutable_header()->set_sequence(static_cast<std::uint64_t>(f + 1));
      *window.mutable_header()->mutable_publish_time() = transport::now_timestamp();
      *window.mutable_compute_latency() = transport::to_duration(Clock::now() - w.last_receive);
      bytes += transport::encode(transport::prediction_topic(w.subject), window)[2].size();
    }
    (void)tracker.take_notices();
    if (f >= warm) tick_ms.push_back(us_since(t) / 1000.0);
  }
  CapacityResult r{subjects, percentiles(tick_ms), false};
  r.real_time = r.tick_ms.p99 < 1000.0 * take.frame_time_s;
  return r;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path source = STYLECAST_SOURCE_DIR;
  fs::path model_dir = source / "models" / "bandai-locomotion";
  fs::path h36m_dir = source / "models" / "h36m";
  fs::path take = fs::path(STYLECAST_DATA_DIR) / "bandai2" / "dataset-2_walk_normal_001.bvh";
  fs::path bin = STYLECAST_BIN_DIR;
  double e2e_seconds = 10;
  bool skip_e2e = false, compute_only = false, default_heap = false;
  int windows = 300;
  int threads = 2;
  std::vector<int> capacity = {50, 100, 150, 200, 250, 300, 400};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument(a + " needs a value");
      return argv[++i];
    };
    if (a == "--model") model_dir = next();
    else if (a == "--h36m-model") h36m_dir = next();
    else if (a == "--take") take = next();
    else if (a == "--e2e-seconds") e2e_seconds = std::stod(next());
    else if (a == "--skip-e2e") skip_e2e = true;
    else if (a == "--default-heap") default_heap = true;
    else if (a == "--compute-only") compute_only = true;
    else if (a == "--windows") windows = std::stoi(next());
    else if (a == "--instrument") g_instrument = next();
    else if (a == "--e2e-trace") g_e2e_trace = next();
    else if (a == "--threads") threads = std::stoi(next());
    else if (a == "--capacity") {
      capacity.clear();
      std::stringstream ss(next());
      std::string n;
      while (std::getline(ss, n, ',')) capacity.push_back(std::stoi(n));
    } else {
      std::printf("usage: bench_node [--model DIR] [--h36m-model DIR] [--take FILE.bvh] [--e2e-seconds S] "
                  "[--skip-e2e] [--threads T] [--capacity N,N,...] [--compute-only] [--windows N] "
                  "[--instrument naive|incremental|eigen] [--default-heap] [--e2e-trace FILE.csv]\n"
                  "--e2e-trace: appends transport,seconds,latency_us,compute_us for every end-to-end window\n"
                  "--default-heap: glibc's default malloc policy, not the node's (runtime/resident_heap.hpp)\n");
      return a == "--help" || a == "-h" ? 0 : 2;
    }
  }
  // The node's memory policy, as stylecast-node sets it (its nodes in section 2 set it themselves).
  if (!default_heap) runtime::keep_heap_resident();
  model::set_inference_threads(1);
  runtime::set_blas_threads(1);
  std::printf("heap: %s\n", default_heap ? "glibc's default (--default-heap)" : "kept resident, as the node keeps it");
  const kinematics::PoseClip clip = bvh::to_pose_clip(bvh::read_file(take));
  std::printf("bench_node on %u hardware threads; take %s (%d frames)\n", std::thread::hardware_concurrency(),
              take.filename().c_str(), clip.frame_count());

  std::printf("\n1. compute per window (m = 10), single thread\n");
  bench_compute("bandai-locomotion", model_dir, &clip.poses, windows);
  if (!g_instrument.empty()) return 0;  // a callgrind run: the locomotion model's paths only
  bench_compute("h36m", h36m_dir, nullptr, windows);
  if (compute_only) return 0;

  if (!skip_e2e) {
    std::printf("\n2. end-to-end over loopback TCP and over ipc://, 30 Hz, one subject, K = 1 (%.0f s each)\n",
                e2e_seconds);
    bench_e2e(bin, model_dir, take, e2e_seconds, "tcp");
    bench_e2e(bin, model_dir, take, e2e_seconds, "ipc");
  }

  std::printf("\n3. capacity: a fresh window every frame (K = 1) for every subject; tick = decode all frames +\n"
              "   state machine + all windows (batched) + serialisation; real time when p99 tick < the frame time\n");
  struct Case {
    std::string label;
    fs::path dir;
  };
  for (const Case& c : {Case{"bandai-locomotion", model_dir}, Case{"h36m", h36m_dir}}) {
    if (!fs::exists(c.dir / "weights.pt")) continue;
    const auto model = model::load_model_parameters(c.dir);
    kinematics::PoseClip stream = clip;
    if (c.label == "h36m") {  // the model's own skeleton and rate, synthetic motion
      stream.skeleton = model.info.skeleton;
      stream.frame_time_s = model.info.frame_time_s;
      stream.poses = synthetic_motion(model.info, 300);
    }
    for (int t : {1, threads}) {
      runtime::set_blas_threads(t);
      const auto predictor = runtime::make_eigen_predictor(model, "m", t);
      int best = 0;
      for (int n : capacity) {
        const auto r = capacity_run(*predictor, stream, n, 60);
        std::printf("  %-17s eigen, %d BLAS thread(s), %4d subjects at %2.0f fps: tick p50 %6.2f ms  p99 %6.2f ms  "
                    "max %6.2f ms  %s\n",
                    c.label.c_str(), t, n, 1.0 / stream.frame_time_s, r.tick_ms.p50, r.tick_ms.p99, r.tick_ms.max,
                    r.real_time ? "real time" : "FALLS BEHIND");
        if (r.real_time) best = std::max(best, n);
        else break;
      }
      std::printf("  -> %s, %d thread(s): %d subjects (largest tested N in real time)\n", c.label.c_str(), t, best);
      if (threads == 1) break;
    }
  }
  model::set_inference_threads(1);
  runtime::set_blas_threads(1);
  return 0;
}
