#include "stylecast/transport/socket.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <set>
#include <vector>

#include <arpa/inet.h>
#include <zmq.hpp>

#include "stylecast/transport/time.hpp"

namespace stylecast::transport {

namespace detail {
struct ContextState {
  zmq::context_t context;
};
}  // namespace detail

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
  // Declared before the socket so it is destroyed after it: a context outlives its sockets.
  std::shared_ptr<detail::ContextState> context;
  zmq::socket_t socket;
  std::string publisher_id;
  SocketOptions options;
  std::map<std::string, std::uint64_t, std::less<>> sequences;
};

Publisher::Publisher(Context& context, std::string publisher_id, SocketOptions options) {
  if (!is_valid_name(publisher_id))
    throw std::invalid_argument("publisher id '" + publisher_id + "': use 1-64 characters of [A-Za-z0-9_.-]");
  zmq::socket_t socket = make_socket(*context.state_, zmq::socket_type::pub, options);
  impl_ = std::make_unique<Impl>(Impl{context.state_, std::move(socket), std::move(publisher_id), options, {}});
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

void Publisher::publish_raw(const Multipart& frames) {
  if (frames.empty()) throw std::invalid_argument("publish_raw: a message has at least one frame");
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
  std::shared_ptr<detail::ContextState> context;
  zmq::socket_t socket;
  // PAIR that receives the DISCONNECTED events of `socket` (see restore_dropped_connections).
  // Only that event is enabled and every receive drains it: libzmq blocks its I/O thread
  // when a monitor's queue is full (about 2000 events), which needs that many drops
  // without a single receive call in between.
  zmq::socket_t monitor;
  SocketOptions options;
  std::set<std::string, std::less<>> exact_topics;
  std::vector<std::string> prefixes;
  std::vector<std::string> connected;  // endpoints as given to connect()
  std::uint64_t restored = 0;

  Impl(std::shared_ptr<detail::ContextState> state, const SocketOptions& socket_options)
      : context(std::move(state)), options(socket_options) {
    socket = make_socket(*context, zmq::socket_type::sub, options);
    static std::atomic<std::uint64_t> counter{0};
    const std::string address = "inproc://stylecast.subscriber-monitor." + std::to_string(counter++);
    try {
      if (zmq_socket_monitor(socket.handle(), address.c_str(), ZMQ_EVENT_DISCONNECTED) != 0) throw zmq::error_t();
      monitor = zmq::socket_t(context->context, zmq::socket_type::pair);
      monitor.set(zmq::sockopt::linger, 0);
      monitor.connect(address);
    } catch (const zmq::error_t& e) {
      rethrow(e, "monitoring a subscriber socket");
    }
  }

  ~Impl() {
    // Stop the events before their PAIR closes.
    if (socket) zmq_socket_monitor(socket.handle(), nullptr, 0);
  }

  bool wanted(std::string_view topic) const {
    if (exact_topics.count(topic) > 0) return true;
    return std::any_of(prefixes.begin(), prefixes.end(),
                       [&](const std::string& prefix) { return topic.substr(0, prefix.size()) == prefix; });
  }

  // A peer that violates the protocol, e.g. sends a frame over ZMQ_MAXMSGSIZE, is a
  // "protocol error" for libzmq, which then closes the connection and, unlike after a
  // network error, never reconnects: one bad message would cut a node off its publisher
  // for good. So on every DISCONNECTED event the endpoint is disconnected (if libzmq still
  // has it) and connected anew; the subscriptions are re-sent by ZeroMQ itself.
  void restore_dropped_connections() {
    zmq::message_t event;
    zmq::message_t address;
    try {
      while (monitor.recv(event, zmq::recv_flags::dontwait)) {
        if (!event.more() || !monitor.recv(address, zmq::recv_flags::none)) continue;
        std::uint16_t id = 0;
        if (event.size() >= sizeof id) std::memcpy(&id, event.data(), sizeof id);
        if (id != ZMQ_EVENT_DISCONNECTED) continue;
        const std::string dropped = address.to_string();
        // The event names the numeric address: an endpoint given by host name cannot match
        // it, so an unmatched event restores those (each is disconnected first, so nothing
        // is connected twice). Events of connections accepted by bind() match nothing and
        // touch only host-name endpoints.
        const bool known = std::find(connected.begin(), connected.end(), dropped) != connected.end();
        for (const std::string& endpoint : connected) {
          if (known ? endpoint != dropped : is_numeric_endpoint(endpoint)) continue;
          try {
            socket.disconnect(endpoint);
          } catch (const zmq::error_t&) {
            // ENOENT: libzmq already dropped it (the protocol-error case).
          }
          socket.connect(endpoint);
          ++restored;
        }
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
    impl_->restore_dropped_connections();
    if (std::optional<Multipart> frames = impl_->read_queued()) {
      // ZeroMQ filters by prefix only; drop what an exact subscription does not want.
      if (impl_->wanted(frames->front())) return frames;
      continue;
    }
    const auto remaining = deadline - Clock::now();
    if (remaining <= Clock::duration::zero()) return std::nullopt;
    zmq_pollitem_t items[] = {{impl_->socket.handle(), 0, ZMQ_POLLIN, 0}, {impl_->monitor.handle(), 0, ZMQ_POLLIN, 0}};
    try {
      // Round up so a sub-millisecond remainder still waits instead of spinning.
      zmq::poll(items, 2, std::chrono::ceil<std::chrono::milliseconds>(remaining));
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

}  // namespace stylecast::transport
