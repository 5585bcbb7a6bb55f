// stylecast-node's receive loop. Per-subject state and windows are stylecast_runtime
// (SubjectTracker), the messages in and out wire.hpp; this file does sockets, CURVE,
// scheduling, status and the log.
#include "node.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>

#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/kinematics/joint_map_file.hpp"
#include "stylecast/model/parameters.hpp"
#include "stylecast/model/spread_calibration.hpp"
#include "stylecast/runtime/eigen_policy.hpp"
#include "stylecast/runtime/log.hpp"
#include "stylecast/runtime/subject_tracker.hpp"
#include "stylecast/transport/security.hpp"
#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/time.hpp"
#include "wire.hpp"

namespace stylecast::node {
namespace {

using Clock = std::chrono::steady_clock;
using runtime::LogLevel;

// CURVE on both sockets (docs/security.md): the node is the CURVE server of the publishers its
// SUB connects to and of the subscribers of its PUB; one authenticator answers for both.
struct Security {
  std::unique_ptr<transport::ZapAuthenticator> authenticator;  // null: CURVE off
  transport::CurveKeyPair keys;
  stylecast::msgs::AuthStatus status;  // allow-list sizes and the last refusal; counts added when published
  std::string description;             // for the start-up line
};

Security start_security(const NodeConfig& cfg, transport::Context& context) {
  namespace tr = stylecast::transport;
  Security security;
  if (cfg.curve_key.empty()) return security;
  security.keys = tr::load_key_pair(cfg.curve_key);
  if (tr::is_open_to_others(cfg.curve_key))
    runtime::log_line(runtime::LogLevel::kWarning,
                                 cfg.curve_key + ": the node's secret key is readable by others (chmod 600 it)");
  tr::AllowList publishers = tr::AllowList::load(cfg.allow_publishers);
  std::optional<tr::AllowList> subscribers;
  if (!cfg.allow_subscribers.empty()) subscribers = tr::AllowList::load(cfg.allow_subscribers);
  security.status.set_allowed_publishers(static_cast<std::uint32_t>(publishers.size()));
  security.status.set_allowed_subscribers(subscribers ? static_cast<std::uint32_t>(subscribers->size()) : 0);
  security.description = "CURVE on, node key " + security.keys.public_key + "; publishers: " +
                         std::to_string(publishers.size()) + " key(s) from " + cfg.allow_publishers + "; subscribers: " +
                         (subscribers ? std::to_string(subscribers->size()) + " key(s) from " + cfg.allow_subscribers
                                      : std::string("any CURVE client with the node's public key"));
  std::vector<tr::ZapAuthenticator::Policy> policies;
  policies.push_back({std::string(tr::kPublisherDomain), std::move(publishers)});
  policies.push_back({std::string(tr::kSubscriberDomain), std::move(subscribers)});
  security.authenticator = std::make_unique<tr::ZapAuthenticator>(context, std::move(policies));
  return security;
}

/// The predictor, the adapter and the presets: the model side of the node.
struct ModelSide {
  std::shared_ptr<const runtime::Predictor> predictor;
  std::unique_ptr<runtime::StyleAdapter> adapter;
  runtime::StyleLibrary library;
  std::shared_ptr<const model::SpreadCalibration> spread;  ///< --spread
};

ModelSide load_model_side(const NodeConfig& cfg) {
  ModelSide side;
  try {
    // The Eigen network from model.json and weights.bin: the node links no libtorch.
    runtime::set_blas_threads(cfg.threads);
    side.predictor = runtime::make_eigen_predictor(model::load_model_parameters(cfg.model),
                                                   runtime::model_id_for(cfg.model), cfg.threads);
    if (cfg.adapt_steps > 0) {
      auto ao = model::AdaptOptions::with_steps(cfg.adapt_steps);
      ao.max_seconds = cfg.adapt_max_seconds;
      side.adapter = std::make_unique<runtime::StyleAdapter>(side.predictor, ao);
    }
    if (!cfg.style_library.empty()) side.library = runtime::StyleLibrary::load(cfg.style_library, *side.predictor);
    if (cfg.spread) {
      auto spread = model::read_spread_calibration(cfg.model, side.predictor->latent());
      if (std::abs(spread.frame_time_s - side.predictor->frame_time_s()) > 1e-6)
        throw InputError((std::filesystem::path(cfg.model) / model::kSpreadFile).string(),
                         "calibrated at another frame time than the model's");
      side.spread = std::make_shared<const model::SpreadCalibration>(std::move(spread));
    }
  } catch (const InputError&) {
    throw;
  } catch (const std::exception& e) {  // what the network's construction says: about this model
    throw InputError(cfg.model, e.what());
  }
  return side;
}

runtime::TrackerOptions tracker_options(const NodeConfig& cfg, const ModelSide& side) {
  runtime::TrackerOptions topt;
  topt.spread = side.spread;
  topt.window = cfg.window;
  topt.horizon = cfg.horizon;
  topt.stride = cfg.stride;
  topt.max_bridge_frames = cfg.max_bridge_frames;
  topt.subject_timeout = std::chrono::milliseconds(static_cast<long>(cfg.subject_timeout_s * 1000));
  topt.max_subjects = cfg.max_subjects;
  topt.max_adapted = cfg.max_adapted;
  topt.shard_index = cfg.shard_index;
  topt.shard_count = cfg.shard_count;
  if (!cfg.joint_map.empty()) topt.joint_map = kinematics::read_joint_map(cfg.joint_map);
  // The peers of a shard group publish their status as often as this node (one --status-period
  // for the group): two periods without one and the peer's subjects count as unserved.
  topt.shard_peer_timeout = std::chrono::milliseconds(static_cast<long>(2000 * cfg.status_period_s));
  return topt;
}

transport::SocketOptions subscriber_options(const NodeConfig& cfg, const Security& security) {
  transport::SocketOptions sopt;
  // ZeroMQ disconnects a peer over its limit (the message is lost, uncounted); with twice the
  // codec's bound an oversize message still reaches the codec and is counted.
  sopt.max_message_bytes = 2 * cfg.max_message_bytes;
  sopt.receive_high_water_mark = 100000;  // queue rather than lose frames while computing
  if (security.authenticator) sopt.curve = transport::curve_server_options(security.keys, transport::kPublisherDomain);
  return sopt;
}

transport::SocketOptions publisher_options(const NodeConfig& cfg, const Security& security) {
  transport::SocketOptions sopt = subscriber_options(cfg, security);
  // The PUB's CURVE clients are subscribers.
  sopt.curve.zap_domain = std::string(transport::kSubscriberDomain);
  // A slow or stalled subscriber of the predictions costs at most pub_hwm queued messages;
  // past it ZeroMQ drops for that subscriber alone, and the node never blocks.
  sopt.send_high_water_mark = cfg.pub_hwm;
  return sopt;
}

}  // namespace

struct Node::Impl {
  NodeConfig cfg;
  ModelSide side;
  runtime::SubjectTracker tracker;
  runtime::RateLimitedLog log;
  // Before the sockets, which it outlives: a CURVE socket refuses everyone without it.
  transport::Context context;
  Security security;
  transport::Subscriber sub;
  transport::Publisher pub;
  transport::DecodeOptions decode_options;
  transport::PositionFrame positions;  ///< --units, --up
  std::string endpoint;
  std::string status_topic;
  google::protobuf::Timestamp start_wall;
  std::uint64_t handshake_failures_logged = 0, subscriber_handshake_failures_logged = 0;

