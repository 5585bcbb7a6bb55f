#pragma once
// The node's per-subject MDP state and the rules that keep it, free of sockets and of the wire:
// inputs.hpp's skeletons, poses and style requests go in (with the time they were received),
// windows due for prediction and counted rejections come out. The node's wire edge
// (node/wire.hpp) converts messages to and from these. Unit-testable with a fake Predictor.
//
// Rules, per subject (pose/<s>, skeleton/<s>, style/<s> name the subject):
//  - Skeleton: the model's (Predictor::check_skeleton), or one the model's can be driven from
//    (kinematics/retarget.hpp: joints matched by name across the common conventions, units
//    and up axis from the message): then the subject's poses and demonstrations are
//    retargeted onto the model's skeleton and its windows back onto the subject's, and the
//    map is said once (notice "retargeted"). Another frame time (1/16 to 4 times the
//    model's) is resampled: the model's frames interpolated between the stream's (slerp, frames
//    placed by their index) and the windows sampled back at the stream's rate, spanning the
//    horizon's time (notice "resampled"). Else rejected SKELETON_MISMATCH, naming the joints
//    the map could not cover or the frame time, counted once per (publisher, sequence):
//    latched re-sends of the same message are ignored. A new accepted skeleton or frame time
//    resets the history.
//  - PoseFrame: needs the subject's accepted skeleton (UNKNOWN_SKELETON; SKELETON_MISMATCH
//    when it names the rejected one); before the first skeleton, up to pending_frames wait
//    for it. Layout and values checked (pose_from_msg reasons).
//    frame_index against the last accepted one: frame_order.hpp's rules (DUPLICATE and
//    OUT_OF_ORDER dropped, a restart or a long gap resets the history, a short gap bridged by
//    interpolation and counted).
//  - StyleDemo (acted on once per (publisher, sequence)): a demonstration is checked
//    (subject's skeleton, >= demo_min frames) and encoded into b once; a preset is looked up
//    in the style library; clear returns to HISTORY. The new style applies from the next
//    window. With a StyleAdapter, a demonstration is adapted to off this thread and the
//    subject keeps its previous style until the adapted one is ready (at most max_adapted
//    subjects and max_adapted_bytes; beyond, b alone at once, counted as refused). A
//    demonstration that arrives before the subject's skeleton waits for it.
//  - HISTORY style: b is encoded from the subject's own last demo_length frames, refreshed
//    when (frame_index + phase) crosses a multiple of history_style_refresh, phase a hash of
//    the subject id: deterministic (two nodes on one stream agree) and staggered across
//    subjects (no burst of encodings on one frame). The clip is taken as that frame arrives;
//    its b applies from the windows after that frame's own (which keeps the b before), so
//    the encoding need not delay a window: encode_deferred_styles() does it once the window
//    is out, or the next window does, and a node that falls behind encodes the same frames.
//    Encoded at once when a window is due without any b.
//  - Spread (TrackerOptions::spread): every window is rolled out again under the calibration's
//    K styles (in the same batch), each sample brought onto the subject's skeleton and rate as
//    the window is, and sigma per joint and frame computed from their positions.
//  - Windows: after stride accepted frames (bridged frames count) a window is due; when
//    several fell due since the last computed one, only the newest is computed and the rest
//    are counted as skipped.
//  - Timeout: a subject without a pose frame for subject_timeout (without any message, if it
//    never sent a pose) is dropped by expire(), its final counters kept for the status.
//  - Limits (subject ids and payloads are chosen by whoever publishes): at most max_subjects
//    subjects at once; a message naming one more is not examined, counted SUBJECT_LIMIT
//    (unattributed, one counter whatever the id) and logged rate-limited, until expire()
//    frees a slot. Messages held for a skeleton (pending poses and demonstrations) share one
//    budget of max_pending_bytes; beyond it they are rejected UNKNOWN_SKELETON at once.
// A subject's bad input never touches another subject's state.
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/kinematics/retarget.hpp"
#include "stylecast/runtime/frame_order.hpp"
#include "stylecast/runtime/inputs.hpp"
#include "stylecast/model/spread_calibration.hpp"
#include "stylecast/runtime/predictor.hpp"
#include "stylecast/runtime/status_figures.hpp"
#include "stylecast/runtime/style_adapter.hpp"
#include "stylecast/runtime/style_library.hpp"

