#pragma once
// stylecast-node configuration: YAML file (--config) overridden by command-line flags.
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "stylecast/model/adapt_options.hpp"

namespace stylecast::node {

struct NodeConfig {
  std::vector<std::string> sub = {"tcp://127.0.0.1:5555"};  ///< stylecast-sim's default
  std::string pub = "tcp://127.0.0.1:5556";
  std::string endpoint_file;  ///< the bound --pub endpoint is written here (wildcard ports)
  std::string model;          ///< model directory; default: the repository's models/bandai-locomotion
  std::string name = "node";  ///< status/<name> and Header.publisher_id
  int window = 0;             ///< m: frames per published window (0: the model's)
  int horizon = 0;            ///< frames per window by rolling out (0: m)
  int stride = 0;             ///< K: a window every K frames (0: m)
  std::vector<std::string> subjects;  ///< only these subjects (empty: all)
  std::string style_library;          ///< directory of BVH demos (presets)
  std::string joint_map;              ///< YAML: model joint -> stream joint (streams on another skeleton)
  std::string units;                  ///< the windows' positions in this unit (mm, cm, m, in); empty: the skeleton's
  std::string up;                     ///< ... with this axis up (y, z); empty: the skeleton's
  bool spread = false;                ///< a per-joint spread with every window (the model's spread.json)
  double subject_timeout_s = 5.0;
  int max_bridge_frames = 5;
  double status_period_s = 1.0;
  int threads = 1;
  double log_period_s = 1.0;  ///< one log line per (subject, reason) per period
  /// Payloads above this are rejected (OVERSIZE, counted); ZeroMQ's own limit is twice this.
  std::size_t max_message_bytes = std::size_t{4} << 20;
  bool quiet = false;
  /// CURVE (docs/security.md): the node's own NAME.key; empty: no CURVE, plain ZeroMQ.
  std::string curve_key;
  /// Public keys of the publishers heard (a directory of *.pub or a key/list file); required with curve_key.
  std::string allow_publishers;
  /// Public keys of the subscribers served; empty: any CURVE client that has the node's public key.
  std::string allow_subscribers;
  /// Subjects tracked at once; messages naming one more are counted SUBJECT_LIMIT, not kept.
  std::size_t max_subjects = 1024;
  /// ZMQ_SNDHWM of --pub: windows queued per subscriber before a slow one loses them, which
  /// bounds the memory a stalled subscriber costs (about pub_hwm times a window's size).
  int pub_hwm = 1000;
  /// Test-time adaptation to style demonstrations (docs/node.md): gradient steps of
  /// MotionModel::adapt in a worker thread (0: b alone, applied at the next window).
  int adapt_steps = model::AdaptOptions{}.steps;
  /// Wall-time budget of one adaptation (s); it stops after the step that passes it (0: none).
  double adapt_max_seconds = 2.0;
  /// Subjects holding an adapted decoder at once; beyond, demonstrations are served with b alone.
  std::size_t max_adapted = 32;
  /// --shard I/N: serve the subjects whose runtime::shard_of(id, N) is I (default 0/1: all).
  std::uint32_t shard_index = 0;
  std::uint32_t shard_count = 1;
};

/// Parses argv; returns the config, or an exit code (0 for --help, 2 for bad usage) after
/// printing what CLI11 says. Throws InputError for a bad config file.
struct ParsedArgs {
  std::optional<NodeConfig> config;
  int exit_code = 0;
};
ParsedArgs parse_args(int argc, char** argv);

/// Loads a YAML config on top of `base` (keys as the long flags, '-' or '_').
/// Throws InputError naming the file.
NodeConfig load_config_file(const std::string& path, NodeConfig base);

std::string default_model_dir();

}  // namespace stylecast::node
