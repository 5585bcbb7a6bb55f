#include "config.hpp"

#include <yaml-cpp/yaml.h>

#include <CLI/CLI.hpp>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <functional>
#include <iostream>
#include <set>
#include <sstream>

#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/common/yaml_keys.hpp"
#include "stylecast/transport/topic.hpp"

namespace stylecast::node {
namespace {

constexpr const char* kDescription =
    "stylecast-node: predicts the motion of every subject it hears, in a chosen style.\n"
    "\n"
    "Subscribes to pose/*, skeleton/* and style/* on every --sub endpoint (several publishers at\n"
    "once) and publishes on --pub:\n"
    "  prediction/<subject>  PredictedWindow every K frames: the next max(m, horizon) frames as joint\n"
    "                        rotations and 3D joint positions (stream's world frame and units)\n"
    "  status/<name>         NodeStatus every --status-period s: per subject frames in, windows out,\n"
    "                        rejections by reason, gaps bridged, resets, style, latency\n"
    "Style (style/<subject>): a demonstration clip is encoded once and conditions the windows from\n"
    "then on; a preset is looked up in --style-library (BVH demos, encoded at start-up); clear returns\n"
    "to the style inferred from the subject's own history. The defaults run against a local\n"
    "stylecast-sim (tcp://127.0.0.1:5555).";

constexpr const char* kFooter =
    "Config file (--config): YAML with the long flag names as keys (sub: [..], pub: .., model: ..,\n"
    "window, horizon, stride, subjects: [..], style-library, joint-map, units, up, spread, name, subject-timeout,\n"
    "max-bridge, status-period, threads, log-period, endpoint-file, max-message-bytes, max-subjects,\n"
    "pub-hwm, quiet);\n"
    "flags override it.\n"
    "CURVE (docs/security.md): --curve-key NODE.key encrypts both sockets and admits only the publishers\n"
    "whose public keys --allow-publishers lists (--allow-subscribers likewise for the subscribers); every\n"
    "refused connection is logged with its key and counted in the status (auth).\n"
    "Bad input never stops the node: it is counted per subject and reason (status topic) and\n"
    "logged on stderr (one line per subject and reason per --log-period).\n"
    "Exit codes: 0 stopped by SIGINT/SIGTERM (after the window in flight and a last status);\n"
    "1 model or style library missing/corrupt (the message names the file), transport failure;\n"
    "2 bad command line or config.";

template <typename T>
void read(const std::string& path, const YAML::Node& root, const std::string& key, T& out,  // NOLINT
          std::set<std::string>& known) {
  std::string alt = key;
  for (char& c : alt)
    if (c == '-') c = '_';
  known.insert(key);
  known.insert(alt);
  // Copies, never assignments: assigning to a YAML::Node writes through to what it refers to.
  const YAML::Node primary = root[key];
  const YAML::Node n = primary ? primary : root[alt];
  if (!n) return;
  try {
    out = n.as<T>();
  } catch (const YAML::Exception&) {
    const std::string shown = n.IsScalar() ? ", not '" + n.Scalar() + "'" : ", not a list or a mapping";
    throw InputError(path, yaml::line_of(n), "bad value for '" + key + "'" + shown);
  }
}

/// "I/N" with 0 <= I < N <= 4096; throws InputError naming `where`.
void parse_shard(const std::string& text, const std::string& where, NodeConfig& c) {
  const auto slash = text.find('/');
  unsigned long i = 0, n = 0;
  std::size_t used_i = 0, used_n = 0;
  bool ok = slash != std::string::npos && slash > 0 && slash + 1 < text.size() &&
            std::isdigit(static_cast<unsigned char>(text[0])) && std::isdigit(static_cast<unsigned char>(text[slash + 1]));
  if (ok) {
    try {
      i = std::stoul(text.substr(0, slash), &used_i);
      n = std::stoul(text.substr(slash + 1), &used_n);
    } catch (const std::exception&) {
      ok = false;
    }
  }
  ok = ok && used_i == slash && used_n == text.size() - slash - 1;
  if (!ok) throw InputError(where, "'" + text + "': write the shard as I/N, e.g. 0/2 (this node's index, the node count)");
  if (n < 1 || n > 4096 || i >= n)
    throw InputError(where, "'" + text + "': the count N must be in [1, 4096] and the index I in [0, N-1]");
  c.shard_index = static_cast<std::uint32_t>(i);
  c.shard_count = static_cast<std::uint32_t>(n);
}

/// The allowed values of every setting, in words; throws InputError naming where(key).
void validate(const NodeConfig& c, const std::function<std::string(const std::string&)>& where) {
  auto fail = [&](const std::string& key, const std::string& what) { throw InputError(where(key), what); };
  auto in = [&](const std::string& key, auto v, auto lo, auto hi) {
    if (!(v >= lo && v <= hi)) {
      std::ostringstream os;
      os << "must be in [" << lo << ", " << hi << "], got " << v;
      fail(key, os.str());
    }
  };
  auto at_least = [&](const std::string& key, auto v, auto lo) {
    if (!(v >= lo)) {
      std::ostringstream os;
      os << "must be >= " << lo << ", got " << v;
      fail(key, os.str());
    }
  };
  auto positive = [&](const std::string& key, double v) {
    if (!(v > 0) || !std::isfinite(v)) {
      std::ostringstream os;
      os << "must be > 0 (seconds), got " << v;
      fail(key, os.str());
    }
  };
  if (c.sub.empty()) fail("sub", "no endpoint to subscribe to");
  if (!transport::is_valid_name(c.name))
    fail("name", "'" + c.name + "': use 1-64 characters of [A-Za-z0-9_.-] (it is a topic name and a publisher id)");
  for (const std::string& s : c.subjects)
    if (!transport::is_valid_name(s)) fail("subjects", "subject '" + s + "': use 1-64 characters of [A-Za-z0-9_.-]");
  at_least("window", c.window, 0);
  at_least("horizon", c.horizon, 0);
  at_least("stride", c.stride, 0);
  at_least("max-bridge", c.max_bridge_frames, 0);
  positive("subject-timeout", c.subject_timeout_s);
  positive("status-period", c.status_period_s);
  if (!(c.log_period_s >= 0) || !std::isfinite(c.log_period_s)) {
    std::ostringstream os;
    os << "must be >= 0 (seconds), got " << c.log_period_s;
    fail("log-period", os.str());
  }
  if (!c.units.empty() && c.units != "mm" && c.units != "cm" && c.units != "m" && c.units != "in")
    fail("units", "'" + c.units + "': one of mm, cm, m, in");
  if (!c.up.empty() && c.up != "y" && c.up != "z") fail("up", "'" + c.up + "': y or z");
  in("threads", c.threads, 1, 64);
  in("max-message-bytes", c.max_message_bytes, std::size_t{1024}, std::size_t{1} << 30);
  in("max-subjects", c.max_subjects, std::size_t{1}, std::size_t{1} << 20);
  in("pub-hwm", c.pub_hwm, 1, 1000000);
  in("adapt-steps", c.adapt_steps, 0, 1000);
  in("adapt-max-seconds", c.adapt_max_seconds, 0.0, 3600.0);
  in("max-adapted", c.max_adapted, std::size_t{0}, std::size_t{100000});
}

}  // namespace

std::string default_model_dir() {
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    // Installed (PREFIX/bin/stylecast-node, PREFIX/share/stylecast/models), then the build tree
    // (build/bin/stylecast-node beside the repository's models/).
    for (const auto& candidate : {exe.parent_path() / ".." / "share" / "stylecast" / "models" / "bandai-locomotion",
                                  exe.parent_path() / ".." / ".." / "models" / "bandai-locomotion"})
      if (std::filesystem::exists(candidate / "model.json", ec)) return candidate.lexically_normal().string();
  }
  return STYLECAST_DEFAULT_MODEL;
}

