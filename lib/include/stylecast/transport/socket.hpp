#pragma once
// PUB/SUB sockets of the stylecast protocol. A thin layer over ZeroMQ, which stays a private
// dependency: nothing of it appears here.
//
// Error model (as cppzmq): "no data yet" is an empty optional; a malformed message is a
// DecodeFailure value; a failure of the socket itself (bind to a port in use, bad
// endpoint, context terminated) throws TransportError. Misuse (a PoseFrame published on a
// skeleton/ topic) throws std::invalid_argument.
//
// Endpoints are ZeroMQ URLs: tcp://host:port, ipc://path, inproc://name. Binding to
// tcp://127.0.0.1:* (or ipc://*) picks a free port (path); bind() returns the actual one.
// inproc needs both ends on the same Context.
//
// Sockets are not thread-safe: use each from one thread at a time (ZeroMQ's rule).
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>
#include <string_view>

#include "stylecast/common/result.hpp"
#include "stylecast/transport/codec.hpp"

namespace stylecast::transport {

/// A failure of the transport itself (not of the data): bind/connect refused, I/O error.
class TransportError : public std::runtime_error {
 public:
  /// `error_number` is the errno-style code from ZeroMQ (0 when there is none).
  TransportError(const std::string& message, int error_number)
      : std::runtime_error(message), error_number_(error_number) {}
  int error_number() const noexcept { return error_number_; }

 private:
  int error_number_;
};

/// ZeroMQ CURVE security of one socket (docs/security.md): encryption, and authentication
/// of the peers. Off by default. Keys are Z85 text (40 characters); key files, allow-lists and
/// the ZAP authenticator are in stylecast/transport/security.hpp.
///
/// A server authenticates its clients: each connection's client key goes to the ZAP
/// authenticator of the socket's Context, which must be running before the socket binds or
/// connects (without one, every connection is refused: the socket fails closed). A client
/// must know the server's public key and proves it holds its own secret key. The role is
/// independent of bind/connect: the node's SUB connects to publishers and is their server.
struct CurveOptions {
  enum class Role { kOff, kServer, kClient };
  Role role = Role::kOff;
  std::string public_key;  ///< this socket's key pair
  std::string secret_key;
  std::string server_key;  ///< kClient: the server's public key
  std::string zap_domain;  ///< kServer: the domain the authenticator sees for this socket
};

/// Per-socket options. Linger is always 0: closing a socket never waits for unsent data
/// (a node shutting down must not hang on a dead peer).
struct SocketOptions {
  /// ZMQ_SNDHWM: messages queued per subscriber before a PUB drops new ones for it.
  int send_high_water_mark = 1000;
  /// ZMQ_RCVHWM: messages queued in a SUB before it stops reading from the network (and
  /// the PUB's queue for it fills up and drops).
  int receive_high_water_mark = 1000;
  /// ZMQ_MAXMSGSIZE on inbound frames (a peer sending a larger one is disconnected, the
  /// message and whatever was queued behind it are lost, and the Subscriber reconnects),
  /// the codec's payload bound, and the largest payload Publisher::publish sends.
  std::size_t max_message_bytes = kDefaultMaxMessageBytes;
  /// CURVE (off: plain ZMTP, as without this option). Invalid keys throw
  /// std::invalid_argument when the socket is created.
  CurveOptions curve;
};

namespace detail {
struct ContextState;  // the ZeroMQ context, defined in socket.cpp
}  // namespace detail

/// A ZeroMQ context: owns the I/O thread. Cheap to copy (a shared handle); sockets keep
/// their context alive, so it may go out of scope before them.
class ZapAuthenticator;  // stylecast/transport/security.hpp

class Context {
 public:
  /// Throws TransportError if ZeroMQ cannot create a context.
  Context();