namespace stylecast::runtime {


struct TrackerOptions {
  int window = 0;          ///< m: frames a window covers at least (0: the model's window)
  int stride = 0;          ///< K: a window every K accepted frames (0: every m frames)
  int horizon = 0;         ///< model frames rolled out per PredictedWindow (0: m; at least m); a
                           ///< resampled stream's window spans their time at its own rate
  int max_bridge_frames = 5;   ///< longest gap (missing frames) bridged by interpolation
  int restart_frames = 30;     ///< a frame_index this far back means the stream restarted
  std::chrono::milliseconds subject_timeout{5000};
  int history_style_refresh = 30;  ///< frames between re-encodings of b in HISTORY mode
  std::size_t dropped_kept = 16;   ///< dropped subjects whose final counters are kept
  /// Pose frames kept while the subject's first skeleton is on its way (slow joiner: the
  /// latched skeleton arrives up to a latch period after the first frames); replayed once it
  /// is accepted. Beyond this, the oldest are rejected UNKNOWN_SKELETON.
  std::size_t pending_frames = 64;
  /// Subjects tracked at once (dropped subjects free their slot); >= 1.
  std::size_t max_subjects = 1024;
  /// Serialized bytes of the messages held for skeletons, all subjects together.
  std::size_t max_pending_bytes = std::size_t{32} << 20;
  /// Subjects holding an adapted decoder at once, and their memory (StyleAdapter::adapted_bytes
  /// each); a demonstration beyond either is served with b alone, counted as refused.
  std::size_t max_adapted = 32;
  std::size_t max_adapted_bytes = std::size_t{64} << 20;
  /// Sharding: only subjects with shard_of(id, shard_count) == shard_index are tracked; the
  /// messages of the others are counted and dropped before any state is kept for them.
  std::uint32_t shard_index = 0;
  std::uint32_t shard_count = 1;
  /// A shard counts as served while a NodeStatus of its node (same shard_count, that
  /// shard_index) arrived within this; the other shards' subjects seen since then without
  /// one are reported unserved (NodeStatus.unserved_subjects).
  std::chrono::milliseconds shard_peer_timeout{500};
  /// For streams on another skeleton: model joint -> stream joint, overriding or completing
  /// the match by name (kinematics::match_joints; node --joint-map).
  std::map<std::string, std::string> joint_map;
  /// A per-joint spread with every window (runtime/spread.hpp, node --spread): each window
  /// rolled out again under the calibration's K styles. Null: none.
  std::shared_ptr<const model::SpreadCalibration> spread;
};

/// The shard (0 .. count-1) of a subject id: FNV-1a 64 of the id modulo count, the same on
/// every machine, so that N nodes with --shard 0/N .. N-1/N serve each subject exactly once.
std::uint32_t shard_of(std::string_view subject_id, std::uint32_t count);

/// What is kept per subject.
struct SubjectState {
  std::string id;
  // Skeleton
  std::optional<kinematics::Skeleton> skeleton;
  /// For a skeleton other than the model's: the subject's poses onto the model's skeleton, and
  /// the model's predictions back onto the subject's. Null: the model's own skeleton.
  std::shared_ptr<const kinematics::Retargeter> to_model, to_subject;
  std::uint64_t skeleton_id = 0;  ///< the accepted skeleton's stable_id
  std::string mapping;            ///< its joint map and resampling, as said (empty: the model's own)
  int joint_count = 0;
  std::string skeleton_publisher;
  std::uint64_t skeleton_sequence = 0;
  std::uint64_t rejected_skeleton_id = 0;  ///< a skeleton rejected as not the model's
  std::string rejected_skeleton_key;       ///< publisher/sequence of that rejection
  // Poses
  std::deque<Eigen::VectorXd> recent;  ///< last max(history, demo_length) frames on the model's skeleton and at its rate
  /// A stream at another frame rate than the model's: its frame time (0: the model's rate), the
  /// stream and model frames since the history began, and its newest frame on the model's skeleton.
  /// The resampling's phase: the stream and model frame counts where the model's frames were
  /// last aligned with the stream's (the history's start, or its last cut).
  double stream_frame_time_s = 0;
  std::uint64_t stream_frames = 0, model_frames = 0;
  std::uint64_t phase_stream_frames = 0, phase_model_frames = 0;
  Eigen::VectorXd last_model_pose;
  Eigen::VectorXd last_pose;  ///< retargeted or resampled subjects: the newest accepted pose as it came (gap bridging)
  std::unique_ptr<PredictorState> policy;
  std::optional<std::uint64_t> last_frame_index;
  std::uint64_t first_frame_index = 0;  ///< first accepted (0: none yet)
  std::uint64_t reported_last_index = 0;
  std::uint64_t last_sequence = 0;
  std::string last_publisher;
  std::chrono::system_clock::time_point last_capture_time{};
  Clock::time_point last_receive{};
  Clock::time_point last_activity{};
  bool seen_pose = false;
  // Style
  StyleInUse style;
  std::string style_request_key;  ///< publisher/sequence of the last StyleDemo acted on
  std::optional<StyleInput> pending_demo;  ///< waiting for the skeleton
  std::deque<PoseInput> pending_poses;    ///< waiting for the first skeleton
  std::size_t pending_bytes = 0;  ///< wire size of pending_poses and pending_demo
  StyleInUse adapting;  ///< the demonstration being adapted to (request_sequence 0: none)
  std::string adapting_key;  ///< its publisher/sequence
  long frames_since_style_encode = 0;
  std::int64_t style_epoch = -1;  ///< refresh period of the last HISTORY clip taken
  kinematics::PoseSequence style_clip;  ///< that clip, on the model's skeleton
  bool style_clip_due = false;    ///< taken and not yet encoded
  std::uint64_t style_clip_frame = 0;  ///< the frame index it was taken at
  std::uint64_t style_phase = 0;
  // Windows
  int frames_since_window = 0;
  int windows_due = 0;
  // Counters
  std::uint64_t frames_in = 0, windows_out = 0, gaps_bridged = 0, frames_bridged = 0, history_resets = 0,
                windows_skipped = 0;
  std::map<RejectReason, ReasonCount> rejected;
  LatencyWindow latency;

