// stylecast topic list|echo|hz: look at the traffic of a running publisher (a node, the
// simulator), like `ros2 topic` or `gz topic`.
#include <netdb.h>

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

// Exit codes shared by the three subcommands (and stated in their --help).
constexpr int kExitBadEndpoint = 1;   // malformed endpoint or a transport failure
constexpr int kExitBadArguments = 2;  // a topic filter that can match nothing
constexpr int kExitCountNotReached = 3;  // echo --count N with --duration: fewer arrived in time

constexpr auto kPollInterval = std::chrono::milliseconds(100);   // longest wait before seeing Ctrl-C
constexpr auto kSilenceHint = std::chrono::seconds(3);            // when "nothing received yet" is said

// ---------------------------------------------------------------------------------------
// Ctrl-C and SIGTERM: the process's stop flag (common/stop_signal.hpp), which the loops poll.

class StopSignals {
 public:
  StopSignals() { install_stop_handlers(); }
  bool requested() const { return stop_requested().load(); }
};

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

[[noreturn]] void fail(const TopicOptions& opt, int code, const std::string& message) {
  std::cerr << "stylecast topic " << opt.command << ": " << message << "\n";
  throw ExitRequest{code};
}

void check_endpoint(const TopicOptions& opt) {
  const std::string& e = opt.endpoint;
  auto starts_with = [&](const char* prefix) { return e.rfind(prefix, 0) == 0; };
  if (starts_with("inproc://"))
    fail(opt, kExitBadEndpoint, "endpoint '" + e + "': inproc:// only reaches sockets inside one process; use the "
                                "tcp:// or ipc:// endpoint the publisher binds");
  if (!starts_with("tcp://") && !starts_with("ipc://"))
    fail(opt, kExitBadEndpoint, "endpoint '" + e + "': expected tcp://HOST:PORT or ipc://PATH, e.g. tcp://127.0.0.1:5555");
  if (!starts_with("tcp://")) return;
  if (e.find('*') != std::string::npos)
    fail(opt, kExitBadEndpoint, "endpoint '" + e + "': a wildcard is for binding; give the port the publisher bound");
  // ZeroMQ resolves and connects in the background, forever: check what it would not report.
  std::string address = e.substr(6);
  if (const std::size_t semicolon = address.rfind(';'); semicolon != std::string::npos)
    address = address.substr(semicolon + 1);  // tcp://SOURCE;HOST:PORT
  const std::size_t colon = address.rfind(':');
  const std::string port = colon == std::string::npos ? "" : address.substr(colon + 1);
  const bool numeric = !port.empty() && port.size() <= 5 && std::all_of(port.begin(), port.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
  if (!numeric || std::stoi(port) < 1 || std::stoi(port) > 65535)
    fail(opt, kExitBadEndpoint, "endpoint '" + e + "': expected a port 1-65535 after the host, e.g. tcp://127.0.0.1:5555");
  std::string host = address.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int error = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (found != nullptr) freeaddrinfo(found);
  if (error != 0)
    fail(opt, kExitBadEndpoint, "endpoint '" + e + "': cannot resolve host '" + host + "': " + gai_strerror(error));
}

// A filter is a topic (pose/S1: exactly that one), a prefix ending in '/' (pose/: every
// subject) or ending in '*' (pose/S1*: pose/S1, pose/S10, ...).
struct TopicFilter {
  std::string text;
  bool prefix;
};

bool is_topic_kind(const std::string& kind) {
  return std::any_of(std::begin(tr::kAllTopicKinds), std::end(tr::kAllTopicKinds),
                     [&](tr::TopicKind k) { return tr::topic_prefix(k) == kind + "/"; });
}

TopicFilter parse_filter(const TopicOptions& opt, const std::string& text) {
  const std::string kinds = "pose, skeleton, style, prediction, status";
  const bool star = !text.empty() && text.back() == '*';
  const std::string stem = star ? text.substr(0, text.size() - 1) : text;
  if (star || stem.empty() || stem.back() == '/') {
    const std::size_t slash = stem.find('/');
    if (slash != std::string::npos) {
      const std::string kind = stem.substr(0, slash);
      if (!is_topic_kind(kind)) fail(opt, kExitBadArguments, "topic '" + text + "': unknown kind '" + kind + "' (" + kinds + ")");
      if (stem.find('/', slash + 1) != std::string::npos)
        fail(opt, kExitBadArguments, "topic '" + text + "': names cannot contain '/'");
    }
    return {stem, true};
  }
  if (!tr::parse_topic(text)) {
    const std::size_t slash = text.find('/');
    const std::string kind = text.substr(0, slash);
    if (slash == std::string::npos || !is_topic_kind(kind))
      fail(opt, kExitBadArguments,
           "topic '" + text + "': give KIND/NAME (pose/S1), a prefix ending in '/' (pose/) or in '*' (pose/S1*); kinds: " +
               kinds);
    fail(opt, kExitBadArguments,
         "topic '" + text + "': invalid name '" + text.substr(slash + 1) + "' (1-64 characters of [A-Za-z0-9_.-])");
  }
  return {text, false};
}

std::string filters_text(const TopicOptions& opt) {
  if (opt.topics.empty()) return "all topics";
  std::string out;
  for (const std::string& t : opt.topics) out += (out.empty() ? "" : " ") + t;
  return out;
}

// The subscriber and, when it is a CURVE server, the authenticator it needs (destroyed after it).
struct Connection {
  std::unique_ptr<tr::ZapAuthenticator> authenticator;
  tr::Subscriber subscriber;
};

// CURVE roles: with --curve-server-key this side is a client of the publisher (a node's PUB);
// its own key is --curve-key or, without one, a fresh key pair (enough for a node that admits
// any subscriber). With --curve-key alone it is a server, as the node is towards publishers: a
// CURVE publisher such as stylecast-sim only talks to the holder of the key it was given, and
// whoever holds that key may listen; any client is admitted.
tr::SocketOptions socket_options(const TopicOptions& opt, tr::Context& context,
                                 std::unique_ptr<tr::ZapAuthenticator>& authenticator) {
  tr::SocketOptions options;
  if (opt.curve_key.empty() && opt.curve_server_key.empty()) return options;
  const tr::CurveKeyPair own = opt.curve_key.empty() ? tr::generate_curve_key_pair() : tr::load_key_pair(opt.curve_key);
  if (!opt.curve_server_key.empty()) {
    options.curve = tr::curve_client_options(own, tr::load_public_key(opt.curve_server_key));
  } else {
    options.curve = tr::curve_server_options(own, tr::kPublisherDomain);
    authenticator = std::make_unique<tr::ZapAuthenticator>(
        context, std::vector<tr::ZapAuthenticator::Policy>{{std::string(tr::kPublisherDomain), std::nullopt}});
  }
  return options;
}

// Connects and subscribes; exits 1 (bad endpoint) or 2 (bad filter) with a message.
Connection open_subscriber(const TopicOptions& opt) {
  check_endpoint(opt);
  std::vector<TopicFilter> filters;
  for (const std::string& t : opt.topics) filters.push_back(parse_filter(opt, t));
  if (filters.empty()) filters.push_back({"", true});
  try {
    tr::Context context;
    std::unique_ptr<tr::ZapAuthenticator> authenticator;
    const tr::SocketOptions options = socket_options(opt, context, authenticator);
    tr::Subscriber subscriber(context, options);
    subscriber.connect(opt.endpoint);
    for (const TopicFilter& f : filters) {
      if (f.prefix)
        subscriber.subscribe_prefix(f.text);
      else
        subscriber.subscribe(f.text);
    }
    return Connection{std::move(authenticator), std::move(subscriber)};
  } catch (const tr::TransportError& e) {
    fail(opt, kExitBadEndpoint, "cannot connect to '" + opt.endpoint + "': " + e.what());
  }
}

// ---------------------------------------------------------------------------------------
// The receive loop shared by the subcommands

struct Received {
  Clock::time_point steady_time;
  std::chrono::system_clock::time_point wall_time;
  tr::Multipart frames;
  Result<tr::Envelope, tr::DecodeFailure> decoded;
};

class ReceiveLoop {
 public:
  ReceiveLoop(const TopicOptions& opt, tr::Subscriber& subscriber) : opt_(opt), subscriber_(subscriber) {
    start_ = Clock::now();
    deadline_ = opt.duration_s > 0 ? start_ + std::chrono::duration_cast<Clock::duration>(
                                                  std::chrono::duration<double>(opt.duration_s))
                                   : Clock::time_point::max();
  }

  /// Waits until `until` (at most kPollInterval) for a message. nullopt when none came; `done()`
  /// says whether to stop.
  std::optional<Received> next(Clock::time_point until = Clock::time_point::max()) {
    const Clock::time_point now = Clock::now();
    warn_if_silent(now);
    const Clock::time_point limit = std::min({until, deadline_, now + kPollInterval});
    const auto timeout = std::chrono::ceil<std::chrono::milliseconds>(std::max(limit - now, Clock::duration::zero()));
    std::optional<tr::Multipart> frames;
    try {
      frames = subscriber_.receive_raw(timeout);
    } catch (const tr::TransportError& e) {
      fail(opt_, kExitBadEndpoint, std::string("receive from '") + opt_.endpoint + "': " + e.what());
    }
    warn_if_handshake_failed();
    if (!frames) return std::nullopt;
    ++received_;
    auto decoded = tr::decode(*frames);
    return Received{Clock::now(), std::chrono::system_clock::now(), std::move(*frames), std::move(decoded)};
  }

  bool done() const { return stop_.requested() || Clock::now() >= deadline_; }
  bool interrupted() const { return stop_.requested(); }
  double elapsed_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  Clock::time_point start() const { return start_; }

 private:
  // ZeroMQ retries a refused handshake forever in silence: say once why nothing arrives.
  void warn_if_handshake_failed() {
    if (handshake_warned_ || opt_.quiet || subscriber_.handshake_failure_count() == 0) return;
    handshake_warned_ = true;
    const auto failure = subscriber_.last_handshake_failure();
    std::cerr << "stylecast topic " << opt_.command << ": handshake with " << failure->endpoint
              << " failed: " << failure->reason << "; retrying (see docs/security.md)\n";
  }

  void warn_if_silent(Clock::time_point now) {
    if (received_ > 0 || warned_ || opt_.quiet || now - start_ < kSilenceHint) return;
    warned_ = true;
    std::cerr << "stylecast topic " << opt_.command << ": nothing received from " << opt_.endpoint << " ("
              << filters_text(opt_) << ") in " << std::chrono::duration_cast<std::chrono::seconds>(kSilenceHint).count()
              << " s; still listening. Is a publisher bound there? (ZeroMQ cannot tell a silent publisher from none.)\n";
  }

  const TopicOptions& opt_;
  tr::Subscriber& subscriber_;
  StopSignals stop_;
  Clock::time_point start_, deadline_;
  std::uint64_t received_ = 0;
  bool warned_ = false;
  bool handshake_warned_ = false;
};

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
  ReceiveLoop loop(opt, subscriber);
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
  ReceiveLoop loop(opt, subscriber);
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
  ReceiveLoop loop(opt, subscriber);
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
  const std::string security = "CURVE security (docs/security.md)";
  cmd->add_option("--curve-key", opt->curve_key,
                  "This side's key pair (stylecast keygen). Alone: act as the CURVE server a publisher such as "
                  "stylecast-sim expects (give it the node's key)")
      ->type_name("FILE.key")
      ->check(CLI::ExistingFile)
      ->group(security);
  cmd->add_option("--curve-server-key", opt->curve_server_key,
                  "The publisher's public key (a CURVE node's NAME.pub): connect as its client, with --curve-key "
                  "or a fresh key pair")
      ->type_name("FILE.pub")
      ->check(CLI::ExistingFile)
      ->group(security);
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