 private:
  friend class Publisher;
  friend class Subscriber;
  friend class ZapAuthenticator;
  friend class Proxy;
  std::shared_ptr<detail::ContextState> state_;
};

/// A peer's ZMTP handshake that failed: CURVE on one side only, a refused or forged key, bytes
/// that are not ZMTP. libzmq drops such a connection without a word; the sockets count them.
struct HandshakeFailure {
  /// As libzmq reports it: the peer's endpoint (numeric for tcp://) on a connecting socket,
  /// the endpoint the peer came in on for a bound one.
  std::string endpoint;
  std::string reason;    ///< what failed and the likely cause, one line
};

/// Publishes stylecast messages on a PUB socket. Never blocks: at the high-water mark
/// ZeroMQ drops the message for the slow subscriber.
class Publisher {
 public:
  /// @param publisher_id  name put into Header.publisher_id by stamp(); is_valid_name().
  /// Throws std::invalid_argument for an invalid id, TransportError if the socket cannot
  /// be created.
  Publisher(Context& context, std::string publisher_id, SocketOptions options = {});
  ~Publisher();
  /// A moved-from Publisher may only be destroyed or assigned to.
  Publisher(Publisher&&) noexcept;
  Publisher& operator=(Publisher&&) noexcept;

  /// Binds and returns the actual endpoint (a wildcard port or ipc path resolved), e.g.
  /// bind("tcp://127.0.0.1:*") -> "tcp://127.0.0.1:40135". Throws TransportError.
  std::string bind(std::string_view endpoint);
  /// Connects to a bound SUB (fan-in: many publishers, one subscriber). Throws TransportError.
  void connect(std::string_view endpoint);

  const std::string& publisher_id() const;

  /// Sets header.publisher_id, header.sequence (the next one for `topic`: 1, 2, ...) and
  /// header.publish_time (now, system clock). Leaves subject_id and capture_time alone.
  void stamp(std::string_view topic, msgs::Header& header);
  /// Drops the sequence counter of a topic that will not be published again soon (a subject
  /// the node dropped), so that a stream of short-lived subjects costs no memory for good.
  /// If the topic comes back its sequence starts again at 1, which receivers count as a
  /// restart of the publisher (topic_stats.hpp), not as a fault.
  void forget(std::string_view topic);
  /// Topics with a sequence counter (stamped and not forgotten).
  std::size_t topics_stamped() const;

  /// Sends [topic][type name][payload]. Throws std::invalid_argument when the topic is
  /// malformed or does not carry this message type, std::length_error when the payload
  /// exceeds SocketOptions::max_message_bytes, TransportError on a socket failure.
  void publish(std::string_view topic, const google::protobuf::Message& message);

  /// Sends arbitrary frames unchecked: for fault injection (stylecast-sim) and tests.
  void publish_raw(const Multipart& frames);

  /// How long the end of this socket (when its Context goes, which waits for it) may take to
  /// hand what is still queued to connected subscribers. Default 0: never wait for a peer
  /// that may be gone. A node sets it before exiting so that its last status goes out.
  void set_linger(std::chrono::milliseconds linger);

  /// Subscribers whose handshake with this socket failed (a NULL or PLAIN client of a CURVE
  /// publisher, a CURVE client of a plain one, garbage instead of ZMTP), every attempt
  /// counted, and the most recent one. Non-const: they read the socket's pending events.
  std::uint64_t handshake_failure_count();
  std::optional<HandshakeFailure> last_handshake_failure();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Receives stylecast messages on a SUB socket.
class Subscriber {
 public:
  /// Throws TransportError if the socket cannot be created.
  Subscriber(Context& context, SocketOptions options = {});
  ~Subscriber();
  /// A moved-from Subscriber may only be destroyed or assigned to.
  Subscriber(Subscriber&&) noexcept;
  Subscriber& operator=(Subscriber&&) noexcept;

  /// Connects to a publisher's endpoint (the usual set-up). Throws TransportError.
  void connect(std::string_view endpoint);
  /// Binds, for fan-in; returns the actual endpoint as Publisher::bind does.
  std::string bind(std::string_view endpoint);