  /// The counters and style as they stand, for the status.
  SubjectSummary summary(Clock::time_point now) const;
};

/// Something the log should say: a rejection or a noteworthy event of one subject.
struct Notice {
  enum class Level { kInfo, kWarning };
  Level level = Level::kWarning;
  std::string subject;  ///< empty: not attributed
  std::string key;      ///< for rate limiting: the reason ("non_finite", "gap_bridged", ...)
  std::string text;
};

/// A window ready to publish: the predicted poses and what the message says about them.
struct ComputedWindow {
  std::string subject;
  const kinematics::Skeleton* skeleton = nullptr;  ///< the subject's (valid until its next message)
  std::uint64_t skeleton_id = 0;                   ///< its stable_id
  kinematics::PoseSequence poses;                  ///< horizon x pose_dim, world frame
  std::uint64_t first_frame_index = 0;             ///< the frame after the last observed one
  double frame_time_s = 0;
  std::chrono::system_clock::time_point capture_time{};  ///< of the last observed frame
  std::string model_id;
  StyleInUse style;
  Clock::time_point last_receive;  ///< receipt of the last observed frame (for compute_latency)
  /// sigma of every joint of every frame (frames x joints, the skeleton's length unit), with
  /// TrackerOptions::spread; empty without.
  Eigen::MatrixXd spread;
};

/// What a status says about the shard group (TrackerOptions::shard_count > 1).
struct ShardReport {
  std::uint32_t peer_shards_heard = 0;
  std::uint64_t unserved_subject_count = 0;
  std::vector<std::string> unserved_subjects;  ///< the first kMaxUnservedListed
};

class SubjectTracker {
 public:
  /// `predictor` and `library` (may be null) must outlive the tracker.
  SubjectTracker(const Predictor& predictor, TrackerOptions options, const StyleLibrary* library = nullptr);

  /// Demonstrations are adapted to by `adapter` (may be null: b alone, applied at once). The
  /// subject keeps its style until the adaptation is done; compute_due() switches it at the
  /// next window. `adapter` must outlive the tracker.
  void set_adapter(StyleAdapter* adapter) { adapter_ = adapter; }

  void on_skeleton(const SkeletonInput& input, Clock::time_point now);
  void on_pose(const PoseInput& input, Clock::time_point now);
  void on_style(const StyleInput& input, Clock::time_point now);
  /// A message that could not be decoded: counted on `subject` when the message named one
  /// (`where` names the message, e.g. its topic), else unattributed.
  void on_rejected(const std::string& subject, const std::string& where, const Rejection& rejection,
                   Clock::time_point now);
  /// The status of another node: with sharding on, a peer of the same shard_count is heard
  /// (its shard counts as served); any other status is ignored.
  void on_peer_status(const PeerStatus& peer, Clock::time_point now);

  /// Drops subjects silent for longer than the timeout; returns their ids.
  std::vector<std::string> expire(Clock::time_point now);

  /// Subjects with a window due.
  std::vector<std::string> due_subjects() const;
  /// Computes the due windows of all subjects (batched through Predictor::rollout_batch).
  /// A subject whose computation throws is counted and skipped; the others are served.
  std::vector<ComputedWindow> compute_due();
  /// Encodes the HISTORY clips taken at the frames whose windows went out with the b before
  /// (the node calls it after publishing, off the receive-to-publish path). Skipping it changes
  /// no window: the next window encodes what is left.
  void encode_deferred_styles();
  /// Records that a window was published (latency since the frame's receipt).
  void record_published(const std::string& subject, std::chrono::nanoseconds latency, Clock::time_point now);

  /// Log lines since the last call.
  std::vector<Notice> take_notices();