  explicit Impl(const NodeConfig& config)
      : cfg(config),
        side(load_model_side(cfg)),
        tracker(*side.predictor, tracker_options(cfg, side), &side.library),
        log(std::chrono::milliseconds(static_cast<long>(cfg.log_period_s * 1000))),
        security(start_security(cfg, context)),
        sub(context, subscriber_options(cfg, security)),
        pub(context, cfg.name, publisher_options(cfg, security)),
        status_topic(transport::status_topic(cfg.name)),
        start_wall(transport::now_timestamp()) {
    tracker.set_adapter(side.adapter.get());
    decode_options.max_payload_bytes = cfg.max_message_bytes;
    positions.unit = cfg.units;
    positions.up_axis = cfg.up.empty() ? 0 : (cfg.up == "z" ? 2 : 1);
    for (const auto& e : cfg.sub) sub.connect(e);
    if (cfg.subjects.empty()) {
      for (const char* prefix : {"pose/", "skeleton/", "style/"}) sub.subscribe_prefix(prefix);
    } else {
      for (const auto& s : cfg.subjects) {
        sub.subscribe(transport::pose_topic(s));
        sub.subscribe(transport::skeleton_topic(s));
        sub.subscribe(transport::style_topic(s));
      }
    }
    // Sharded: the statuses of the other shards' nodes (on whichever --sub endpoints carry them)
    // say whether their subjects are served.
    if (cfg.shard_count > 1) sub.subscribe_prefix("status/");
    endpoint = pub.bind(cfg.pub);
    if (!cfg.endpoint_file.empty()) write_file_atomically(cfg.endpoint_file, endpoint + "\n");
    log_start();
  }

