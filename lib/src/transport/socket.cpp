#include "stylecast/transport/socket.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <zmq.hpp>

#include "context_state.hpp"
#include "internal.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/time.hpp"

namespace stylecast::transport {

namespace {

[[noreturn]] void rethrow(const zmq::error_t& error, const std::string& what) {
  throw TransportError(what + ": " + error.what(), error.num());
}

void check_endpoint(std::string_view endpoint, const char* operation) {
  for (const std::string_view scheme : {"tcp://", "ipc://", "inproc://"})
    if (endpoint.size() > scheme.size() && endpoint.substr(0, scheme.size()) == scheme) return;
  throw TransportError(std::string(operation) + " '" + std::string(endpoint) +
                           "': expected tcp://host:port, ipc://path or inproc://name",
                       EINVAL);
}

// ZMQ_ZAP_ENFORCE_DOMAIN (a draft option in libzmq 4.3, compiled into Debian's build): without
// it, a CURVE server whose context has no ZAP handler accepts every client.
constexpr int kZapEnforceDomain = 93;

void check_key(const std::string& key, const char* what) {
  if (!is_z85_key(key))
    throw std::invalid_argument(std::string("CurveOptions::") + what + ": expected a 40-character Z85 CURVE key, got " +
                                std::to_string(key.size()) + " characters");
  if (is_all_zero_key(key))
    throw std::invalid_argument(std::string("CurveOptions::") + what +
                                ": an all-zero key (a low-order point: anyone can complete a handshake with it)");
}

void apply_curve(zmq::socket_t& socket, const CurveOptions& curve) {
  if (curve.role == CurveOptions::Role::kOff) return;
  if (!curve_available())
    throw TransportError("CURVE security requested, but this libzmq was built without CURVE", ENOTSUP);
  check_key(curve.secret_key, "secret_key");
  if (!curve.public_key.empty()) check_key(curve.public_key, "public_key");
  if (curve.role == CurveOptions::Role::kServer) {
    if (curve.zap_domain.empty()) throw std::invalid_argument("CurveOptions::zap_domain: a CURVE server needs a ZAP domain");
    socket.set(zmq::sockopt::curve_server, true);
    socket.set(zmq::sockopt::curve_secretkey, curve.secret_key);
    if (!curve.public_key.empty()) socket.set(zmq::sockopt::curve_publickey, curve.public_key);
    socket.set(zmq::sockopt::zap_domain, curve.zap_domain);
    const int enforce = 1;
    // Fail closed where the option exists; elsewhere the authenticator must simply run first.
    (void)zmq_setsockopt(socket.handle(), kZapEnforceDomain, &enforce, sizeof enforce);
  } else {
    check_key(curve.server_key, "server_key");
    socket.set(zmq::sockopt::curve_serverkey, curve.server_key);
    socket.set(zmq::sockopt::curve_publickey,
               curve.public_key.empty() ? curve_public_key(curve.secret_key) : curve.public_key);
    socket.set(zmq::sockopt::curve_secretkey, curve.secret_key);
  }
}

zmq::socket_t make_socket(detail::ContextState& state, zmq::socket_type type, const SocketOptions& options) {
  if (options.max_message_bytes == 0) throw std::invalid_argument("SocketOptions::max_message_bytes must be > 0");
  try {
    zmq::socket_t socket(state.context, type);
    // Linger 0: closing never waits for a peer that may be gone.
    socket.set(zmq::sockopt::linger, 0);
    socket.set(zmq::sockopt::sndhwm, options.send_high_water_mark);
    socket.set(zmq::sockopt::rcvhwm, options.receive_high_water_mark);
    const auto max_bytes = static_cast<std::int64_t>(
        std::min<std::size_t>(options.max_message_bytes, static_cast<std::size_t>(std::numeric_limits<std::int64_t>::max())));
    socket.set(zmq::sockopt::maxmsgsize, max_bytes);
    apply_curve(socket, options.curve);
    return socket;
  } catch (const zmq::error_t& e) {
    rethrow(e, "creating a ZeroMQ socket");
  }
}

std::string bind_socket(zmq::socket_t& socket, std::string_view endpoint) {
  check_endpoint(endpoint, "bind");
  try {
    socket.bind(std::string(endpoint));
    return socket.get(zmq::sockopt::last_endpoint);
  } catch (const zmq::error_t& e) {
    rethrow(e, "bind " + std::string(endpoint));
  }
}

void connect_socket(zmq::socket_t& socket, std::string_view endpoint) {
  check_endpoint(endpoint, "connect");
  try {
    socket.connect(std::string(endpoint));
  } catch (const zmq::error_t& e) {
    rethrow(e, "connect " + std::string(endpoint));
  }
}

// True unless the endpoint is tcp:// with a host name: libzmq reports events for it under
// the resolved address instead of the text given to connect().
bool is_numeric_endpoint(std::string_view endpoint) {
  constexpr std::string_view kTcp = "tcp://";
  if (endpoint.substr(0, kTcp.size()) != kTcp) return true;
  std::string_view host = endpoint.substr(kTcp.size());
  if (const auto source = host.rfind(';'); source != std::string_view::npos) host = host.substr(source + 1);
  if (const auto colon = host.rfind(':'); colon != std::string_view::npos) host = host.substr(0, colon);
  if (host.size() >= 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  const std::string text(host);
  unsigned char buffer[sizeof(in6_addr)];
  return inet_pton(AF_INET, text.c_str(), buffer) == 1 || inet_pton(AF_INET6, text.c_str(), buffer) == 1;
}

// The events of one socket, read from an inproc PAIR (zmq_socket_monitor). libzmq blocks its
// I/O thread when a monitor's queue is full (about 2000 events), so only the events a socket
// needs are enabled and its owner drains them on every receive or send.
class SocketMonitor {
 public:
  struct Event {
    int id = 0;
    std::uint32_t value = 0;
    std::string address;  // the peer, as libzmq reports it (numeric for tcp://)
  };

  SocketMonitor(detail::ContextState& state, zmq::socket_t& socket, int events, const char* what)
      : socket_(socket.handle()) {
    static std::atomic<std::uint64_t> counter{0};
    const std::string address = std::string("inproc://stylecast.") + what + "-monitor." + std::to_string(counter++);
    try {
      if (zmq_socket_monitor(socket_, address.c_str(), events) != 0) throw zmq::error_t();
      pair_ = zmq::socket_t(state.context, zmq::socket_type::pair);
      pair_.set(zmq::sockopt::linger, 0);
      pair_.connect(address);
    } catch (const zmq::error_t& e) {
      rethrow(e, std::string("monitoring a ") + what + " socket");
    }
  }
  // Stops the events before their PAIR closes (the owner's socket is still open here).
  ~SocketMonitor() {
    if (socket_) zmq_socket_monitor(socket_, nullptr, 0);
  }
  SocketMonitor(const SocketMonitor&) = delete;
  SocketMonitor& operator=(const SocketMonitor&) = delete;

  /// The next pending event, without waiting. Throws zmq::error_t.
  std::optional<Event> next() {
    zmq::message_t event, address;
    while (pair_.recv(event, zmq::recv_flags::dontwait)) {
      if (!event.more() || !pair_.recv(address, zmq::recv_flags::none)) continue;
      Event e;
      if (event.size() >= sizeof(std::uint16_t)) {
        std::uint16_t id = 0;
        std::memcpy(&id, event.data(), sizeof id);
        e.id = id;
      }
      if (event.size() >= sizeof(std::uint16_t) + sizeof e.value)
        std::memcpy(&e.value, static_cast<const char*>(event.data()) + sizeof(std::uint16_t), sizeof e.value);
      e.address = address.to_string();
      return e;
    }
    return std::nullopt;
  }

  zmq::socket_t& pair() { return pair_; }

 private:
  void* socket_ = nullptr;
  zmq::socket_t pair_;
};

constexpr int kHandshakeFailedEvents =
    ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL | ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL | ZMQ_EVENT_HANDSHAKE_FAILED_AUTH;

bool is_handshake_failure(int event) { return (event & kHandshakeFailedEvents) != 0; }

// What a failed handshake event means for a socket of this CURVE role, in one line.
std::string handshake_reason(CurveOptions::Role role, int event, std::uint32_t value) {
  const bool server = role == CurveOptions::Role::kServer;
  const bool client = role == CurveOptions::Role::kClient;
  if (event == ZMQ_EVENT_HANDSHAKE_FAILED_AUTH) {
    const std::string status = "status " + std::to_string(value);
    if (server) return "authentication refused the peer's key (" + status + "): it is not in the allow-list";
    if (client) return "the server refused this side's key (" + status + "): it is not in the server's allow-list";
    return "authentication failed (" + status + ")";
  }
  if (event == ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL) {
    if (value == ZMQ_PROTOCOL_ERROR_ZMTP_MECHANISM_MISMATCH)
      return std::string("security mismatch: ") + (role == CurveOptions::Role::kOff
                                                       ? "the peer uses CURVE and this side does not"
                                                       : "the peer does not use CURVE, or has the same CURVE role");
    if (value == ZMQ_PROTOCOL_ERROR_ZMTP_CRYPTOGRAPHIC)
      return server ? "CURVE cryptographic error: the client's keys do not match (a forged or all-zero key?)"
                    : "CURVE cryptographic error: the client does not have this server's public key";
    return internal::printf_string("protocol error 0x%08x during the handshake (not a ZMTP peer, or a broken one)",
                                   static_cast<unsigned>(value));
  }
  if (client) return "the peer closed the connection during the handshake: wrong server key, or not a CURVE server";
  if (server) return "the peer closed the connection during the handshake: it may not use CURVE";
  return "the peer closed the connection during the handshake: it may require CURVE, which this side does not use";
}

}  // namespace

Context::Context() {
  try {
    state_ = std::make_shared<detail::ContextState>();
  } catch (const zmq::error_t& e) {
    rethrow(e, "creating a ZeroMQ context");
  }
}

// ---------------------------------------------------------------------------------------
// Publisher

struct Publisher::Impl {
  Impl(std::shared_ptr<detail::ContextState> state, std::string id, const SocketOptions& socket_options)
      : context(std::move(state)),
        socket(make_socket(*context, zmq::socket_type::pub, socket_options)),
        monitor(*context, socket, kHandshakeFailedEvents, "publisher"),
        publisher_id(std::move(id)),
        options(socket_options) {}

