// stylecast-sim: replays motion-capture takes as live pose streams, with scheduled style
// switches and injected faults. Command line and process concerns (signals, exit codes) only;
// the replay itself is stylecast_sim_core.
#include <CLI/CLI.hpp>

#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "scenario.hpp"
#include "simulator.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/socket.hpp"

namespace {

constexpr const char* kDescription =
    "stylecast-sim: replays motion-capture takes as live pose streams over ZeroMQ.\n"
    "\n"
    "Each --bvh or --h36m input is one subject, named after the file (or --subject). A directory\n"
    "given to --bvh is one subject playing the directory's takes one after another. Frames go\n"
    "out at the file's frame rate times --rate, on absolute deadlines (no drift).\n"
    "\n"
    "Topics per subject:\n"
    "  skeleton/<subject>  Skeleton, re-sent every --latch-period ms (late joiners get it)\n"
    "  pose/<subject>      PoseFrame per frame: header.sequence +1 per frame, capture_time = the\n"
    "                      frame's deadline (wall clock), frame_index +1 per frame time\n"
    "  style/<subject>     StyleDemo from --style-demo or scenario events, re-sent like skeleton";

constexpr const char* kFooter =
    "Faults (all off by default; P is a probability per frame, decided with --seed):\n"
    "  --drop        frame stamped but not sent: a gap in header.sequence\n"
    "  --duplicate   frame sent twice: the same sequence again\n"
    "  --reorder     frame sent after the next one: sequence goes back by one\n"
    "  --jitter-ms   every frame delayed by 0..MS ms (publish_time - capture_time); order kept\n"
    "  --nan         a NaN in the frame: receivers reject it as non_finite; --nan-burst N: the\n"
    "                subject's next N frames from the strike on (each one counted)\n"
    "  --truncate    payload cut short: receivers reject it (unparsable/size_mismatch)\n"
    "  --garbage     payload replaced by random bytes: receivers reject it as unparsable\n"
    "  --pause-every S --pause-for F   every S s the rig freezes F s; it resumes at the\n"
    "                wall-clock frame (frame_index and capture_time jump, sequence does not)\n"
    "At most one of drop/nan/truncate/garbage hits a frame; duplicate and reorder hit intact\n"
    "frames only. Counts are in the status line, the final summary line, --summary-json and,\n"
    "one JSON line per fault, in --fault-log.\n"
    "\n"
    "Scenario files (--scenario, see docs/scenario.md): subjects and timed style events:\n"
    "  subjects:\n"
    "    walker: {bvh: walk.bvh, loop: true}\n"
    "  events:\n"
    "    - {at: 5.0, subject: walker, style_demo: {bvh: elderly.bvh, from: 0, to: 60}}\n"
    "    - {at: 10.0, subject: walker, style_preset: elderly}\n"
    "    - {at: 15.0, subject: walker, style_clear: true}\n"
    "\n"
    "Output: start-up and status lines on stderr every --status-period s unless --quiet; one\n"
    "summary line on exit always.\n"
    "Exit codes: 0 done (end of takes, --duration, SIGINT/SIGTERM); 1 bad input (the message\n"
    "names file:line) or a transport failure; 2 bad command line.";

}  // namespace