  void log_start() {
    if (cfg.quiet) return;
    const runtime::Predictor& predictor = *side.predictor;
    const int m = cfg.window > 0 ? cfg.window : predictor.window();
    runtime::log_line(LogLevel::kInfo,
                      "stylecast-node '" + cfg.name + "': model " + predictor.model_id() + " (" + cfg.model + ", " +
                          predictor.backend() + "), m " + std::to_string(m) + ", horizon " +
                          std::to_string(tracker.horizon()) + ", stride " + std::to_string(tracker.stride()) + ", " +
                          std::to_string(side.library.size()) + " preset(s)" +
                          (side.spread ? ", spread from " + std::to_string(side.spread->samples()) + " samples" : std::string()) +
                          "; publishing on " + endpoint +
                          ", subscribed to " + std::to_string(cfg.sub.size()) + " endpoint(s)" +
                          (cfg.shard_count > 1 ? ", shard " + std::to_string(cfg.shard_index) + "/" +
                                                     std::to_string(cfg.shard_count)
                                               : std::string()));
    if (security.authenticator) runtime::log_line(LogLevel::kInfo, security.description);
  }

  void publish_status(Clock::time_point now) {
    msgs::NodeStatus st = wire::status(tracker, now);
    st.mutable_header()->set_publisher_id(cfg.name);
    *st.mutable_start_time() = start_wall;
    if (security.authenticator) {
      msgs::AuthStatus& auth = *st.mutable_auth();
      auth = security.status;
      const auto publishers = security.authenticator->counts(transport::kPublisherDomain);
      const auto subscribers = security.authenticator->counts(transport::kSubscriberDomain);
      auth.set_publishers_accepted(publishers.accepted);
      auth.set_publishers_rejected(publishers.rejected);
      auth.set_subscribers_accepted(subscribers.accepted);
      auth.set_subscribers_rejected(subscribers.rejected);
      auth.set_publisher_handshake_failures(sub.handshake_failure_count());
      auth.set_subscriber_handshake_failures(pub.handshake_failure_count());
    }
    pub.stamp(status_topic, *st.mutable_header());
    *st.mutable_header()->mutable_capture_time() = st.header().publish_time();
    pub.publish(status_topic, st);
  }

  void flush_notices(Clock::time_point now) {
    for (const auto& n : tracker.take_notices()) {
      if (cfg.quiet && n.level == runtime::Notice::Level::kInfo) continue;
      log.log(n.level == runtime::Notice::Level::kInfo ? LogLevel::kInfo : LogLevel::kWarning, n.subject, n.key,
              n.text, now);
    }
    if (security.authenticator) log_curve_decisions(now);
    log_handshake_failures(now);
  }

  // Every refusal is logged (one line per key and domain per --log-period) with the key.
  void log_curve_decisions(Clock::time_point now) {
    for (const auto& d : security.authenticator->take_decisions()) {
      const std::string peer = d.domain == transport::kPublisherDomain ? "publisher" : "subscriber";
      if (d.accepted) {
        if (!cfg.quiet)
          log.log(LogLevel::kInfo, "", "curve-accepted:" + d.domain + ":" + d.public_key,
                  "CURVE: accepted " + peer + (d.name.empty() ? std::string() : " '" + d.name + "'") + " (key " +
                      d.public_key + ") from " + d.address,
                  now);
        continue;
      }
      security.status.set_last_rejected_key(d.public_key);
      security.status.set_last_rejected_address(d.address);
      security.status.set_last_rejected_reason(d.reason);
      log.log(LogLevel::kWarning, "", "curve-rejected:" + d.domain + ":" + d.public_key,
              "CURVE: rejected " + peer + " key " + (d.public_key.empty() ? "(none)" : d.public_key) + " from " +
                  d.address + " (ZAP domain " + d.domain + "): " + d.reason,
              now);
    }
  }