  /// Receives exactly this topic (not "pose/S10" for "pose/S1").
  void subscribe(std::string_view topic);
  /// Receives every topic starting with `prefix`: "pose/" for all subjects' poses, "" for
  /// everything.
  void subscribe_prefix(std::string_view prefix);

  /// Waits up to `timeout` (0: do not wait) for a message on a subscribed topic and returns
  /// its frames unchecked; nullopt when none arrived. At most kMaxKeptFrames frames are
  /// kept, the rest of a longer message is read and dropped. Throws TransportError.
  std::optional<Multipart> receive_raw(std::chrono::milliseconds timeout);

  /// As receive_raw, then decode(): nullopt when nothing arrived, otherwise the decoded
  /// message or why it was rejected.
  std::optional<Result<Envelope, DecodeFailure>> receive(std::chrono::milliseconds timeout);

  /// How many times a dropped connection to a connect()ed endpoint was re-established by
  /// this subscriber. libzmq itself reconnects after network errors but not after a
  /// protocol error, such as a publisher sending a frame over max_message_bytes; the
  /// subscriber then connects again itself (while receive/receive_raw are being called).
  std::uint64_t restored_connection_count() const;

  /// A connection that failed its security handshake: with CURVE, a key the server refused,
  /// the wrong server key, or one side without CURVE. libzmq would retry at once, forever
  /// (or, after some failures, never); the subscriber instead connects again after a back-off
  /// that doubles from kHandshakeRetryFirst to kHandshakeRetryMax and restarts after a
  /// successful handshake.
  using HandshakeFailure = transport::HandshakeFailure;
  /// Failed handshakes so far (every attempt counts) and the most recent one.
  std::uint64_t handshake_failure_count() const;
  std::optional<HandshakeFailure> last_handshake_failure() const;

  static constexpr std::chrono::milliseconds kHandshakeRetryFirst{500};
  static constexpr std::chrono::milliseconds kHandshakeRetryMax{10000};
  static constexpr std::size_t kMaxKeptFrames = 8;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Where many publishers and many subscribers meet: libzmq's own zmq_proxy between an XSUB
/// socket (publishers; it connects to them as a node does, and can bind for publishers that
/// connect) and an XPUB socket bound for subscribers, whose subscriptions travel up to the
/// publishers, so each one still sends only what someone asked for. Messages pass unchanged
/// (no decoding); a capture PUB socket, when bound, gets a copy of everything the publishers
/// send, for `stylecast topic echo|hz|list`. Runs in its own thread until stop().
struct ProxyOptions {
  std::vector<std::string> connect_publishers;  ///< XSUB connects to these (publishers bind)
  std::vector<std::string> bind_publishers;     ///< XSUB binds these (publishers connect)
  std::vector<std::string> bind_subscribers;    ///< XPUB binds these (at least one)
  std::string capture;                          ///< PUB bound here gets a copy of everything (empty: none)
  /// HWMs and the message size bound on both sides (CURVE is not offered by the proxy).
  SocketOptions socket;
};

class Proxy {
 public:
  /// Binds and connects everything, then starts forwarding. Throws TransportError (a bad or
  /// busy endpoint, naming it) or std::invalid_argument (no subscriber endpoint).
  Proxy(Context& context, ProxyOptions options);
  ~Proxy();  ///< stop()
  Proxy(const Proxy&) = delete;
  Proxy& operator=(const Proxy&) = delete;

  /// The bound endpoints, wildcard ports resolved (tcp://127.0.0.1:* -> the port taken).
  const std::vector<std::string>& subscriber_endpoints() const;
  const std::vector<std::string>& publisher_endpoints() const;
  const std::string& capture_endpoint() const;

  /// Ends forwarding and joins the thread; idempotent.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stylecast::transport