NodeConfig load_config_file(const std::string& path, NodeConfig c) {
  YAML::Node loaded;
  try {
    loaded = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path, "cannot open the config file");
  } catch (const YAML::Exception& e) {
    throw InputError(path, yaml::error_line(e), e.msg);
  }
  const YAML::Node& root = loaded;
  if (!root.IsMap()) throw InputError(path, "expected a YAML mapping of options");
  std::set<std::string> known;
  try {
    if (root["sub"] && root["sub"].IsScalar()) {
      c.sub = {root["sub"].as<std::string>()};
      known.insert("sub");
    } else {
      read(path, root, "sub", c.sub, known);
    }
    read(path, root, "pub", c.pub, known);
    read(path, root, "endpoint-file", c.endpoint_file, known);
    read(path, root, "model", c.model, known);
    read(path, root, "name", c.name, known);
    read(path, root, "window", c.window, known);
    read(path, root, "horizon", c.horizon, known);
    read(path, root, "stride", c.stride, known);
    read(path, root, "subjects", c.subjects, known);
    read(path, root, "style-library", c.style_library, known);
    read(path, root, "joint-map", c.joint_map, known);
    read(path, root, "units", c.units, known);
    read(path, root, "up", c.up, known);
    read(path, root, "spread", c.spread, known);
    read(path, root, "subject-timeout", c.subject_timeout_s, known);
    read(path, root, "max-bridge", c.max_bridge_frames, known);
    read(path, root, "status-period", c.status_period_s, known);
    read(path, root, "threads", c.threads, known);
    read(path, root, "log-period", c.log_period_s, known);
    read(path, root, "quiet", c.quiet, known);
    read(path, root, "max-message-bytes", c.max_message_bytes, known);
    read(path, root, "curve-key", c.curve_key, known);
    read(path, root, "allow-publishers", c.allow_publishers, known);
    read(path, root, "allow-subscribers", c.allow_subscribers, known);
    read(path, root, "max-subjects", c.max_subjects, known);
    read(path, root, "pub-hwm", c.pub_hwm, known);
    read(path, root, "adapt-steps", c.adapt_steps, known);
    read(path, root, "adapt-max-seconds", c.adapt_max_seconds, known);
    read(path, root, "max-adapted", c.max_adapted, known);
    std::string shard;
    read(path, root, "shard", shard, known);
    if (!shard.empty()) parse_shard(shard, path + ": shard", c);
  } catch (const YAML::Exception& e) {
    throw InputError(path, yaml::error_line(e), e.msg);
  }
  for (const auto& kv : root) {
    const auto key = yaml::key_name(kv.first, path);
    if (!known.count(key)) throw InputError(path, yaml::line_of(kv.first), "unknown option '" + key + "'");
  }
  // Relative paths in a config file are relative to the file.
  const auto base = std::filesystem::path(path).parent_path();
  auto rel = [&](std::string& p) {
    if (!p.empty() && std::filesystem::path(p).is_relative()) p = (base / p).lexically_normal().string();
  };
  if (root["model"]) rel(c.model);
  if (root["style-library"] || root["style_library"]) rel(c.style_library);
  if (root["joint-map"] || root["joint_map"]) rel(c.joint_map);
  if (root["curve-key"] || root["curve_key"]) rel(c.curve_key);
  if (root["allow-publishers"] || root["allow_publishers"]) rel(c.allow_publishers);
  if (root["allow-subscribers"] || root["allow_subscribers"]) rel(c.allow_subscribers);
  return c;
}

