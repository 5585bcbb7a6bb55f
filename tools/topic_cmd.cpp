// stylecast topic list|echo|hz: look at the traffic of a running publisher (a node, the
// simulator), like `ros2 topic` or `gz topic`.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdint>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include <google/protobuf/util/time_util.h>
#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "subscription.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/transport/message_summary.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "stylecast/transport/topic.hpp"
#include "stylecast/transport/topic_stats.hpp"

namespace stylecast::tools {
namespace {

namespace tr = stylecast::transport;
using Clock = std::chrono::steady_clock;
using Json = nlohmann::ordered_json;

// Exit codes shared by the three subcommands (and stated in their --help); 1 and 2 are
// subscription.hpp's kExitBadEndpoint and kExitBadArguments.
constexpr int kExitCountNotReached = 3;  // echo --count N with --duration: fewer arrived in time


// ---------------------------------------------------------------------------------------
// Options, endpoint and topic filters

struct TopicOptions {
  std::string command;  // "list", "echo", "hz": for messages
  std::string endpoint;
  std::vector<std::string> topics;
  double duration_s = 0;  // 0: until Ctrl-C (or --count)
  bool json = false;
  bool quiet = false;
  // echo
  std::uint64_t count = 0;
  bool full = false;
  std::size_t max_values = 8;
  // hz
  std::size_t window = tr::TopicStatistics::kDefaultWindow;
  // CURVE (docs/security.md)
  std::string curve_key;         // this side's NAME.key
  std::string curve_server_key;  // the publisher's (node's) NAME.pub: this side is the client
};

Subscription subscription_of(const TopicOptions& opt) {
  return {"stylecast topic " + opt.command, {opt.endpoint}, opt.topics, opt.curve_key, opt.curve_server_key};
}

Connection open_subscriber(const TopicOptions& opt) { return tools::open_subscriber(subscription_of(opt)); }

std::string filters_text(const TopicOptions& opt) { return tools::filters_text(opt.topics); }

std::string type_frame(const tr::Multipart& frames) {
  return frames.size() > 1 ? tr::printable_wire_text(frames[1], 64) : std::string("(none)");
}

std::string dump(const Json& json) { return json.dump(-1, ' ', false, Json::error_handler_t::replace); }

std::string seconds_text(double seconds) {
  char text[32];
  std::snprintf(text, sizeof text, "%.1f", seconds);
  return text;
}

Json optional_number(const std::optional<double>& value) { return value ? Json(*value) : Json(nullptr); }

Json sequence_json(const tr::SequenceCounts& s) {
  return Json{{"missing", s.missing},         {"gaps", s.gaps},         {"duplicates", s.duplicates},
              {"out_of_order", s.out_of_order}, {"restarts", s.restarts}, {"unsequenced", s.unsequenced}};
}

Json publishers_json(const tr::TopicReport& r) {
  Json out = Json::array();
  for (const tr::PublisherReport& p : r.publishers) {
    Json j{{"publisher_id", p.publisher_id},
           {"messages", p.messages},
           {"first_sequence", p.first_sequence},
           {"last_sequence", p.last_sequence}};
    j.update(sequence_json(p.sequence));
    out.push_back(std::move(j));
  }
  return out;
}

Json rejected_json(const tr::TopicReport& r) {
  Json by_error = Json::object();
  for (tr::DecodeError e : tr::kAllDecodeErrors)
    if (r.rejected_by_error[e] > 0) by_error[std::string(tr::to_string(e))] = r.rejected_by_error[e];
  return by_error;
}

// ---------------------------------------------------------------------------------------
// list

void run_list(const TopicOptions& opt) {
  Connection connection = open_subscriber(opt);
  tr::Subscriber& subscriber = connection.subscriber;
  if (!opt.quiet)
    std::cerr << "stylecast topic list: listening on " << opt.endpoint << " for " << opt.duration_s
              << " s (Ctrl-C to stop early)\n";
  tr::TopicStatistics stats;
  std::map<std::string, std::set<std::string>> types;  // by topic as TopicStatistics names it
  ReceiveLoop loop(subscription_of(opt), subscriber, opt.duration_s, opt.quiet);
  while (!loop.done()) {
    std::optional<Received> r = loop.next();
    if (!r) continue;
    if (r->decoded) {
      stats.feed(*r->decoded, r->steady_time);
      types[tr::to_string(r->decoded->topic)].insert(type_frame(r->frames));
    } else {
      stats.feed_rejected(r->decoded.error(), r->steady_time);
      const std::string& topic = r->decoded.error().topic;
      types[topic.empty() ? "(no topic)" : tr::printable_wire_text(topic, 64)].insert(type_frame(r->frames));
    }
  }
  const double elapsed_s = loop.elapsed_s();
  const std::vector<tr::TopicReport> reports = stats.report();
  auto joined_types = [&](const std::string& topic) {
    std::string out;
    for (const std::string& t : types[topic]) out += (out.empty() ? "" : ",") + t;
    return out;
  };

  if (opt.json) {
    Json topics = Json::array();
    for (const tr::TopicReport& r : reports) {
      Json publishers = Json::array();
      for (const tr::PublisherReport& p : r.publishers)
        publishers.push_back(Json{{"publisher_id", p.publisher_id}, {"messages", p.messages}});
      Json type_list = Json::array();
      for (const std::string& t : types[r.topic]) type_list.push_back(t);
      topics.push_back(Json{{"topic", r.topic},
                            {"types", std::move(type_list)},
                            {"messages", r.messages},
                            {"rejected", r.rejected},
                            {"mean_rate_hz", optional_number(r.mean_rate_hz)},
                            {"publishers", std::move(publishers)}});
    }
    std::cout << dump(Json{{"endpoint", opt.endpoint}, {"duration_s", elapsed_s}, {"topics", std::move(topics)}})
              << std::endl;
    return;
  }

  if (reports.empty()) {
    std::cout << "no topics seen on " << opt.endpoint << " (" << filters_text(opt) << ") in "
              << seconds_text(elapsed_s) << " s\n";
    return;
  }
  std::size_t topic_width = 5, type_width = 4;
  for (const tr::TopicReport& r : reports) {
    topic_width = std::max(topic_width, r.topic.size());
    type_width = std::max(type_width, joined_types(r.topic).size());
  }
  auto pad = [](std::string s, std::size_t w) { return s.size() >= w ? s : s + std::string(w - s.size(), ' '); };
  char numbers[64];
  std::cout << pad("TOPIC", topic_width) << "  " << pad("TYPE", type_width) << "      MSGS  REJECTED   MEAN_HZ  PUBLISHERS\n";
  std::uint64_t total = 0;
  for (const tr::TopicReport& r : reports) {
    std::string publishers;
    for (const tr::PublisherReport& p : r.publishers)
      publishers += (publishers.empty() ? "" : ",") + (p.publisher_id.empty() ? std::string("(no id)") : p.publisher_id);
    if (publishers.empty()) publishers = "-";
    char rate[24] = "-";
    if (r.mean_rate_hz) std::snprintf(rate, sizeof rate, "%.1f", *r.mean_rate_hz);
    std::snprintf(numbers, sizeof numbers, "%10llu %9llu %9s", static_cast<unsigned long long>(r.messages),
                  static_cast<unsigned long long>(r.rejected), rate);
    std::cout << pad(r.topic, topic_width) << "  " << pad(joined_types(r.topic), type_width) << numbers << "  "
              << publishers << "\n";
    total += r.messages + r.rejected;
  }
  std::cout << reports.size() << " topic" << (reports.size() == 1 ? "" : "s") << ", " << total << " messages in "
            << seconds_text(elapsed_s) << " s\n";
}

// ---------------------------------------------------------------------------------------
// echo

std::string echo_json_line(const Received& r) {
  const std::string receive_time = google::protobuf::util::TimeUtil::ToString(tr::to_timestamp(r.wall_time));
  if (r.decoded) {
    const tr::Envelope& envelope = *r.decoded;
    std::string message;
    try {
      message = std::visit([](const auto& m) { return tr::message_to_json(m); }, envelope.message);
    } catch (const std::runtime_error& e) {  // out of the JSON mapping's range: say so, keep going
      return dump(Json{{"topic", tr::to_string(envelope.topic)},
                       {"type", type_frame(r.frames)},
                       {"receive_time", receive_time},
                       {"error", "json"},
                       {"reason", e.what()}});
    }
    // The message is protobuf's JSON already: splice it in rather than parse and re-print it.
    return "{\"topic\":" + dump(Json(tr::to_string(envelope.topic))) + ",\"type\":" + dump(Json(type_frame(r.frames))) +
           ",\"receive_time\":" + dump(Json(receive_time)) + ",\"message\":" + message + "}";
  }
  const tr::DecodeFailure& f = r.decoded.error();
  return dump(Json{{"topic", tr::printable_wire_text(f.topic, 64)},
                   {"type", type_frame(r.frames)},
                   {"receive_time", receive_time},
                   {"error", std::string(tr::to_string(f.error))},
                   {"reason", f.message}});
}

void run_echo(const TopicOptions& opt) {
  Connection connection = open_subscriber(opt);
  tr::Subscriber& subscriber = connection.subscriber;
  tr::SummaryOptions summary;
  summary.full = opt.full;
  summary.max_values = opt.max_values;
  std::uint64_t printed = 0;
  tr::DecodeErrorCounts rejected;
  ReceiveLoop loop(subscription_of(opt), subscriber, opt.duration_s, opt.quiet);
  while (!loop.done() && (opt.count == 0 || printed < opt.count)) {
    std::optional<Received> r = loop.next();
    if (!r) continue;
    ++printed;
    if (!r->decoded) rejected.add(r->decoded.error().error);
    if (opt.json) {
      std::cout << echo_json_line(*r) << "\n";
    } else if (r->decoded) {
      summary.receive_time = r->wall_time;
      std::cout << tr::summarize(*r->decoded, summary);
    } else {
      std::cout << tr::summarize(r->decoded.error()) << "\n";
    }
    std::cout.flush();
  }
  if (!opt.quiet) {
    std::cerr << "stylecast topic echo: " << printed << " message" << (printed == 1 ? "" : "s");
    if (rejected.total() > 0) {
      std::cerr << " (" << rejected.total() << " rejected:";
      for (tr::DecodeError e : tr::kAllDecodeErrors)
        if (rejected[e] > 0) std::cerr << " " << tr::to_string(e) << " " << rejected[e];
      std::cerr << ")";
    }
    std::cerr << " in " << seconds_text(loop.elapsed_s()) << " s\n";
  }
  if (opt.count > 0 && printed < opt.count && !loop.interrupted()) {
    if (!opt.quiet)
      std::cerr << "stylecast topic echo: --count " << opt.count << " not reached in --duration " << opt.duration_s
                << " s\n";
    throw ExitRequest{kExitCountNotReached};
  }
}

// ---------------------------------------------------------------------------------------
// hz

Json rate_json(const tr::TopicReport& r, double elapsed_s) {
  Json interval = nullptr;
  if (r.interval)
    interval = Json{{"mean", r.interval->mean_s}, {"min", r.interval->min_s}, {"max", r.interval->max_s},
                    {"std", r.interval->stddev_s}};
  Json j{{"record", "rate"},
         {"elapsed_s", elapsed_s},
         {"topic", r.topic},
         {"rate_hz", optional_number(r.rate_hz)},
         {"window", r.window_messages},
         {"interval_s", std::move(interval)},
         {"messages", r.messages},
         {"rejected", r.rejected}};
  j.update(sequence_json(r.sequence));
  j["publishers"] = publishers_json(r);
  return j;
}

Json summary_json(const TopicOptions& opt, const tr::TopicStatistics& stats, const std::vector<tr::TopicReport>& reports,
                  double elapsed_s) {
  Json topics = Json::array();
  tr::SequenceCounts total;
  for (const tr::TopicReport& r : reports) {
    Json j{{"topic", r.topic},
           {"messages", r.messages},
           {"mean_rate_hz", optional_number(r.mean_rate_hz)},
           {"rejected", r.rejected},
           {"rejected_by_error", rejected_json(r)},
           {"last_rejection", r.last_rejection}};
    j.update(sequence_json(r.sequence));
    j["publishers"] = publishers_json(r);
    topics.push_back(std::move(j));
    total += r.sequence;
  }
  Json j{{"record", "summary"},
         {"endpoint", opt.endpoint},
         {"duration_s", elapsed_s},
         {"messages", stats.total_messages()},
         {"rejected", stats.total_rejected()}};
  j.update(sequence_json(total));
  j["topics"] = std::move(topics);
  return j;
}

void print_rates(const TopicOptions& opt, const tr::TopicStatistics& stats, double elapsed_s,
                 Clock::time_point previous_tick, Clock::time_point now) {
  const std::vector<tr::TopicReport> reports = stats.report();
  std::size_t width = 0;
  for (const tr::TopicReport& r : reports) width = std::max(width, r.topic.size());
  char prefix[32];
  std::snprintf(prefix, sizeof prefix, "%7.1f s  ", elapsed_s);
  for (const tr::TopicReport& r : reports) {
    if (opt.json) {
      std::cout << dump(rate_json(r, elapsed_s)) << "\n";
    } else if (r.last_receive < previous_tick) {
      char silent[64];
      std::snprintf(silent, sizeof silent, "no new messages for %.1f s",
                    std::chrono::duration<double>(now - r.last_receive).count());
      std::cout << prefix << r.topic << std::string(width - r.topic.size(), ' ') << "  " << silent << "\n";
    } else {
      std::cout << prefix << tr::format_rate_line(r, width) << "\n";
    }
  }
  std::cout.flush();
}

void run_hz(const TopicOptions& opt) {
  Connection connection = open_subscriber(opt);
  tr::Subscriber& subscriber = connection.subscriber;
  tr::TopicStatistics stats(opt.window);
  ReceiveLoop loop(subscription_of(opt), subscriber, opt.duration_s, opt.quiet);
  Clock::time_point previous_tick = loop.start();
  Clock::time_point next_tick = loop.start() + std::chrono::seconds(1);
  while (!loop.done()) {
    if (std::optional<Received> r = loop.next(next_tick)) {
      if (r->decoded)
        stats.feed(*r->decoded, r->steady_time);
      else
        stats.feed_rejected(r->decoded.error(), r->steady_time);
    }
    const Clock::time_point now = Clock::now();
    if (now >= next_tick) {
      print_rates(opt, stats, loop.elapsed_s(), previous_tick, now);
      previous_tick = now;
      next_tick += std::chrono::seconds(1);
      if (next_tick <= now) next_tick = now + std::chrono::seconds(1);  // fell behind: no burst of lines
    }
  }
  const double elapsed_s = loop.elapsed_s();
  const std::vector<tr::TopicReport> reports = stats.report();
  if (opt.json) {
    std::cout << dump(summary_json(opt, stats, reports, elapsed_s)) << std::endl;
  } else if (reports.empty()) {
    std::cout << "no messages received from " << opt.endpoint << " (" << filters_text(opt) << ") in "
              << seconds_text(elapsed_s) << " s\n";
  } else {
    std::cout << "\n" << tr::format_summary(reports, elapsed_s) << std::flush;
  }
}

// ---------------------------------------------------------------------------------------
// Command-line

const char* const kEndpointHelp = "Publisher endpoint, as it binds: tcp://HOST:PORT or ipc://PATH";
const char* const kTopicsHelp =
    "Topics: KIND/NAME (pose/S1) exactly, a prefix ending in '/' (pose/) or in '*' (pose/S1*). Default: all";
const char* const kExitCodes =
    "Exit codes: 0 done (also after Ctrl-C), 1 bad endpoint or transport failure, 2 bad topic filter";

void add_common(CLI::App* cmd, const std::shared_ptr<TopicOptions>& opt, bool default_duration) {
  cmd->add_option("endpoint", opt->endpoint, kEndpointHelp)->required();
  cmd->add_option("topics", opt->topics, kTopicsHelp);
  if (default_duration)
    cmd->add_option("--duration", opt->duration_s, "Seconds to listen")
        ->capture_default_str()
        ->check(stylecast::cli::positive());
  else
    cmd->add_option("--duration", opt->duration_s, "Seconds to listen (default: until Ctrl-C)")
        ->check(stylecast::cli::positive());
  cmd->add_flag("-q,--quiet", opt->quiet, "No progress or hint lines on stderr");
  add_curve_client_options(cmd, opt->curve_key, opt->curve_server_key);
}

}  // namespace

void add_topic_commands(CLI::App& app) {
  CLI::App* topic = app.add_subcommand(
      "topic", "Inspect a running publisher's traffic (node, simulator): list topics, echo messages, measure rates.");
  topic->require_subcommand(1);

  auto list_opt = std::make_shared<TopicOptions>();
  list_opt->command = "list";
  list_opt->duration_s = 2;
  CLI::App* list = topic->add_subcommand("list", "Listen for a while and list the topics seen");
  add_common(list, list_opt, true);
  list->add_flag("--json", list_opt->json,
                 "One JSON object: {endpoint, duration_s, topics: [{topic, types, messages, rejected, mean_rate_hz, "
                 "publishers: [{publisher_id, messages}]}]}");
  list->footer(
      "Output: one row per topic: the type names it carried (normally the one its kind carries), messages decoded,\n"
      "messages rejected by the decoder, mean rate over the listening time, and the publisher_ids seen.\n"
      "ZeroMQ has no discovery: only topics that publish while we listen appear (state topics such as skeleton/\n"
      "are re-sent several times a second). Stops early on Ctrl-C.\n" +
      std::string(kExitCodes));
  list->callback([list_opt] { run_list(*list_opt); });

  auto echo_opt = std::make_shared<TopicOptions>();
  echo_opt->command = "echo";
  CLI::App* echo = topic->add_subcommand("echo", "Print each message received");
  add_common(echo, echo_opt, false);
  echo->add_option("-n,--count", echo_opt->count, "Stop after N messages (0: no limit)")
      ->check(stylecast::cli::non_negative());
  echo->add_flag("--json", echo_opt->json,
                 "One JSON object per line: {topic, type, receive_time, message} with the message in protobuf's JSON "
                 "mapping (.proto field names; 64-bit integers as strings), or {topic, type, receive_time, error, "
                 "reason} for a rejected message");
  echo->add_flag("--full", echo_opt->full, "After each summary, the whole message in protobuf text format");
  echo->add_option("--values", echo_opt->max_values, "Values of long arrays shown in a summary")
      ->capture_default_str()
      ->check(stylecast::cli::positive());
  echo->footer(
      "Output: one block per message. Its first line is topic, type, header.sequence, publisher_id and subject;\n"
      "the second the capture time (UTC), publish_time - capture_time and the age on arrival (receiver's clock\n"
      "minus publish_time: only meaningful on one machine or with synchronised clocks). Then per type: PoseFrame\n"
      "frame index, skeleton id, joint count, root position and the first rotations; PredictedWindow first frame,\n"
      "frames x joints, first values, model, style and compute latency; Skeleton, StyleDemo and NodeStatus their\n"
      "key fields. A message the decoder rejects is one line 'TOPIC  REJECTED <error>: <why>' and is counted;\n"
      "the count goes to stderr at the end.\n" +
      std::string(kExitCodes) + ", 3 --count not reached within --duration");
  echo->callback([echo_opt] { run_echo(*echo_opt); });

  auto hz_opt = std::make_shared<TopicOptions>();
  hz_opt->command = "hz";
  CLI::App* hz = topic->add_subcommand("hz", "Measure message rates and sequence gaps per topic");
  add_common(hz, hz_opt, false);
  hz->add_option("--window", hz_opt->window, "Messages in the sliding window of the rate")
      ->capture_default_str()
      ->check(stylecast::cli::in_range(2, 1'000'000));
  hz->add_flag("--json", hz_opt->json,
               "One JSON object per line: every second {record: \"rate\", topic, rate_hz, window, interval_s: {mean, "
               "min, max, std}, messages, missing, gaps, duplicates, out_of_order, restarts, unsequenced, rejected, "
               "publishers}, per topic; at the end {record: \"summary\", duration_s, messages, ..., topics: [...]}");
  hz->footer(
      "Output: every second, one line per topic: the rate over the last --window messages (receive times in this\n"
      "process), the mean, min, max and standard deviation of the intervals between them, the messages so far, and\n"
      "the health of header.sequence per publisher_id and topic: missing (numbers skipped, in how many gaps), dup\n"
      "(a number again; normal on skeleton/ and style/, which re-send their state), reorder (arrived after a higher\n"
      "number), restarts (fell back to 1), rejected (failed to decode). On exit (Ctrl-C or --duration) a summary\n"
      "table: messages, mean rate over the whole run and the same counts per topic (per publisher when several).\n" +
      std::string(kExitCodes));
  hz->callback([hz_opt] { run_hz(*hz_opt); });
}

}  // namespace stylecast::tools