  // Subscribers that failed their handshake (a NULL or PLAIN client of a CURVE publisher,
  // bytes that are not ZMTP): libzmq drops them without a word.
  void read_events() {
    try {
      while (auto e = monitor.next()) {
        if (!is_handshake_failure(e->id)) continue;
        ++handshake_failures;
        last_failure = HandshakeFailure{e->address, handshake_reason(options.curve.role, e->id, e->value)};
      }
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) rethrow(e, "reading a publisher's socket events");
    }
  }

  // Declared in this order so they are destroyed in reverse: the monitor before the socket it
  // watches, the socket before its context.
  std::shared_ptr<detail::ContextState> context;
  zmq::socket_t socket;
  SocketMonitor monitor;
  std::string publisher_id;
  SocketOptions options;
  std::map<std::string, std::uint64_t, std::less<>> sequences;
  std::uint64_t handshake_failures = 0;
  std::optional<HandshakeFailure> last_failure;
};

Publisher::Publisher(Context& context, std::string publisher_id, SocketOptions options) {
  if (!is_valid_name(publisher_id))
    throw std::invalid_argument("publisher id '" + publisher_id + "': use 1-64 characters of [A-Za-z0-9_.-]");
  impl_ = std::make_unique<Impl>(context.state_, std::move(publisher_id), options);
}

std::uint64_t Publisher::handshake_failure_count() {
  impl_->read_events();
  return impl_->handshake_failures;
}

std::optional<HandshakeFailure> Publisher::last_handshake_failure() {
  impl_->read_events();
  return impl_->last_failure;
}

Publisher::~Publisher() = default;
Publisher::Publisher(Publisher&&) noexcept = default;
Publisher& Publisher::operator=(Publisher&&) noexcept = default;

std::string Publisher::bind(std::string_view endpoint) { return bind_socket(impl_->socket, endpoint); }
void Publisher::connect(std::string_view endpoint) { connect_socket(impl_->socket, endpoint); }
const std::string& Publisher::publisher_id() const { return impl_->publisher_id; }

void Publisher::stamp(std::string_view topic, msgs::Header& header) {
  auto it = impl_->sequences.find(topic);
  if (it == impl_->sequences.end()) it = impl_->sequences.emplace(std::string(topic), 0).first;
  header.set_publisher_id(impl_->publisher_id);
  header.set_sequence(++it->second);
  *header.mutable_publish_time() = now_timestamp();
}

void Publisher::forget(std::string_view topic) {
  auto it = impl_->sequences.find(topic);
  if (it != impl_->sequences.end()) impl_->sequences.erase(it);
}

std::size_t Publisher::topics_stamped() const { return impl_->sequences.size(); }

void Publisher::publish(std::string_view topic, const google::protobuf::Message& message) {
  const std::optional<Topic> parsed = parse_topic(topic);
  if (!parsed)
    throw std::invalid_argument("publish: invalid topic '" + std::string(topic) +
                                "' (expected <pose|skeleton|style|prediction|status>/<name>)");
  const std::string& type_name = message.GetDescriptor()->full_name();
  if (type_name != message_type_for(parsed->kind))
    throw std::invalid_argument("publish: topic " + std::string(topic) + " carries " +
                                std::string(message_type_for(parsed->kind)) + ", not " + type_name);
  Multipart frames = encode(topic, message);
  if (frames[2].size() > impl_->options.max_message_bytes)
    throw std::length_error("publish " + std::string(topic) + ": payload of " + std::to_string(frames[2].size()) +
                            " bytes exceeds max_message_bytes " + std::to_string(impl_->options.max_message_bytes));
  publish_raw(frames);
}

void Publisher::set_linger(std::chrono::milliseconds linger) {
  try {
    impl_->socket.set(zmq::sockopt::linger, static_cast<int>(linger.count()));
  } catch (const zmq::error_t& e) {
    rethrow(e, "set linger");
  }
}

void Publisher::publish_raw(const Multipart& frames) {
  if (frames.empty()) throw std::invalid_argument("publish_raw: a message has at least one frame");
  impl_->read_events();  // keeps the monitor's queue short
  try {
    for (std::size_t i = 0; i < frames.size(); ++i) {
      // dontwait: a PUB never blocks anyway (it drops at the HWM); this makes sure of it.
      const zmq::send_flags flags =
          i + 1 < frames.size() ? (zmq::send_flags::sndmore | zmq::send_flags::dontwait) : zmq::send_flags::dontwait;
      (void)impl_->socket.send(zmq::buffer(frames[i]), flags);
    }
  } catch (const zmq::error_t& e) {
    rethrow(e, "publish " + (frames[0].size() <= 80 ? frames[0] : frames[0].substr(0, 80)));
  }
}

// ---------------------------------------------------------------------------------------
// Subscriber

struct Subscriber::Impl {
  using Clock = std::chrono::steady_clock;
  std::shared_ptr<detail::ContextState> context;
  zmq::socket_t socket;
  // The DISCONNECTED and handshake events of `socket` (restore_dropped_connections), drained
  // on every receive. Declared after the socket: destroyed before it.
  SocketMonitor monitor;
  SocketOptions options;
  std::set<std::string, std::less<>> exact_topics;
  std::vector<std::string> prefixes;
  std::vector<std::string> connected;  // endpoints as given to connect()
  std::uint64_t restored = 0;
  // Endpoints whose handshake failed, disconnected until `due` (see on_handshake_failed).
  struct Retry {
    Clock::time_point due{};
    std::chrono::milliseconds backoff{0};
    bool pending = false;
  };
  std::map<std::string, Retry, std::less<>> retries;  // by endpoint as given to connect()
  // Endpoints whose connection dropped, restored at the time unless libzmq reconnects them.
  std::map<std::string, Clock::time_point, std::less<>> dropped;
  static constexpr std::chrono::milliseconds kRestoreGrace{250};
  std::uint64_t handshake_failures = 0;
  std::optional<HandshakeFailure> last_failure;

