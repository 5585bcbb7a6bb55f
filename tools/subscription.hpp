#pragma once
// Subscribing from the command line, shared by `stylecast topic` and `stylecast bag`: endpoint
// checks that ZeroMQ would not report (it connects in the background, forever), topic
// filters, CURVE roles, and one-line failures with the tools' exit codes.
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <CLI/CLI.hpp>

#include "stylecast/common/result.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/socket.hpp"

namespace stylecast::tools {

// Exit codes of the commands that subscribe (stated in their --help).
constexpr int kExitBadEndpoint = 1;   // malformed endpoint or a transport failure
constexpr int kExitBadArguments = 2;  // a topic filter that can match nothing

/// Prints "COMMAND: MESSAGE" on stderr and exits with `code` (ExitRequest).
[[noreturn]] void fail(const std::string& command, int code, const std::string& message);

/// What to subscribe to. `command` names the tool in messages ("stylecast bag record").
struct Subscription {
  std::string command;
  std::vector<std::string> endpoints;
  std::vector<std::string> topics;  ///< filters (TopicFilter); empty: every topic
  std::string curve_key;            ///< this side's NAME.key
  std::string curve_server_key;     ///< the publisher's (node's) NAME.pub: this side is the client
};

/// A publisher endpoint as it binds: tcp://HOST:PORT (host resolvable, no wildcard) or ipc://PATH.
/// Fails with kExitBadEndpoint otherwise.
void check_endpoint(const std::string& command, const std::string& endpoint);

/// A filter is a topic (pose/S1: exactly that one), a prefix ending in '/' (pose/: every
/// subject) or ending in '*' (pose/S1*: pose/S1, pose/S10, ...).
struct TopicFilter {
  std::string text;
  bool prefix;
};
/// One filter; fails with kExitBadArguments for one that can match nothing.
TopicFilter parse_filter(const std::string& command, const std::string& text);
/// All of them; none given is the filter that matches everything.
std::vector<TopicFilter> parse_filters(const std::string& command, const std::vector<std::string>& topics);
bool matches(const std::vector<TopicFilter>& filters, std::string_view topic);
/// "pose/ style/S1", or "all topics".
std::string filters_text(const std::vector<std::string>& topics);
/// "tcp://a:1, tcp://b:2".
std::string endpoints_text(const std::vector<std::string>& endpoints);

/// The subscriber and, when it is a CURVE server, the authenticator it needs (destroyed after it).
struct Connection {
  std::unique_ptr<transport::ZapAuthenticator> authenticator;
  transport::Subscriber subscriber;
};
/// Connects to every endpoint and subscribes to the filters; fails with kExitBadEndpoint or
/// kExitBadArguments and a message.
Connection open_subscriber(const Subscription& subscription);

/// --curve-key and --curve-server-key, as every subscribing command has them.
void add_curve_client_options(CLI::App* cmd, std::string& curve_key, std::string& curve_server_key);

/// One message as a subscribing tool receives it: when (both clocks), the frames, and what the
/// codec made of them.
struct Received {
  std::chrono::steady_clock::time_point steady_time;
  std::chrono::system_clock::time_point wall_time;
  transport::Multipart frames;
  Result<transport::Envelope, transport::DecodeFailure> decoded;
};

/// Nanoseconds since the Unix epoch: the time stamps of bags and of the Foxglove protocol.
inline std::uint64_t unix_ns(std::chrono::system_clock::time_point t) {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count());
}

/// The receive loop of the subscribing tools: waits in short steps so that Ctrl-C (SIGINT,
/// SIGTERM: common/stop_signal.hpp) and --duration end it promptly, and says once on stderr
/// when nothing arrives or a CURVE handshake is refused (ZeroMQ retries both in silence).
class ReceiveLoop {
 public:
  using Clock = std::chrono::steady_clock;
  /// Longest wait inside next() before the stop flag is looked at again.
  static constexpr std::chrono::milliseconds kPollInterval{100};
  /// When "nothing received yet" is said.
  static constexpr std::chrono::seconds kSilenceHint{3};

  /// duration_s 0: until Ctrl-C. Installs the stop handlers.
  ReceiveLoop(Subscription subscription, transport::Subscriber& subscriber, double duration_s, bool quiet);

  /// Waits until `until` (at most kPollInterval) for a message. nullopt when none came; done()
  /// says whether to stop.
  std::optional<Received> next(Clock::time_point until = Clock::time_point::max());

  bool done() const;
  bool interrupted() const;
  double elapsed_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
  Clock::time_point start() const { return start_; }

 private:
  void warn_if_handshake_failed();
  void warn_if_silent(Clock::time_point now);

  Subscription sub_;
  transport::Subscriber& subscriber_;
  bool quiet_;
  Clock::time_point start_, deadline_;
  std::uint64_t received_ = 0;
  bool warned_ = false;
  bool handshake_warned_ = false;
};

}  // namespace stylecast::tools
