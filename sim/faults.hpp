#pragma once
// Fault injection for replayed pose streams: what a real capture rig and network do to a
// stream (lose, repeat, reorder, delay and corrupt frames; freeze), on purpose, seeded and
// counted, so that a test can check that every injected fault is visible downstream.
//
// What each fault looks like to a subscriber of pose/<subject>:
//   drop       the frame is stamped but never sent: a gap in header.sequence and frame_index
//   duplicate  sent twice: the same header.sequence again
//   reorder    sent after its successor: a sequence one lower than the previous one
//   jitter     sent late by up to jitter_ms: publish_time - capture_time grows (never reorders:
//              a subject's messages keep their order)
//   nan        a NaN in the frame: decode fails with DecodeError::kNonFinite; with nan_burst N
//              each strike spoils the same value in the subject's next N frames (a sensor
//              glitch, not one bad sample), each counted as one nan
//   truncate   the payload cut short: decode fails (kUnparsable, or kSizeMismatch/kMissingField
//              when the cut falls between fields)
//   garbage    the payload replaced by random bytes: decode fails with kUnparsable
//   pause      every subject freezes for pause_for_s: no frames, then the stream resumes at
//              the wall-clock frame; frame_index and capture_time jump, sequence does not
//
// At most one of drop, nan, truncate, garbage applies to a frame. duplicate and reorder apply
// to intact frames only, so every count maps onto one observable effect.
#include <array>
#include <chrono>
#include <cstdint>
#include <map>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "pacing.hpp"
#include "stylecast/msgs/pose.pb.h"
#include "stylecast/transport/codec.hpp"

namespace stylecast::sim {

/// Fault rates (probabilities per frame) and sizes. All off by default.
struct FaultOptions {
  double drop_p = 0.0;
  double duplicate_p = 0.0;
  double reorder_p = 0.0;
  double nan_p = 0.0;
  double truncate_p = 0.0;
  double garbage_p = 0.0;
  /// Consecutive frames of a subject a NaN strike spoils (>= 1); drops still win on them.
  int nan_burst = 1;
  /// Each frame is delayed by a uniform random 0..jitter_ms.
  double jitter_ms = 0.0;
  /// The rig freezes for pause_for_s every pause_every_s (0: never).
  double pause_every_s = 0.0;
  double pause_for_s = 0.0;
  std::uint64_t seed = 1;

  /// Throws std::invalid_argument naming the option (as its command-line flag) when a
  /// probability is outside [0, 1], a size is negative, or a pause is set half or does not
  /// leave time between pauses (pause_for_s >= pause_every_s).
  void validate() const;
};

enum class Fault : std::uint8_t {
  kDrop,
  kDuplicate,
  kReorder,
  kJitter,
  kNan,
  kTruncate,
  kGarbage,
  kPause,    ///< one per freeze of the rig
  kSkipped,  ///< frames not produced during freezes (per subject)
};

inline constexpr std::array<Fault, 9> kAllFaults = {Fault::kDrop,     Fault::kDuplicate, Fault::kReorder,
                                                    Fault::kJitter,   Fault::kNan,       Fault::kTruncate,
                                                    Fault::kGarbage,  Fault::kPause,     Fault::kSkipped};

/// "drop", "duplicate", "reorder", "jitter", "nan", "truncate", "garbage", "pause", "skipped"
/// (stable: the keys of the summary JSON and the fault log).
std::string_view to_string(Fault fault);

/// How many of each fault were injected.
class FaultCounts {
 public:
  void add(Fault fault, std::uint64_t n = 1) { counts_[static_cast<std::size_t>(fault)] += n; }
  std::uint64_t operator[](Fault fault) const { return counts_[static_cast<std::size_t>(fault)]; }
  /// "drop 3, duplicate 1, reorder 0, ..." with every fault, for status and summary lines.
  std::string to_text() const;