  Impl(std::shared_ptr<detail::ContextState> state, const SocketOptions& socket_options)
      : context(std::move(state)),
        socket(make_socket(*context, zmq::socket_type::sub, socket_options)),
        monitor(*context, socket,
                ZMQ_EVENT_DISCONNECTED | ZMQ_EVENT_CONNECT_RETRIED | ZMQ_EVENT_HANDSHAKE_SUCCEEDED |
                    kHandshakeFailedEvents,
                "subscriber"),
        options(socket_options) {}

  bool wanted(std::string_view topic) const {
    if (exact_topics.count(topic) > 0) return true;
    return std::any_of(prefixes.begin(), prefixes.end(),
                       [&](const std::string& prefix) { return topic.substr(0, prefix.size()) == prefix; });
  }

  // The connect()ed endpoints an event of `address` may belong to. The event names the
  // numeric address: an endpoint given by host name cannot match it, so an unmatched event
  // stands for those. Events of connections accepted by bind() match nothing and touch only
  // host-name endpoints.
  std::vector<std::string> endpoints_of(const std::string& address) const {
    const bool known = std::find(connected.begin(), connected.end(), address) != connected.end();
    std::vector<std::string> out;
    for (const std::string& endpoint : connected)
      if (known ? endpoint == address : !is_numeric_endpoint(endpoint)) out.push_back(endpoint);
    return out;
  }