  const std::map<std::string, SubjectState>& subjects() const { return subjects_; }
  const SubjectState* find(const std::string& subject) const;
  const std::map<RejectReason, ReasonCount>& unattributed() const { return unattributed_; }
  /// The final counters of the last dropped subjects (TrackerOptions::dropped_kept).
  const std::deque<SubjectSummary>& dropped() const { return dropped_; }
  std::uint64_t subjects_dropped() const { return subjects_dropped_; }
  /// Messages not examined because they named a subject beyond max_subjects.
  std::uint64_t subjects_refused() const;
  /// Messages of subjects in other shards (TrackerOptions::shard_count), ignored.
  std::uint64_t other_shard_messages() const { return other_shard_messages_; }
  /// Serialized bytes now held for skeletons (pending poses and demonstrations).
  std::size_t pending_bytes() const { return pending_bytes_; }
  /// Compute latencies of every subject's recent windows.
  const LatencyWindow& latency() const { return all_latency_; }
  std::uint64_t adaptations_done() const { return adaptations_done_; }
  std::uint64_t adaptations_refused() const { return adaptations_refused_; }
  /// Subjects holding an adapted decoder now, and their memory.
  std::uint32_t adapted_subjects() const;
  std::size_t adapted_bytes() const;
  std::string model_id() const;
  /// The shard group as heard by `now`.
  ShardReport shards(Clock::time_point now) const;
  /// Unserved subjects named in a status (all are counted).
  static constexpr std::size_t kMaxUnservedListed = 64;

  int horizon() const { return horizon_; }
  int stride() const { return stride_; }
  const TrackerOptions& options() const { return options_; }

 private:
  /// The subject's state, created if there is room; nullptr (and the message counted
  /// SUBJECT_LIMIT) when a new subject would exceed max_subjects. `what` names the message.
  SubjectState* subject(const std::string& id, Clock::time_point now, const std::string& what);
  /// Keeps a message for the subject's skeleton within max_pending_bytes; false when over it.
  bool hold_pose(SubjectState& s, const PoseInput& input);
  bool hold_demo(SubjectState& s, const StyleInput& input);
  std::deque<PoseInput> take_pending_poses(SubjectState& s);
  void reject(SubjectState& s, RejectReason reason, const std::string& text);
  /// True for decoded values of the subject's joint count; otherwise rejected (with their own
  /// reason, or SIZE_MISMATCH naming the message `where` and its joint-count `field`).
  template <typename T>
  bool readable(SubjectState& s, const Result<T, Rejection>& values, std::uint32_t joint_count,
                const std::string& where, const char* field);
  void notice(const SubjectState& s, const std::string& key, const std::string& text,
              Notice::Level level = Notice::Level::kInfo);
  void reset_history(SubjectState& s, const std::string& why);
  void accept_pose(SubjectState& s, const Eigen::VectorXd& pose);
  void observe_model_frame(SubjectState& s, Eigen::VectorXd pose);
  /// A rollout (the model's frames after its newest) at a resampled stream's rate: the stream's
  /// frames after its newest that the rollout's span covers.
  kinematics::PoseSequence at_stream_rate(const SubjectState& s, const kinematics::PoseSequence& rollout) const;
  void apply_style(SubjectState& s, const StyleInput& input);
  /// `defer`: keep the b before when the clip was taken at the subject's last frame (whose
  /// window is being computed) and there is one.
  void refresh_history_style(SubjectState& s, bool defer);
  void take_history_style_clip(SubjectState& s);
  /// Switches the subjects whose adaptation finished (compute_due, at a window boundary).
  void apply_adaptations();

  const Predictor& predictor_;
  TrackerOptions options_;
  const StyleLibrary* library_;
  StyleAdapter* adapter_ = nullptr;
  std::uint64_t adaptations_done_ = 0, adaptations_refused_ = 0;
  FrameOrderRules frame_rules_;
  int stride_, horizon_;
  double cut_distance_;  ///< a root step longer than this between two stream frames is a cut (model's units)
  std::size_t keep_frames_;
  std::map<std::string, SubjectState> subjects_;
  std::map<RejectReason, ReasonCount> unattributed_;
  std::deque<SubjectSummary> dropped_;
  std::uint64_t subjects_dropped_ = 0;
  std::uint64_t other_shard_messages_ = 0;
  // Subjects of the other shards, last seen (at most max_subjects, forgotten after the
  // subject timeout), and when each shard's node was last heard.
  std::map<std::string, Clock::time_point, std::less<>> other_shard_subjects_;
  std::vector<std::optional<Clock::time_point>> shard_heard_;
  std::size_t pending_bytes_ = 0;
  LatencyWindow all_latency_;
  std::vector<Notice> notices_;
};

}  // namespace stylecast::runtime
