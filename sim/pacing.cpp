#include "pacing.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

namespace stylecast::sim {
namespace {

bool positive_finite(double value) { return std::isfinite(value) && value > 0.0; }

SteadyClock::duration nanoseconds_to_duration(double nanos) {
  return std::chrono::duration_cast<SteadyClock::duration>(std::chrono::nanoseconds(std::llround(nanos)));
}

}  // namespace

FramePacer::FramePacer(SteadyClock::time_point origin, double frame_time_s, double rate)
    : anchor_(origin), rate_(rate) {
  if (!positive_finite(frame_time_s))
    throw std::invalid_argument("frame time " + std::to_string(frame_time_s) + " s: must be > 0");
  if (!positive_finite(rate)) throw std::invalid_argument("rate " + std::to_string(rate) + ": must be > 0");
  period_ns_ = frame_time_s * 1e9 / rate;
}

SteadyClock::time_point FramePacer::deadline(std::uint64_t frame) const {
  // One multiplication from the anchor: the error of frame n is a rounding of n * period,
  // not n roundings.
  return anchor_ + nanoseconds_to_duration(static_cast<double>(frame - anchor_frame_) * period_ns_);
}

std::uint64_t FramePacer::first_frame_at_or_after(SteadyClock::time_point time) const {
  if (time <= anchor_) return anchor_frame_;
  const double since_ns = std::chrono::duration<double, std::nano>(time - anchor_).count();
  std::uint64_t frame = anchor_frame_ + static_cast<std::uint64_t>(std::ceil(since_ns / period_ns_));
  // The division and deadline()'s rounding may disagree by one at exact multiples: settle
  // it on deadline() itself, which is what the replay loop compares.
  while (frame > anchor_frame_ && deadline(frame - 1) >= time) --frame;
  while (deadline(frame) < time) ++frame;
  return frame;
}

double FramePacer::frame_position(SteadyClock::time_point time) const {
  return static_cast<double>(anchor_frame_) +
         std::chrono::duration<double, std::nano>(time - anchor_).count() / period_ns_;
}

void FramePacer::change_frame_time(std::uint64_t frame, double new_frame_time_s) {
  if (!positive_finite(new_frame_time_s))
    throw std::invalid_argument("frame time " + std::to_string(new_frame_time_s) + " s: must be > 0");
  anchor_ = deadline(frame);
  anchor_frame_ = frame;
  period_ns_ = new_frame_time_s * 1e9 / rate_;
}

SteadyClock::time_point event_deadline(SteadyClock::time_point origin, double at_s, double rate) {
  return origin + nanoseconds_to_duration(at_s * 1e9 / rate);
}

}  // namespace stylecast::sim