 private:
  std::array<std::uint64_t, kAllFaults.size()> counts_{};
};

/// One injected fault, for the fault log (--fault-log).
struct FaultRecord {
  Fault fault = Fault::kDrop;
  SteadyClock::time_point when;  ///< the frame's deadline (the start of a pause)
  std::string subject;           ///< empty for kPause: every subject freezes
  std::uint64_t sequence = 0;    ///< header.sequence of the frame; 0 for kPause, kSkipped
  std::uint64_t frame_index = 0; ///< PoseFrame.frame_index; for kSkipped the first skipped frame
  std::uint64_t frames = 1;      ///< kSkipped: how many frames were skipped
  std::string detail;            ///< e.g. "rotations_wxyz[17]" for kNan, "1.5 s" for kPause
};

/// When the rig is frozen: [origin + k E, origin + k E + F) for k = 1, 2, ... (E =
/// pause_every_s, F = pause_for_s): the stream runs E seconds, then freezes F seconds.
class PauseSchedule {
 public:
  struct Window {
    std::uint64_t index = 0;  ///< k
    SteadyClock::time_point start;
    SteadyClock::time_point end;
  };

  PauseSchedule() = default;  ///< never pauses
  /// @pre 0 < for_s < every_s, or both 0 (never pauses).
  PauseSchedule(SteadyClock::time_point origin, double every_s, double for_s);

  bool enabled() const { return every_ns_ > 0; }
  /// The pause containing `time`, nullopt when the rig runs at `time`.
  std::optional<Window> window_at(SteadyClock::time_point time) const;

 private:
  SteadyClock::time_point origin_;
  std::int64_t every_ns_ = 0;
  std::int64_t for_ns_ = 0;
};

/// Applies the per-frame faults to the pose frames of every subject and keeps the messages
/// until they are due. Frames come in stamped (Publisher::stamp: a dropped frame has used
/// its sequence number, which is what makes the drop visible); messages go out encoded, with
/// header.publish_time set when they are taken. Not thread-safe.
class FaultyPoseOutbox {
 public:
  explicit FaultyPoseOutbox(const FaultOptions& options);

  /// One frame on `topic` (pose/<subject>), due at `deadline`.
  void submit(const std::string& topic, msgs::PoseFrame frame, SteadyClock::time_point deadline);

  /// The topic's stream ended: a frame held back for a swap goes out unswapped (and is not
  /// counted as reordered).
  void flush(const std::string& topic);

  /// The messages due by `now`, in the order to send them.
  std::vector<transport::Multipart> take_due(SteadyClock::time_point now);

  /// When take_due will next return something (time_point::max() when nothing is queued).
  SteadyClock::time_point next_due() const;
  bool empty() const { return queue_.empty(); }

  /// Counts a fault injected outside the outbox (pauses) and logs it.
  void record(FaultRecord record);

  const FaultCounts& counts() const { return counts_; }
  /// Messages taken so far (duplicates included).
  std::uint64_t messages_out() const { return messages_out_; }
  /// The records since the last call, in injection order.
  std::vector<FaultRecord> take_records();

 private:
  enum class Corruption : std::uint8_t { kNone, kTruncate, kGarbage };  // NaN is applied on submit

  struct Pending {
    std::string topic;
    msgs::PoseFrame frame;
    Corruption corruption = Corruption::kNone;
    double truncate_fraction = 0.0;  ///< payload keeps floor(fraction * size) bytes
    std::string garbage;
    bool send_twice = false;  ///< duplicate of a frame held for a swap
  };

  bool chance(Fault fault, double p);
  void enqueue(Pending pending, SteadyClock::time_point send_at);
  void note(Fault fault, const std::string& topic, const msgs::PoseFrame& frame, SteadyClock::time_point when,
            std::string detail = {});

  FaultOptions options_;
  // One engine per fault kind, each drawn the same number of times per frame, so that
  // turning one fault on or off does not change where the others strike.
  std::array<std::mt19937_64, kAllFaults.size()> engines_;
  std::multimap<SteadyClock::time_point, Pending> queue_;  // equal times keep insertion order
  std::map<std::string, SteadyClock::time_point> last_send_at_;
  std::map<std::string, std::pair<Pending, SteadyClock::time_point>> held_;  // reorder: frame and deadline
  struct NanBurst {
    int left = 0;   ///< frames of the topic still to spoil
    int slot = 0;   ///< the value they spoil: the strike's (a stuck sensor value)
  };
  std::map<std::string, NanBurst> nan_bursts_;
  FaultCounts counts_;
  std::vector<FaultRecord> records_;
  std::uint64_t messages_out_ = 0;
};

}  // namespace stylecast::sim
