#pragma once
// Frame deadlines of a replayed stream, on absolute steady-clock time.
//
// Frame n of a stream is due at origin + n * frame_time_s / rate. Every deadline is computed
// from the origin, never by adding up sleeps or intervals, so rounding and scheduling delays
// cannot accumulate: a frame sent late does not delay the next one, and after an hour the
// frame index still matches the wall clock to within a frame.
#include <chrono>
#include <cstdint>

namespace stylecast::sim {

using SteadyClock = std::chrono::steady_clock;

/// The deadlines of one stream. A stream may change its frame time (a playlist whose takes
/// differ): the change keeps the deadline of the frame where it happens and re-anchors there.
class FramePacer {
 public:
  /// Frame 0 is due at `origin`. Throws std::invalid_argument unless frame_time_s > 0 and
  /// rate > 0 (both finite).
  FramePacer(SteadyClock::time_point origin, double frame_time_s, double rate);

  /// When frame `frame` is due. @pre frame >= anchor_frame() (frames before a frame-time
  /// change are not addressable any more).
  SteadyClock::time_point deadline(std::uint64_t frame) const;

  /// The first frame (>= anchor_frame()) whose deadline is at or after `time`: where a stream
  /// resumes after a pause that ended at `time`.
  std::uint64_t first_frame_at_or_after(SteadyClock::time_point time) const;

  /// Frame index as a real number at `time` ((time - origin) / period, from the anchor):
  /// for measuring how far a stream is from the wall clock.
  double frame_position(SteadyClock::time_point time) const;

  /// From frame `frame` on (its deadline unchanged), frames follow every new_frame_time_s / rate.
  /// @pre frame >= anchor_frame(). Throws std::invalid_argument unless new_frame_time_s > 0.
  void change_frame_time(std::uint64_t frame, double new_frame_time_s);

  /// Wall-clock seconds between frames: frame_time_s / rate.
  double period_s() const { return period_ns_ * 1e-9; }
  std::uint64_t anchor_frame() const { return anchor_frame_; }
  double rate() const { return rate_; }

 private:
  SteadyClock::time_point anchor_;  // deadline of anchor_frame_
  std::uint64_t anchor_frame_ = 0;
  double rate_;
  double period_ns_;
};

/// Deadline of an event at stream time `at_s` (seconds of motion, so scaled by the rate like
/// the frames): origin + at_s / rate.
SteadyClock::time_point event_deadline(SteadyClock::time_point origin, double at_s, double rate);

}  // namespace stylecast::sim