ParsedArgs parse_args(int argc, char** argv) {
  CLI::App app{kDescription, "stylecast-node"};
  app.footer(kFooter);
  app.get_formatter()->column_width(36);
  NodeConfig d;  // defaults, for the help text
  std::string config_file;
  std::vector<std::string> sub;
  std::optional<std::string> pub, endpoint_file, model, name, style_library, joint_map, units, up;
  std::optional<int> window, horizon, stride, max_bridge, threads, pub_hwm, adapt_steps;
  std::optional<std::size_t> max_bytes, max_subjects, max_adapted;
  std::optional<double> timeout, status_period, log_period, adapt_max_seconds;
  std::vector<std::string> subjects;
  std::optional<std::string> shard;
  bool quiet = false;

  app.add_option("--config", config_file, "YAML config file (flags override it)")->type_name("FILE.yaml");
  app.add_option("--sub", sub, "Endpoint(s) to subscribe to (default " + d.sub[0] + ")")->type_name("ENDPOINT ...");
  app.add_option("--pub", pub, "Endpoint to bind for predictions and status; tcp://127.0.0.1:* picks a free port "
                               "(default " + d.pub + ")")->type_name("ENDPOINT");
  app.add_option("--endpoint-file", endpoint_file, "Write the bound --pub endpoint to FILE")->type_name("FILE");
  app.add_option("--model", model, "Model directory (model.json, weights.pt); default models/bandai-locomotion")
      ->type_name("DIR");
  app.add_option("--name", name, "Node name: status/<name>, publisher id (default node)");
  // Numbers: CLI11 checks that they are numbers; validate() checks their ranges, wherever they came from.
  const auto number_option = [&app](const std::string& flag, auto& value, const std::string& help) {
    app.add_option(flag, value, help)->check(stylecast::cli::number());
  };
  number_option("--window", window, "m: frames per published window (default: the model's window)");
  number_option("--horizon", horizon, "N: frames per window by rolling out, >= m (default m); in the model's frames: a stream at another rate is resampled and gets windows of the same span at its own rate");
  number_option("--stride", stride, "K: a window every K frames per subject; 1 = every frame (default m)");
  app.add_option("--subjects", subjects, "Serve only these subjects (default: every subject heard)")
      ->type_name("NAME ...");
  app.add_option("--style-library", style_library, "Directory of BVH demonstrations: presets by file stem")
      ->type_name("DIR");
  app.add_option("--joint-map", joint_map,
                 "For streams on another skeleton: YAML of model joint: stream joint, overriding or completing the "
                 "match by name")
      ->type_name("FILE.yaml");
  app.add_option("--units", units,
                 "The windows' joint positions and root trajectory in this unit: mm, cm, m, in (default: the "
                 "stream skeleton's); PredictedWindow.position_unit says which")
      ->type_name("UNIT");
  app.add_option("--up", up, "... with this axis up: y, z (default: the stream skeleton's; ROS: --units m --up z)")
      ->type_name("AXIS");
  number_option("--subject-timeout", timeout, "Drop a subject silent this long (s, default 5)");
  number_option("--max-bridge", max_bridge, "Longest gap (frames) bridged by interpolation; longer gaps reset the "
                                            "history (default 5)");
  number_option("--status-period", status_period, "Seconds between status messages (default 1)");
  number_option("--threads", threads, "Inference threads (default 1)");
  number_option("--log-period", log_period, "Seconds between log lines of one subject and reason (default 1)");
  number_option("--max-message-bytes", max_bytes, "Larger payloads are rejected as oversize (default 4 MiB)");
  number_option("--max-subjects", max_subjects,
                "Subjects tracked at once; messages naming one more are counted as subject_limit on the "
                "status and not kept, until a subject times out (default 1024)");
  number_option("--pub-hwm", pub_hwm,
                "Messages queued per subscriber of --pub before a slow or stalled one loses them; bounds "
                "the memory it costs (default 1000)");
  number_option("--adapt-steps", adapt_steps,
                "Adapt the decoder to each style demonstration with this many gradient steps, in a worker "
                "thread; the subject keeps its style until the adapted one is ready (0: b alone, at once; "
                "default " + std::to_string(d.adapt_steps) + ")");
  number_option("--adapt-max-seconds", adapt_max_seconds,
                "Time budget of one adaptation: it stops after the step that passes it, and the status "
                "says how many steps it took (0: no budget; default 2)");
  number_option("--max-adapted", max_adapted,
                "Subjects holding an adapted decoder at once (about 1.3 MB each); beyond, demonstrations "
                "are served with b alone and counted (default " + std::to_string(d.max_adapted) + ")");
  app.add_option("--shard", shard,
                 "Serve only the subjects of shard I of N (FNV-1a of the subject id modulo N; N nodes with "
                 "0/N .. N-1/N behind one stylecast proxy serve every subject once; default 0/1: all)")
      ->type_name("I/N");
  bool spread = false;
  app.add_flag("--spread", spread,
               "A per-joint spread with every window (PredictedWindow.joint_spread): each window rolled out "
               "again under the K styles of the model's spread.json, the true position within 2 sigma "
               "95% of the time on the takes it was calibrated on; costs K + 1 rollouts a window");
  app.add_flag("-q,--quiet", quiet, "Only warnings and errors on stderr");
  std::optional<std::string> curve_key, allow_publishers, allow_subscribers;
  const std::string security = "CURVE security (docs/security.md)";
  app.add_option("--curve-key", curve_key, "The node's key pair (stylecast keygen): CURVE on both sockets")
      ->type_name("FILE.key")->group(security);
  app.add_option("--allow-publishers", allow_publishers,
                 "Public keys of the publishers to hear: a directory of *.pub, a .pub or a list file "
                 "(required with --curve-key)")
      ->type_name("DIR|FILE")->group(security);
  app.add_option("--allow-subscribers", allow_subscribers,
                 "Public keys of the subscribers to serve (default: any CURVE client with the node's public key)")
      ->type_name("DIR|FILE")->group(security);

  ParsedArgs out;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    out.exit_code = cli::report(app, e, "stylecast-node");
    return out;
  }
  NodeConfig c;
  if (!config_file.empty()) c = load_config_file(config_file, c);
  if (!sub.empty()) c.sub = sub;
  if (pub) c.pub = *pub;
  if (endpoint_file) c.endpoint_file = *endpoint_file;
  if (model) c.model = *model;
  if (name) c.name = *name;
  if (style_library) c.style_library = *style_library;
  if (joint_map) c.joint_map = *joint_map;
  if (units) c.units = *units;
  if (up) c.up = *up;
  if (window) c.window = *window;
  if (horizon) c.horizon = *horizon;
  if (stride) c.stride = *stride;
  if (max_bridge) c.max_bridge_frames = *max_bridge;
  if (threads) c.threads = *threads;
  if (timeout) c.subject_timeout_s = *timeout;
  if (status_period) c.status_period_s = *status_period;
  if (log_period) c.log_period_s = *log_period;
  if (!subjects.empty()) c.subjects = subjects;
  if (quiet) c.quiet = true;
  if (spread) c.spread = true;
  if (max_bytes) c.max_message_bytes = *max_bytes;
  if (max_subjects) c.max_subjects = *max_subjects;
  if (pub_hwm) c.pub_hwm = *pub_hwm;
  if (adapt_steps) c.adapt_steps = *adapt_steps;
  if (adapt_max_seconds) c.adapt_max_seconds = *adapt_max_seconds;
  if (max_adapted) c.max_adapted = *max_adapted;
  if (shard) parse_shard(*shard, "--shard", c);
  if (curve_key) c.curve_key = *curve_key;
  if (allow_publishers) c.allow_publishers = *allow_publishers;
  if (allow_subscribers) c.allow_subscribers = *allow_subscribers;
  if (c.model.empty()) c.model = default_model_dir();
  // Every value's range is checked here, and only here, wherever it came from: the flag's name
  // when it was given, else the config file and key (CLI11 has checked that numbers are numbers).
  auto where = [&](const std::string& key) {
    return config_file.empty() || app.count("--" + key) > 0 ? "--" + key : config_file + ": " + key;
  };
  validate(c, where);
  const std::string curve_source = config_file.empty() ? "--curve-key" : config_file;
  if (c.curve_key.empty() && (!c.allow_publishers.empty() || !c.allow_subscribers.empty()))
    throw InputError(curve_source, "an allow-list needs --curve-key (the node's key pair): without CURVE no key is checked");
  if (!c.curve_key.empty() && c.allow_publishers.empty())
    throw InputError(curve_source, "--curve-key needs --allow-publishers (the publishers' public keys): CURVE "
                                   "without an allow-list would accept any publisher");
  out.config = c;
  return out;
}

}  // namespace stylecast::node