int main(int argc, char** argv) {
  using namespace stylecast;
  // First thing: a stop request while the takes load still ends the run cleanly (exit 0).
  stylecast::install_stop_handlers();

  CLI::App app{kDescription, "stylecast-sim"};
  app.footer(kFooter);
  app.get_formatter()->column_width(38);

  std::vector<std::string> bvh_inputs;
  std::vector<std::string> h36m_inputs;
  std::string scenario_file;
  std::optional<std::string> subject_name;
  std::vector<std::string> style_demos;
  sim::SimOptions options;
  bool loop = false;
  int start_frame = 0;
  double duration_s = 0.0;
  int latch_period_ms = 250;

  app.add_option("--bvh", bvh_inputs, "BVH take, or a directory of takes (one subject each)")
      ->type_name("FILE|DIR ...");
  app.add_option("--h36m", h36m_inputs, "H3.6M exponential-map .txt file (one subject each)")
      ->type_name("FILE ...");
  app.add_option("--h36m-fps", options.clip_options.h36m_fps,
                 "H3.6M replay rate: 25 (even frames, the benchmark's) or 50 (every frame)")
      ->check(CLI::IsMember({25, 50}))
      ->capture_default_str();
  std::string bvh_up = "y";
  app.add_option("--up", bvh_up, "The BVH files' up axis, sent in their skeleton (BVH files do not say)")
      ->check(CLI::IsMember({"y", "z"}))
      ->capture_default_str();
  app.add_option("--units", options.clip_options.bvh_length_unit,
                 "The BVH files' length unit, sent in their skeleton (BVH files do not say)")
      ->check(CLI::IsMember({"mm", "cm", "m", "in"}))
      ->capture_default_str();
  app.add_option("--scenario", scenario_file, "YAML scenario: subjects and timed style events (docs/scenario.md)")
      ->type_name("FILE.yaml");
  app.add_option("--subject", subject_name, "Name of the subject (only with one --bvh/--h36m input); default: file stem")
      ->type_name("NAME");
  app.add_option("--style-demo", style_demos,
                 "Publish frames FROM..TO (TO exclusive) of a .bvh/.txt as the subject's style demonstration "
                 "at the start; SUBJECT= needed with several subjects")
      ->type_name("[SUBJECT=]FILE[:FROM:TO]");

  app.add_option("--pub", options.endpoint, "Endpoint to bind; tcp://127.0.0.1:* picks a free port")
      ->type_name("ENDPOINT")
      ->capture_default_str();
  app.add_option("--endpoint-file", options.endpoint_file, "Write the bound endpoint to FILE (for wildcard ports)")
      ->type_name("FILE");
  app.add_option("--rate", options.rate, "Playback speed (2: twice the file's frame rate)")
      ->check(stylecast::cli::positive())
      ->capture_default_str();
  app.add_flag("--loop", loop, "Start again after the last take (command-line subjects)");
  app.add_option("--start-frame", start_frame, "Start at this frame of the first take (command-line subjects)")
      ->check(stylecast::cli::non_negative())
      ->capture_default_str();
  app.add_option("--duration", duration_s, "Stop after S wall-clock seconds")->type_name("S")->check(stylecast::cli::positive());
  app.add_option("--publisher-id", options.publisher_id, "Header.publisher_id of every message")
      ->capture_default_str();
  app.add_option("--latch-period", latch_period_ms, "Re-send interval of skeleton/ and style/ topics (ms)")
      ->check(stylecast::cli::in_range(10, 10000))
      ->capture_default_str();

  const std::string faults = "Faults";
  sim::FaultOptions& f = options.faults;
  const auto probability = stylecast::cli::in_range(0.0, 1.0);
  app.add_option("--drop", f.drop_p, "Probability of dropping a frame")->type_name("P")->check(probability)->group(faults);
  app.add_option("--duplicate", f.duplicate_p, "Probability of sending a frame twice")
      ->type_name("P")->check(probability)->group(faults);
  app.add_option("--reorder", f.reorder_p, "Probability of swapping a frame with the next")
      ->type_name("P")->check(probability)->group(faults);
  app.add_option("--jitter-ms", f.jitter_ms, "Delay every frame by a random 0..MS ms")
      ->type_name("MS")->check(stylecast::cli::non_negative())->group(faults);
  app.add_option("--nan", f.nan_p, "Probability of a NaN in a frame")->type_name("P")->check(probability)->group(faults);
  app.add_option("--nan-burst", f.nan_burst, "Frames a NaN strike spoils in a row")
      ->type_name("N")->check(stylecast::cli::in_range(1, 1000))->capture_default_str()->group(faults);
  app.add_option("--truncate", f.truncate_p, "Probability of a truncated payload")
      ->type_name("P")->check(probability)->group(faults);
  app.add_option("--garbage", f.garbage_p, "Probability of a payload of random bytes")
      ->type_name("P")->check(probability)->group(faults);
  app.add_option("--pause-every", f.pause_every_s, "The rig freezes every S seconds ...")
      ->type_name("S")->check(stylecast::cli::non_negative())->group(faults);
  app.add_option("--pause-for", f.pause_for_s, "... for F seconds (frames skipped)")
      ->type_name("F")->check(stylecast::cli::non_negative())->group(faults);
  app.add_option("--seed", f.seed, "Seed of the fault decisions")->capture_default_str()->group(faults);
  app.add_option("--fault-log", options.fault_log, "Write one JSON line per injected fault to FILE")
      ->type_name("FILE")->group(faults);

  const std::string security = "CURVE security (docs/security.md)";
  std::string curve_key, curve_server_key;
  app.add_option("--curve-key", curve_key, "This publisher's key pair (stylecast keygen); its NAME.pub must be in the "
                                           "node's --allow-publishers")
      ->type_name("FILE.key")->check(CLI::ExistingFile)->group(security);
  app.add_option("--curve-server-key", curve_server_key, "The node's public key (its NAME.pub): only that node can "
                                                         "read the streams")
      ->type_name("FILE.pub")->check(CLI::ExistingFile)->group(security);

  const std::string output = "Output";
  app.add_flag("-q,--quiet", options.quiet, "No start-up and status lines")->group(output);
  app.add_option("--status-period", options.status_period_s, "Seconds between status lines")
      ->check(stylecast::cli::positive())->capture_default_str()->group(output);
  app.add_option("--summary-json", options.summary_json, "Write the final summary (counts, faults) as JSON to FILE")
      ->type_name("FILE")->group(output);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return stylecast::cli::report(app, e, "stylecast-sim");
  }
  options.clip_options.bvh_up_axis = bvh_up == "z" ? 2 : 1;

  try {
    if (curve_key.empty() != curve_server_key.empty()) {
      std::cerr << "stylecast-sim: CURVE needs both --curve-key (this publisher's key pair) and --curve-server-key "
                   "(the node's public key)\n";
      return 2;
    }
    if (!curve_key.empty()) {
      options.curve = transport::curve_client_options(transport::load_key_pair(curve_key),
                                                      transport::load_public_key(curve_server_key));
      if (!options.quiet)
        std::cerr << "stylecast-sim: CURVE on: publishing as " << options.curve.public_key << " (" << curve_key
                  << ") to the node " << options.curve.server_key << " (" << curve_server_key << ")\n";
    }
    if (duration_s > 0.0) options.duration_s = duration_s;
    options.latch_period = std::chrono::milliseconds(latch_period_ms);
    options.faults.validate();

    const std::size_t inputs = bvh_inputs.size() + h36m_inputs.size();
    if (subject_name && inputs != 1) {
      std::cerr << "stylecast-sim: --subject names one subject, but " << inputs
                << " --bvh/--h36m inputs were given (name several subjects in a --scenario)\n";
      return 2;
    }
    std::vector<std::string> names;
    auto add_subject = [&](const std::string& input) {
      sim::SubjectConfig config;
      config.source = input;
      config.name = subject_name ? *subject_name : sim::unique_subject_name(sim::subject_name_from_path(input), names);
      config.loop = loop;
      config.start_frame = start_frame;
      config.clip_options = options.clip_options;
      names.push_back(config.name);
      options.subjects.push_back(std::move(config));
    };
    for (const std::string& input : bvh_inputs) add_subject(input);
    for (const std::string& input : h36m_inputs) {
      if (std::filesystem::is_directory(input))
        throw InputError(input, "--h36m takes an exponential-map .txt file, not a directory");
      add_subject(input);
    }

    if (!scenario_file.empty()) {
      sim::Scenario scenario = sim::load_scenario(scenario_file, options.clip_options);
      for (sim::SubjectConfig& s : scenario.subjects) options.subjects.push_back(std::move(s));
      for (sim::StyleEvent& e : scenario.events) options.events.push_back(std::move(e));
    }

    for (const std::string& text : style_demos) {
      sim::DemoArgument demo = sim::parse_demo_argument(text);
      sim::StyleEvent event;
      event.action = sim::StyleAction::kDemonstration;
      event.demo = demo.demo;
      event.origin = "--style-demo " + text;
      if (demo.subject) {
        event.subject = *demo.subject;
      } else if (options.subjects.size() == 1) {
        event.subject = options.subjects.front().name;
      } else {
        std::cerr << "stylecast-sim: --style-demo " << text << ": " << options.subjects.size()
                  << " subjects are replayed; say which one: --style-demo SUBJECT=" << text << "\n";
        return 2;
      }
      options.events.push_back(std::move(event));
    }
    if (options.subjects.empty()) {
      std::cerr << "stylecast-sim: nothing to replay: give --bvh, --h36m or a --scenario with subjects (see --help)\n";
      return 2;
    }

    sim::Simulator simulator(std::move(options), std::cerr);
    simulator.run(stylecast::stop_requested());
    return 0;
  } catch (const InputError& e) {
    std::cerr << "stylecast-sim: " << e.what() << "\n";
    return 1;
  } catch (const transport::TransportError& e) {
    std::cerr << "stylecast-sim: " << e.what() << "\n";
    return 1;
  } catch (const std::invalid_argument& e) {
    std::cerr << "stylecast-sim: " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "stylecast-sim: error: " << e.what() << "\n";
    return 1;
  }
}