  void reconnect(const std::string& endpoint) {
    try {
      socket.disconnect(endpoint);
    } catch (const zmq::error_t&) {
      // ENOENT: libzmq already dropped it (the protocol-error case).
    }
    socket.connect(endpoint);
    ++restored;
  }

  // A handshake that failed (a refused key, a wrong server key, CURVE on one side only) fails
  // again: libzmq retries at once, or after a client's key was refused never at all. So the
  // endpoint is disconnected now and connected again after a back-off, doubling per failure.
  void on_handshake_failed(int event, std::uint32_t value, const std::string& address, Clock::time_point now) {
    ++handshake_failures;
    last_failure = HandshakeFailure{address, handshake_reason(options.curve.role, event, value)};
    for (const std::string& endpoint : endpoints_of(address)) {
      dropped.erase(endpoint);  // the back-off decides when it connects again
      Retry& retry = retries[endpoint];
      if (retry.pending) continue;
      try {
        socket.disconnect(endpoint);
      } catch (const zmq::error_t&) {
        // ENOENT: libzmq dropped it already.
      }
      retry.backoff = retry.backoff.count() == 0 ? kHandshakeRetryFirst : std::min(2 * retry.backoff, kHandshakeRetryMax);
      retry.due = now + retry.backoff;
      retry.pending = true;
    }
  }

