#pragma once
// A Foxglove WebSocket server (protocol `foxglove.websocket.v1`, github.com/foxglove/ws-protocol)
// for the stylecast bus: Foxglove (the app or its web build) connects to ws://HOST:PORT and
// sees every topic the server was given, with its protobuf schema; plain HTTP on the same
// port serves a status page (and, with a web root, its files).
//
// What it speaks: serverInfo and advertise on connection; advertise for each new topic as it
// appears; subscribe / unsubscribe from clients; binary Message Data (opcode 0x01, subscription
// id, receive time in ns, the protobuf payload as it came off the wire). No client publishing,
// parameters or services (not advertised in serverInfo's capabilities); anything else a client
// sends is answered with a status message and ignored. HTTP: the files of the web root (the
// page, web/) and the status page at /status (also at / without a web root).
//
// Threads: the server runs its sockets on a thread of its own (Boost.Asio, private to
// lib/src/view); publish() may be called from any thread and never blocks on a client. A slow
// client's queue is bounded: messages beyond it are dropped for that client alone and counted.
//
// Besides the topics it was given, it publishes the 3-D scene built from them (view/scene.hpp,
// foxglove.SceneUpdate) on kSceneTopic, which Foxglove's 3D panel and the page at "/" draw.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "stylecast/transport/codec.hpp"
#include "stylecast/view/scene.hpp"

namespace stylecast::view {

struct FoxgloveServerOptions {
  std::string address = "127.0.0.1";  ///< where to listen ("0.0.0.0": every interface)
  int port = 8765;                    ///< 0: a free port (see FoxgloveServer::port)
  std::string name = "stylecast";     ///< serverInfo.name
  /// Files served over HTTP under "/" (index.html for "/"); empty: the status page at "/".
  std::filesystem::path web_root;
  /// Messages queued per client before new ones are dropped for it.
  std::size_t client_queue = 512;
  /// The 3-D scene (view/scene.hpp) on channel kSceneTopic, built from the messages published;
  /// nullopt: none.
  std::optional<SceneOptions> scene = SceneOptions{};
};

struct FoxgloveServerCounts {
  std::uint64_t clients_connected = 0;  ///< WebSocket sessions accepted so far
  std::uint64_t clients_now = 0;
  std::uint64_t channels = 0;
  std::uint64_t messages_in = 0;        ///< publish() calls with a valid message
  std::uint64_t scene_updates = 0;      ///< SceneUpdate messages built from them
  std::uint64_t messages_sent = 0;      ///< Message Data frames queued to clients
  std::uint64_t messages_dropped = 0;   ///< not queued: a client's queue was full
  std::uint64_t http_requests = 0;
};

class FoxgloveServer {
 public:
  /// Binds and starts serving. Throws InputError naming the address when it cannot listen.
  explicit FoxgloveServer(FoxgloveServerOptions options);
  /// Closes every connection and stops the thread.
  ~FoxgloveServer();
  FoxgloveServer(const FoxgloveServer&) = delete;
  FoxgloveServer& operator=(const FoxgloveServer&) = delete;

  /// The port it listens on (the one chosen when options.port was 0).
  int port() const;

  /// One message of the stylecast bus ([topic][type][payload], as a subscriber receives it).
  /// A topic seen for the first time becomes a channel, advertised to every client. Messages
  /// the codec rejects are not forwarded (false).
  bool publish(const transport::Multipart& frames, std::uint64_t receive_time_ns);

  FoxgloveServerCounts counts() const;

 public:
  class Impl;  // lib/src/view

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace stylecast::view
