#pragma once
// A stylecast node as an object: the model's predictor, the per-subject tracker, the sockets,
// CURVE, status and the receive loop. stylecast-node's main() parses arguments and maps errors
// to exit codes around one of these; a test or a bridge can run one inside its own process.
#include <atomic>
#include <memory>
#include <string>

#include "config.hpp"

namespace stylecast::node {

class Node {
 public:
  /// Loads the model and the style presets, starts CURVE, opens the sockets and binds --pub
  /// (writing --endpoint-file). Logs the start-up line unless quiet.
  /// @throws InputError for a bad model, key or allow-list (naming it), TransportError for an
  /// endpoint that cannot be bound or connected.
  explicit Node(const NodeConfig& config);
  ~Node();
  Node(const Node&) = delete;
  Node& operator=(const Node&) = delete;

  /// The endpoint --pub is bound to (a wildcard port resolved).
  const std::string& endpoint() const;

  /// Receives, computes and publishes until `stop` is set; then publishes a last status and
  /// waits up to 0.5 s for queued messages to leave. A message that cannot be handled is logged
  /// and the loop goes on: one bad peer never stops the others being served.
  void run(const std::atomic<bool>& stop);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace stylecast::node