  Clock::time_point next_retry_due() const {
    Clock::time_point due = Clock::time_point::max();
    for (const auto& [endpoint, at] : dropped) due = std::min(due, at);
    for (const auto& [endpoint, retry] : retries)
      if (retry.pending) due = std::min(due, retry.due);
    return due;
  }

  // A peer that violates the protocol, e.g. sends a frame over ZMQ_MAXMSGSIZE, is a
  // "protocol error" for libzmq, which then closes the connection and, unlike after a
  // network error, never reconnects: one bad message would cut a node off its publisher
  // for good. So a DISCONNECTED endpoint that libzmq does not schedule for a reconnect
  // (CONNECT_RETRIED) within kRestoreGrace is disconnected (if libzmq still has it) and
  // connected anew; the subscriptions are re-sent by ZeroMQ itself. Endpoints whose
  // handshake failed wait for their back-off instead.
  void restore_dropped_connections() {
    try {
      const Clock::time_point now = Clock::now();
      while (const std::optional<SocketMonitor::Event> event = monitor.next()) {
        const std::string& peer = event->address;
        switch (event->id) {
          case ZMQ_EVENT_HANDSHAKE_SUCCEEDED:
            for (const std::string& endpoint : endpoints_of(peer)) {
              auto it = retries.find(endpoint);
              if (it != retries.end() && !it->second.pending) retries.erase(it);
            }
            break;
          case ZMQ_EVENT_HANDSHAKE_FAILED_NO_DETAIL:
          case ZMQ_EVENT_HANDSHAKE_FAILED_PROTOCOL:
          case ZMQ_EVENT_HANDSHAKE_FAILED_AUTH:
            on_handshake_failed(event->id, event->value, peer, now);
            break;
          case ZMQ_EVENT_DISCONNECTED:
            // Not restored at once: what the peer sent before it went is still queued here
            // and would go with the connection. libzmq says right after whether it will
            // reconnect by itself (CONNECT_RETRIED: the peer closed, the network failed);
            // after a protocol error it never does, and the grace period ends in a restore.
            for (const std::string& endpoint : endpoints_of(peer)) {
              auto it = retries.find(endpoint);
              if (it == retries.end() || !it->second.pending) dropped.emplace(endpoint, now + kRestoreGrace);
            }
            break;
          case ZMQ_EVENT_CONNECT_RETRIED:
            for (const std::string& endpoint : endpoints_of(peer)) dropped.erase(endpoint);
            break;
          default:
            break;
        }
      }
      for (auto it = dropped.begin(); it != dropped.end();) {
        if (it->second > now) {
          ++it;
          continue;
        }
        reconnect(it->first);
        it = dropped.erase(it);
      }
      for (auto& [endpoint, retry] : retries) {
        if (!retry.pending || retry.due > now) continue;
        retry.pending = false;  // the back-off stays until a handshake succeeds
        socket.connect(endpoint);
        ++restored;
      }
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) rethrow(e, "restoring a dropped connection");
    }
  }