  void log_handshake_failures(Clock::time_point now) {
    // Handshakes with the publishers (CURVE on one side only, a refused key): libzmq says nothing.
    if (sub.handshake_failure_count() > handshake_failures_logged) {
      handshake_failures_logged = sub.handshake_failure_count();
      if (const auto failure = sub.last_handshake_failure())
        log.log(LogLevel::kWarning, "", "handshake:" + failure->endpoint,
                "handshake with publisher " + failure->endpoint + " failed: " + failure->reason +
                    "; retrying with back-off",
                now);
    }
    // Subscribers that failed theirs (no CURVE, PLAIN, a forged key, not ZMTP): dropped by libzmq.
    // libzmq names the endpoint they connected to (ours), not their address.
    if (pub.handshake_failure_count() > subscriber_handshake_failures_logged) {
      subscriber_handshake_failures_logged = pub.handshake_failure_count();
      if (const auto failure = pub.last_handshake_failure())
        log.log(LogLevel::kWarning, "", "subscriber-handshake:" + failure->endpoint,
                "a subscriber's handshake on " + failure->endpoint + " failed: " + failure->reason + " (" +
                    std::to_string(subscriber_handshake_failures_logged) + " so far)",
                now);
    }
  }

  void handle(const transport::Multipart& frames, Clock::time_point now) {
    auto decoded = transport::decode(frames, decode_options);
    if (!decoded) {
      wire::feed(tracker, decoded.error(), now);
      return;
    }
    try {
      wire::feed(tracker, *decoded, now);
    } catch (const std::exception& e) {  // a bug, not bad input: report, keep serving
      log.log(LogLevel::kError, "", "internal", std::string("internal error on a message: ") + e.what(), now);
    }
  }

  void publish_due_windows() {
    for (const auto& w : tracker.compute_due()) {
      const std::string topic = transport::prediction_topic(w.subject);
      msgs::PredictedWindow window;
      try {
        window = wire::window(w, positions);
      } catch (const std::exception& e) {  // a bug, not bad input: report, keep serving
        log.log(LogLevel::kError, w.subject, "internal", std::string("cannot write the window: ") + e.what(),
                Clock::now());
        continue;
      }
      pub.stamp(topic, *window.mutable_header());
      const auto done = Clock::now();
      const auto latency = std::max<Clock::duration>(done - w.last_receive, Clock::duration::zero());
      *window.mutable_compute_latency() =
          transport::to_duration(std::chrono::duration_cast<std::chrono::nanoseconds>(latency));
      try {
        pub.publish(topic, window);
        tracker.record_published(w.subject, std::chrono::duration_cast<std::chrono::nanoseconds>(latency), done);
      } catch (const std::exception& e) {
        log.log(LogLevel::kError, w.subject, "publish", std::string("cannot publish: ") + e.what(), done);
      }
    }
  }

  void log_stop() {
    if (cfg.quiet) return;
    std::uint64_t frames = 0, windows = 0;
    for (const auto& [id, s] : tracker.subjects()) {
      frames += s.frames_in;
      windows += s.windows_out;
    }
    runtime::log_line(LogLevel::kInfo, "stopping: " + std::to_string(tracker.subjects().size()) + " subject(s), " +
                                           std::to_string(frames) + " frames in, " + std::to_string(windows) +
                                           " windows out; last status published");
  }
};

Node::Node(const NodeConfig& config) : impl_(std::make_unique<Impl>(config)) {}
Node::~Node() = default;

const std::string& Node::endpoint() const { return impl_->endpoint; }

void Node::run(const std::atomic<bool>& stop) {
  Impl& n = *impl_;
  const auto status_period =
      std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(n.cfg.status_period_s));
  auto next_status = Clock::now() + status_period;
  while (!stop.load()) {
    auto now = Clock::now();
    const auto wait = std::clamp(std::chrono::duration_cast<std::chrono::milliseconds>(next_status - now),
                                 std::chrono::milliseconds(0), std::chrono::milliseconds(20));
    if (auto received = n.sub.receive_raw(wait)) {
      n.handle(*received, Clock::now());
      // Everything queued first: windows are computed once for the newest frames.
      for (int i = 0; i < 100000; ++i) {
        auto more = n.sub.receive_raw(std::chrono::milliseconds(0));
        if (!more) break;
        n.handle(*more, Clock::now());
      }
    }
    n.publish_due_windows();
    // The style clips taken at the frames just served, encoded now that their windows are out
    // (SubjectTracker: each applies from the next window): a refresh never delays a window.
    n.tracker.encode_deferred_styles();
    now = Clock::now();
    if (now >= next_status) {
      for (const auto& subject : n.tracker.expire(now)) n.pub.forget(transport::prediction_topic(subject));
      n.publish_status(now);
      next_status = now + status_period;
    }
    n.flush_notices(now);
  }
  const auto now = Clock::now();
  n.flush_notices(now);
  n.publish_status(now);
  n.log_stop();
  // The last status goes out when the context ends (with the Node), which waits for the queued
  // messages up to this long: no longer than needed, never for a gone peer.
  n.pub.set_linger(std::chrono::milliseconds(500));
}

}  // namespace stylecast::node
