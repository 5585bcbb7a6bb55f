// stylecast topic score: scores a running node live. Subscribes to the real poses (from the
// simulator) and the predictions (from the node), matches each predicted frame with the real
// frame of the same index when it arrives, and prints rolling position errors against the
// zero-velocity guess, with the windows' latencies. Matching and aggregation:
// stylecast/eval/live_score.hpp; this file does sockets, messages, FK and units.
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/eval/live_score.hpp"
#include "stylecast/live/subject_streams.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::tools {
namespace {

namespace tr = stylecast::transport;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

constexpr int kExitTransport = 1;
constexpr auto kReportPeriod = std::chrono::seconds(1);
constexpr auto kSilenceHint = std::chrono::seconds(5);
constexpr int kHeaderEvery = 20;  // text rows between repeated column headers

volatile std::sig_atomic_t g_stop = 0;
extern "C" void request_score_stop(int) { g_stop = 1; }

struct ScoreOptions {
  std::vector<std::string> endpoints;
  bool json = false;
  double duration_s = 0;
  double window_s = 10;
  std::vector<double> horizons_ms = {100, 200, 333};
  bool quiet = false;
};

[[noreturn]] void fail(int code, const std::string& message) {
  std::cerr << "stylecast topic score: " << message << "\n";
  throw ExitRequest{code};
}

std::string number(const std::optional<double>& v, const char* format = "%6.1f") {
  if (!v) return "     -";
  char text[32];
  std::snprintf(text, sizeof text, format, *v);
  return text;
}

Json optional_json(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

Json latency_json(const eval::LatencySummary& l, bool percentiles) {
  Json j{{"samples", l.samples}};
  if (l.samples == 0) return j;
  j["mean"] = l.mean_ms;
  if (percentiles) {
    j["p50"] = l.p50_ms;
    j["p90"] = l.p90_ms;
    j["max"] = l.max_ms;
  }
  return j;
}

Json score_json(const char* record, double t_s, double window_s, const eval::SubjectScore& s) {
  Json horizons = Json::array();
  for (const eval::HorizonScore& h : s.horizons)
    horizons.push_back(Json{{"horizon_ms", h.horizon_ms},
                            {"frames", h.frames},
                            {"actual_ms", h.actual_ms},
                            {"samples", h.samples},
                            {"model_mm", optional_json(h.model_mm)},
                            {"zero_velocity_mm", optional_json(h.zero_velocity_mm)},
                            {"unmatched", h.unmatched},
                            {"cut", h.cut}});
  const bool rolling = std::string(record) == "rolling";
  Json j{{"record", record}, {"t_s", t_s}};
  if (rolling) j["window_s"] = window_s;
  j["subject"] = s.subject;
  j["style"] = s.style;
  j["windows"] = s.windows;
  j["frames"] = s.frames;
  j["rejected_windows"] = s.rejected;
  j["horizons"] = horizons;
  j["window_latency_ms"] = latency_json(s.window_latency, rolling);
  j["compute_latency_ms"] = latency_json(s.compute_latency, rolling);
  return j;
}

std::string header_line(const ScoreOptions& opt, bool total) {
  std::string hs;
  for (double h : opt.horizons_ms) {
    char text[16];
    std::snprintf(text, sizeof text, " %5.0f", h);
    hs += text;
  }
  char head[256];
  std::snprintf(head, sizeof head, "%6s  %-12s %-14s %5s %6s", total ? "total" : "t_s", "subject", "style",
                "win", "frames");
  return std::string(head) + " | model mm @ms" + hs + " | zero-vel mm @ms" + hs +
         (total ? " | window latency mean ms | compute mean ms"
                : " | window latency p50/p90 ms | compute p50/p90 ms   (last " + number(opt.window_s, "%.0f") + " s)");
}

std::string row_line(double t_s, const eval::SubjectScore& s, bool total) {
  char head[256];
  std::snprintf(head, sizeof head, "%6.1f  %-12s %-14s %5llu %6llu", t_s, s.subject.c_str(),
                s.style.substr(0, 14).c_str(), static_cast<unsigned long long>(s.windows),
                static_cast<unsigned long long>(s.frames));
  std::string model, zero;
  for (const eval::HorizonScore& h : s.horizons) {
    model += number(h.model_mm);
    zero += number(h.zero_velocity_mm);
  }
  std::string line = std::string(head) + " |             " + model + " |                " + zero + " | ";
  auto lat = [&](const eval::LatencySummary& l) {
    if (l.samples == 0) return std::string("     -");
    return total ? number(l.mean_ms, "%6.2f") : number(l.p50_ms, "%6.2f") + " /" + number(l.p90_ms, "%6.2f");
  };
  line += total ? "            " + lat(s.window_latency) + "       | " + lat(s.compute_latency)
                : "          " + lat(s.window_latency) + " | " + lat(s.compute_latency);
  return line;
}

void run_score(const ScoreOptions& opt) {
  for (const std::string& e : opt.endpoints) {
    if (e.rfind("tcp://", 0) != 0 && e.rfind("ipc://", 0) != 0)
      fail(kExitTransport, "endpoint '" + e + "': expected tcp://HOST:PORT or ipc://PATH");
    if (e.find('*') != std::string::npos)
      fail(kExitTransport, "endpoint '" + e + "': a wildcard is for binding; give the port the publisher bound");
  }
  eval::LiveScoreOptions sopt;
  sopt.horizons_ms = opt.horizons_ms;
  sopt.window = std::chrono::milliseconds(static_cast<long long>(opt.window_s * 1000));
  eval::LiveScorer scorer(sopt);

  tr::Context context;
  std::optional<tr::Subscriber> subscriber;
  try {
    tr::SocketOptions socket_options;
    socket_options.receive_high_water_mark = 100000;
    subscriber.emplace(context, socket_options);
    for (const std::string& e : opt.endpoints) subscriber->connect(e);
    for (const char* prefix : {"pose/", "skeleton/", "prediction/"}) subscriber->subscribe_prefix(prefix);
  } catch (const tr::TransportError& e) {
    fail(kExitTransport, std::string("cannot connect: ") + e.what());
  }

  g_stop = 0;
  struct sigaction action {};
  action.sa_handler = request_score_stop;
  sigemptyset(&action.sa_mask);
  action.sa_flags = SA_RESETHAND;
  struct sigaction old_int {}, old_term {};
  sigaction(SIGINT, &action, &old_int);
  sigaction(SIGTERM, &action, &old_term);

  if (!opt.quiet) {
    std::string list;
    for (const auto& e : opt.endpoints) list += (list.empty() ? "" : ", ") + e;
    std::cerr << "stylecast topic score: listening on " << list
              << " for pose/, skeleton/ and prediction/ (Ctrl-C to stop)" << std::endl;
  }

  live::SubjectStreams streams;
  const Clock::time_point start = Clock::now();
  const Clock::time_point deadline =
      opt.duration_s > 0 ? start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(opt.duration_s))
                         : Clock::time_point::max();
  Clock::time_point next_report = start + kReportPeriod;
  std::uint64_t predictions = 0, poses = 0;
  bool hinted = false;
  int rows = 0;
  std::set<std::string> explained;  // subjects whose horizons were printed

  while (g_stop == 0 && Clock::now() < deadline) {
    const Clock::time_point now = Clock::now();
    const auto wait = std::chrono::ceil<std::chrono::milliseconds>(
        std::max(std::min({next_report, deadline, now + std::chrono::milliseconds(100)}) - now, Clock::duration::zero()));
    std::optional<Result<tr::Envelope, tr::DecodeFailure>> received;
    try {
      received = subscriber->receive(wait);
    } catch (const tr::TransportError& e) {
      fail(kExitTransport, std::string("receive: ") + e.what());
    }
    if (received && *received) {
      const tr::Envelope& env = **received;
      const Clock::time_point t = Clock::now();
      if (std::holds_alternative<msgs::PoseFrame>(env.message)) ++poses;
      if (std::holds_alternative<msgs::PredictedWindow>(env.message)) ++predictions;
      live::StreamUpdate update = streams.add(env);
      if (update.kind == live::StreamUpdate::Kind::kObserved)
        scorer.add_observed(update.subject, std::move(update.observed), t);
      else if (update.kind == live::StreamUpdate::Kind::kPredicted)
        scorer.add_prediction(update.subject, std::move(update.prediction), t);
    }
    const Clock::time_point after = Clock::now();
    if (!hinted && !opt.quiet && predictions == 0 && after - start >= kSilenceHint) {
      hinted = true;
      std::cerr << "stylecast topic score: no prediction/ messages in "
                << std::chrono::duration_cast<std::chrono::seconds>(kSilenceHint).count() << " s (" << poses
                << " pose frames); is a node publishing on one of the --sub endpoints?" << std::endl;
    }
    if (after >= next_report) {
      next_report += kReportPeriod;
      if (next_report <= after) next_report = after + kReportPeriod;
      const double t_s = std::chrono::duration<double>(after - start).count();
      const std::vector<eval::SubjectScore> report = scorer.report(after);
      for (const eval::SubjectScore& s : report) {
        if (opt.json || s.horizons.front().frames == 0 || !explained.insert(s.subject).second) continue;
        // Horizons are whole frames: say once per subject what they are at its frame rate.
        std::string frames, ms;
        for (const eval::HorizonScore& h : s.horizons) {
          frames += (frames.empty() ? "" : "/") + std::to_string(h.frames);
          ms += (ms.empty() ? "" : "/") + number(h.actual_ms, "%.0f");
        }
        const eval::HorizonScore& first = s.horizons.front();
        std::cout << "horizons of " << s.subject << ": " << frames << " frames ahead = " << ms << " ms ("
                  << number(1000.0 * first.frames / first.actual_ms, "%.0f") << " fps)\n";
        rows = 0;  // the column header again below
      }
      for (const eval::SubjectScore& s : report) {
        if (s.windows == 0 && s.frames == 0) continue;
        if (opt.json) {
          std::cout << score_json("rolling", t_s, opt.window_s, s).dump() << std::endl;
        } else {
          if (rows++ % kHeaderEvery == 0) std::cout << header_line(opt, false) << "\n";
          std::cout << row_line(t_s, s, false) << std::endl;
        }
      }
    }
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);

  const double t_s = std::chrono::duration<double>(Clock::now() - start).count();
  const auto totals = scorer.totals();
  if (opt.json) {
    for (const eval::SubjectScore& s : totals) std::cout << score_json("total", t_s, opt.window_s, s).dump() << std::endl;
  } else if (totals.empty()) {
    std::cout << "no poses or predictions received in " << number(t_s, "%.1f") << " s\n" << std::flush;
  } else {
    std::cout << header_line(opt, true) << "\n";
    for (const eval::SubjectScore& s : totals) std::cout << row_line(t_s, s, true) << "\n";
    std::cout << std::flush;
  }
  if (!opt.quiet)
    for (const auto& [name, stream] : streams.subjects())
      if (stream.undecodable > 0)  // frames before the first (latched) skeleton are normal for a late joiner
        std::cerr << "stylecast topic score: " << name << ": " << stream.undecodable
                  << " messages not of its skeleton ignored (" << stream.poses_without_skeleton
                  << " pose frames before its skeleton)\n";
}

}  // namespace