  // One message if one is queued, without waiting. The frames after the first are read
  // whatever their number, so the socket stays aligned on message boundaries.
  std::optional<Multipart> read_queued() {
    zmq::message_t part;
    try {
      if (!socket.recv(part, zmq::recv_flags::dontwait)) return std::nullopt;
    } catch (const zmq::error_t& e) {
      if (e.num() == EINTR) return std::nullopt;
      rethrow(e, "receive");
    }
    Multipart frames;
    frames.emplace_back(part.data<char>(), part.size());
    while (part.more()) {
      try {
        // The rest of a multipart message arrives with its first frame: this never waits.
        if (!socket.recv(part, zmq::recv_flags::none)) break;
      } catch (const zmq::error_t& e) {
        if (e.num() == EINTR) continue;
        rethrow(e, "receive");
      }
      if (frames.size() < kMaxKeptFrames) frames.emplace_back(part.data<char>(), part.size());
    }
    return frames;
  }
};

Subscriber::Subscriber(Context& context, SocketOptions options)
    : impl_(std::make_unique<Impl>(context.state_, options)) {}

Subscriber::~Subscriber() = default;
Subscriber::Subscriber(Subscriber&&) noexcept = default;
Subscriber& Subscriber::operator=(Subscriber&&) noexcept = default;

void Subscriber::connect(std::string_view endpoint) {
  connect_socket(impl_->socket, endpoint);
  impl_->connected.emplace_back(endpoint);
}

std::uint64_t Subscriber::restored_connection_count() const { return impl_->restored; }
std::uint64_t Subscriber::handshake_failure_count() const { return impl_->handshake_failures; }
std::optional<Subscriber::HandshakeFailure> Subscriber::last_handshake_failure() const { return impl_->last_failure; }
std::string Subscriber::bind(std::string_view endpoint) { return bind_socket(impl_->socket, endpoint); }

void Subscriber::subscribe(std::string_view topic) {
  try {
    impl_->socket.set(zmq::sockopt::subscribe, topic);
  } catch (const zmq::error_t& e) {
    rethrow(e, "subscribe " + std::string(topic));
  }
  impl_->exact_topics.emplace(topic);
}

void Subscriber::subscribe_prefix(std::string_view prefix) {
  try {
    impl_->socket.set(zmq::sockopt::subscribe, prefix);
  } catch (const zmq::error_t& e) {
    rethrow(e, "subscribe " + std::string(prefix));
  }
  impl_->prefixes.emplace_back(prefix);
}

std::optional<Multipart> Subscriber::receive_raw(std::chrono::milliseconds timeout) {
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + std::max(timeout, std::chrono::milliseconds(0));
  for (;;) {
    // The message first, then the connections: zmq_poll below may already have taken the
    // first frame of a message off its connection (ZMQ_EVENTS looks ahead), and libzmq 4.3
    // aborts the process ("!_more", src/fq.cpp) if that connection is disconnected before
    // the rest is read. After a whole message, or none, there is no such partial read.
    std::optional<Multipart> frames = impl_->read_queued();
    impl_->restore_dropped_connections();
    if (frames) {
      // ZeroMQ filters by prefix only; drop what an exact subscription does not want. Past
      // the deadline the caller gets control back even while such messages keep coming (a
      // flood of them must not keep a node from computing its windows).
      if (impl_->wanted(frames->front())) return frames;
      if (Clock::now() >= deadline) return std::nullopt;
      continue;
    }
    const Clock::time_point now = Clock::now();
    const auto remaining = deadline - now;
    if (remaining <= Clock::duration::zero()) return std::nullopt;
    // Wake up for a reconnection after a handshake back-off too.
    const auto wait = std::min<Clock::duration>(remaining, std::max(impl_->next_retry_due() - now, Clock::duration::zero()));
    zmq_pollitem_t items[] = {{impl_->socket.handle(), 0, ZMQ_POLLIN, 0}, {impl_->monitor.pair().handle(), 0, ZMQ_POLLIN, 0}};
    try {
      // Round up so a sub-millisecond remainder still waits instead of spinning.
      zmq::poll(items, 2, std::chrono::ceil<std::chrono::milliseconds>(wait));
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) rethrow(e, "poll");
    }
  }
}

