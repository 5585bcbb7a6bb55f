// Subscribing from the command line, shared by `stylecast topic` and `stylecast bag`.
#include "subscription.hpp"

#include <netdb.h>

#include <algorithm>
#include <cctype>
#include <iostream>

#include "commands.hpp"
#include "stylecast/common/stop_signal.hpp"
#include "stylecast/transport/security.hpp"

namespace stylecast::tools {

namespace tr = stylecast::transport;

void fail(const std::string& command, int code, const std::string& message) {
  std::cerr << command << ": " << message << "\n";
  throw ExitRequest{code};
}

void check_endpoint(const std::string& command, const std::string& e) {
  auto starts_with = [&](const char* prefix) { return e.rfind(prefix, 0) == 0; };
  if (starts_with("inproc://"))
    fail(command, kExitBadEndpoint, "endpoint '" + e + "': inproc:// only reaches sockets inside one process; use the "
                                "tcp:// or ipc:// endpoint the publisher binds");
  if (!starts_with("tcp://") && !starts_with("ipc://"))
    fail(command, kExitBadEndpoint, "endpoint '" + e + "': expected tcp://HOST:PORT or ipc://PATH, e.g. tcp://127.0.0.1:5555");
  if (!starts_with("tcp://")) return;
  if (e.find('*') != std::string::npos)
    fail(command, kExitBadEndpoint, "endpoint '" + e + "': a wildcard is for binding; give the port the publisher bound");
  // ZeroMQ resolves and connects in the background, forever: check what it would not report.
  std::string address = e.substr(6);
  if (const std::size_t semicolon = address.rfind(';'); semicolon != std::string::npos)
    address = address.substr(semicolon + 1);  // tcp://SOURCE;HOST:PORT
  const std::size_t colon = address.rfind(':');
  const std::string port = colon == std::string::npos ? "" : address.substr(colon + 1);
  const bool numeric = !port.empty() && port.size() <= 5 && std::all_of(port.begin(), port.end(), [](unsigned char c) { return std::isdigit(c) != 0; });
  if (!numeric || std::stoi(port) < 1 || std::stoi(port) > 65535)
    fail(command, kExitBadEndpoint, "endpoint '" + e + "': expected a port 1-65535 after the host, e.g. tcp://127.0.0.1:5555");
  std::string host = address.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int error = getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (found != nullptr) freeaddrinfo(found);
  if (error != 0)
    fail(command, kExitBadEndpoint, "endpoint '" + e + "': cannot resolve host '" + host + "': " + gai_strerror(error));
}

bool is_topic_kind(const std::string& kind) {
  return std::any_of(std::begin(tr::kAllTopicKinds), std::end(tr::kAllTopicKinds),
                     [&](tr::TopicKind k) { return tr::topic_prefix(k) == kind + "/"; });
}

TopicFilter parse_filter(const std::string& command, const std::string& text) {
  const std::string kinds = "pose, skeleton, style, prediction, status";
  const bool star = !text.empty() && text.back() == '*';
  const std::string stem = star ? text.substr(0, text.size() - 1) : text;
  if (star || stem.empty() || stem.back() == '/') {
    const std::size_t slash = stem.find('/');
    if (slash != std::string::npos) {
      const std::string kind = stem.substr(0, slash);
      if (!is_topic_kind(kind)) fail(command, kExitBadArguments, "topic '" + text + "': unknown kind '" + kind + "' (" + kinds + ")");
      if (stem.find('/', slash + 1) != std::string::npos)
        fail(command, kExitBadArguments, "topic '" + text + "': names cannot contain '/'");
    }
    return {stem, true};
  }
  if (!tr::parse_topic(text)) {
    const std::size_t slash = text.find('/');
    const std::string kind = text.substr(0, slash);
    if (slash == std::string::npos || !is_topic_kind(kind))
      fail(command, kExitBadArguments,
           "topic '" + text + "': give KIND/NAME (pose/S1), a prefix ending in '/' (pose/) or in '*' (pose/S1*); kinds: " +
               kinds);
    fail(command, kExitBadArguments,
         "topic '" + text + "': invalid name '" + text.substr(slash + 1) + "' (1-64 characters of [A-Za-z0-9_.-])");
  }
  return {text, false};
}

std::string filters_text(const std::vector<std::string>& topics) {
  if (topics.empty()) return "all topics";
  std::string out;
  for (const std::string& t : topics) out += (out.empty() ? "" : " ") + t;
  return out;
}

// CURVE roles: with --curve-server-key this side is a client of the publisher (a node's PUB);
// its own key is --curve-key or, without one, a fresh key pair (enough for a node that admits
// any subscriber). With --curve-key alone it is a server, as the node is towards publishers: a
// CURVE publisher such as stylecast-sim only talks to the holder of the key it was given, and
// whoever holds that key may listen; any client is admitted.
namespace {

tr::SocketOptions socket_options(const Subscription& opt, tr::Context& context,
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

}  // namespace

Connection open_subscriber(const Subscription& opt) {
  for (const std::string& e : opt.endpoints) check_endpoint(opt.command, e);
  const std::vector<TopicFilter> filters = parse_filters(opt.command, opt.topics);
  try {
    tr::Context context;
    std::unique_ptr<tr::ZapAuthenticator> authenticator;
    const tr::SocketOptions options = socket_options(opt, context, authenticator);
    tr::Subscriber subscriber(context, options);
    for (const std::string& e : opt.endpoints) subscriber.connect(e);
    for (const TopicFilter& f : filters) {
      if (f.prefix)
        subscriber.subscribe_prefix(f.text);
      else
        subscriber.subscribe(f.text);
    }
    return Connection{std::move(authenticator), std::move(subscriber)};
  } catch (const tr::TransportError& e) {
    fail(opt.command, kExitBadEndpoint, "cannot connect to " + endpoints_text(opt.endpoints) + ": " + e.what());
  }
}
std::vector<TopicFilter> parse_filters(const std::string& command, const std::vector<std::string>& topics) {
  std::vector<TopicFilter> filters;
  for (const std::string& t : topics) filters.push_back(parse_filter(command, t));
  if (filters.empty()) filters.push_back({"", true});
  return filters;
}

bool matches(const std::vector<TopicFilter>& filters, std::string_view topic) {
  return std::any_of(filters.begin(), filters.end(), [&](const TopicFilter& f) {
    return f.prefix ? topic.substr(0, f.text.size()) == f.text : topic == f.text;
  });
}

std::string endpoints_text(const std::vector<std::string>& endpoints) {
  std::string out;
  for (const std::string& e : endpoints) out += (out.empty() ? "" : ", ") + e;
  return out;
}

ReceiveLoop::ReceiveLoop(Subscription subscription, tr::Subscriber& subscriber, double duration_s, bool quiet)
    : sub_(std::move(subscription)), subscriber_(subscriber), quiet_(quiet) {
  install_stop_handlers();
  start_ = Clock::now();
  deadline_ = duration_s > 0 ? start_ + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(duration_s))
                             : Clock::time_point::max();
}

std::optional<Received> ReceiveLoop::next(Clock::time_point until) {
  const Clock::time_point now = Clock::now();
  warn_if_silent(now);
  const Clock::time_point limit = std::min({until, deadline_, now + kPollInterval});
  const auto timeout = std::chrono::ceil<std::chrono::milliseconds>(std::max(limit - now, Clock::duration::zero()));
  std::optional<tr::Multipart> frames;
  try {
    frames = subscriber_.receive_raw(timeout);
  } catch (const tr::TransportError& e) {
    fail(sub_.command, kExitBadEndpoint, "receive from " + endpoints_text(sub_.endpoints) + ": " + e.what());
  }
  warn_if_handshake_failed();
  if (!frames) return std::nullopt;
  ++received_;
  auto decoded = tr::decode(*frames);
  return Received{Clock::now(), std::chrono::system_clock::now(), std::move(*frames), std::move(decoded)};
}

bool ReceiveLoop::done() const { return interrupted() || Clock::now() >= deadline_; }
bool ReceiveLoop::interrupted() const { return stop_requested().load(); }

void ReceiveLoop::warn_if_handshake_failed() {
  if (handshake_warned_ || quiet_ || subscriber_.handshake_failure_count() == 0) return;
  handshake_warned_ = true;
  const auto failure = subscriber_.last_handshake_failure();
  std::cerr << sub_.command << ": handshake with " << failure->endpoint << " failed: " << failure->reason
            << "; retrying (see docs/security.md)\n";
}

void ReceiveLoop::warn_if_silent(Clock::time_point now) {
  if (received_ > 0 || warned_ || quiet_ || now - start_ < kSilenceHint) return;
  warned_ = true;
  std::cerr << sub_.command << ": nothing received from " << endpoints_text(sub_.endpoints) << " ("
            << filters_text(sub_.topics) << ") in " << kSilenceHint.count()
            << " s; still listening. Is a publisher bound there? (ZeroMQ cannot tell a silent publisher from none.)\n";
}

void add_curve_client_options(CLI::App* cmd, std::string& curve_key, std::string& curve_server_key) {
  const std::string security = "CURVE security (docs/security.md)";
  cmd->add_option("--curve-key", curve_key,
                  "This side's key pair (stylecast keygen). Alone: act as the CURVE server a publisher such as "
                  "stylecast-sim expects (give it the node's key)")
      ->type_name("FILE.key")
      ->check(CLI::ExistingFile)
      ->group(security);
  cmd->add_option("--curve-server-key", curve_server_key,
                  "The publisher's public key (a CURVE node's NAME.pub): connect as its client, with --curve-key "
                  "or a fresh key pair")
      ->type_name("FILE.pub")
      ->check(CLI::ExistingFile)
      ->group(security);
}

}  // namespace stylecast::tools