void add_score_command(CLI::App& app) {
  CLI::App* topic = app.get_subcommand("topic");  // add_topic_commands first
  auto opt = std::make_shared<ScoreOptions>();
  CLI::App* score = topic->add_subcommand(
      "score", "Score a running node live: predicted vs. real joint positions, zero-velocity guess, latency");
  score->add_option("--sub", opt->endpoints,
                    "Endpoint to subscribe to (repeat): the simulator's (pose/, skeleton/) and the node's (prediction/)")
      ->required();
  score->add_flag("--json", opt->json,
                  "One JSON object per line: every second per subject {record: \"rolling\", t_s, window_s, subject, "
                  "style, windows, frames, rejected_windows, horizons: [{horizon_ms, frames, actual_ms, samples, "
                  "model_mm, zero_velocity_mm, unmatched, cut}], window_latency_ms: {samples, mean, p50, p90, max}, "
                  "compute_latency_ms: {...}}; at the end the same per subject with record \"total\" (means only)");
  score->add_option("--duration", opt->duration_s, "Seconds to listen (default: until Ctrl-C)")
      ->check(stylecast::cli::positive());
  score->add_option("--window", opt->window_s, "Seconds the rolling scores cover")
      ->capture_default_str()
      ->check(stylecast::cli::positive());
  score->add_option("--horizons", opt->horizons_ms, "Horizons scored, in ms ahead of the last observed frame")
      ->capture_default_str()
      ->check(stylecast::cli::positive())
      ->delimiter(',');
  score->add_flag("-q,--quiet", opt->quiet, "No start-up or hint lines on stderr");
  score->footer(
      "Output: every second one row per subject over the last --window seconds: the style of its newest window,\n"
      "windows and real frames received, then the position error (MPJPE: mean over joints of the distance\n"
      "between predicted and real joint positions, mm, via forward kinematics with the subject's skeleton and\n"
      "its length unit) at each horizon, for the node ('model') and for the zero-velocity guess (the last\n"
      "observed frame held still: a prediction that does not beat it has learned nothing). A horizon of h ms is\n"
      "the predicted frame h ms (rounded to frames) after the window's last observed frame, matched by frame\n"
      "index with the real frame when that arrives; a window across a cut in the real stream (joints moving\n"
      "faster than 10 m/s between two frames: a looping take starting over) is not scored at the horizons\n"
      "past the cut. Latency: window = the window's publish_time minus the\n"
      "capture_time of its last observed frame (one clock: the publishers'); compute = the node's own\n"
      "compute_latency field. On exit (Ctrl-C or --duration) the same over the whole run (means).\n"
      "Exit codes: 0 done (also after Ctrl-C), 1 bad endpoint or transport failure, 2 bad command line.");
  score->callback([opt] { run_score(*opt); });
}

}  // namespace stylecast::tools