std::optional<Result<Envelope, DecodeFailure>> Subscriber::receive(std::chrono::milliseconds timeout) {
  std::optional<Multipart> frames = receive_raw(timeout);
  if (!frames) return std::nullopt;
  DecodeOptions options;
  options.max_payload_bytes = impl_->options.max_message_bytes;
  return decode(*frames, options);
}

// ---------------------------------------------------------------------------------------
// Proxy

struct Proxy::Impl {
  std::shared_ptr<detail::ContextState> context;  // outlives the sockets
  zmq::socket_t frontend, backend, capture, control_in, control_out;
  std::vector<std::string> subscriber_endpoints, publisher_endpoints;
  std::string capture_endpoint;
  std::thread thread;
};

Proxy::Proxy(Context& context, ProxyOptions options) : impl_(std::make_unique<Impl>()) {
  if (options.bind_subscribers.empty()) throw std::invalid_argument("proxy: no endpoint to bind for subscribers");
  Impl& p = *impl_;
  p.context = context.state_;
  p.frontend = make_socket(*p.context, zmq::socket_type::xsub, options.socket);
  p.backend = make_socket(*p.context, zmq::socket_type::xpub, options.socket);
  for (const auto& e : options.bind_subscribers) p.subscriber_endpoints.push_back(bind_socket(p.backend, e));
  for (const auto& e : options.bind_publishers) p.publisher_endpoints.push_back(bind_socket(p.frontend, e));
  for (const auto& e : options.connect_publishers) connect_socket(p.frontend, e);
  if (!options.capture.empty()) {
    p.capture = make_socket(*p.context, zmq::socket_type::pub, options.socket);
    p.capture_endpoint = bind_socket(p.capture, options.capture);
  }
  // zmq_proxy_steerable stops on "TERMINATE" from its control socket: a PAIR over inproc.
  static std::atomic<std::uint64_t> counter{0};
  const std::string control = "inproc://stylecast.proxy-control." + std::to_string(counter++);
  try {
    p.control_in = zmq::socket_t(p.context->context, zmq::socket_type::pair);
    p.control_in.bind(control);
    p.control_out = zmq::socket_t(p.context->context, zmq::socket_type::pair);
    p.control_out.set(zmq::sockopt::linger, 0);
    p.control_out.connect(control);
  } catch (const zmq::error_t& e) {
    rethrow(e, "proxy control " + control);
  }
  // The sockets move to the proxy's thread here (a thread start is a full memory barrier) and
  // are used by it alone until it ends.
  p.thread = std::thread([&p] {
    // No --capture: the socket was never made and its handle is null, which zmq_proxy takes as none.
    (void)zmq_proxy_steerable(p.frontend.handle(), p.backend.handle(), p.capture.handle(), p.control_in.handle());
  });
}

Proxy::~Proxy() { stop(); }

void Proxy::stop() {
  if (!impl_ || !impl_->thread.joinable()) return;
  try {
    (void)impl_->control_out.send(zmq::str_buffer("TERMINATE"), zmq::send_flags::none);
  } catch (const zmq::error_t&) {
    // The context is ending: zmq_proxy_steerable returns on its own (ETERM).
  }
  impl_->thread.join();
}

const std::vector<std::string>& Proxy::subscriber_endpoints() const { return impl_->subscriber_endpoints; }
const std::vector<std::string>& Proxy::publisher_endpoints() const { return impl_->publisher_endpoints; }
const std::string& Proxy::capture_endpoint() const { return impl_->capture_endpoint; }

}  // namespace stylecast::transport
