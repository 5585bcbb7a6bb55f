#pragma once
// The frame-order rules of a subject's pose stream (subject_tracker.hpp applies them): where a
// new frame stands against the last accepted one, by its frame_index and the publisher's
// header.sequence, and how a short gap is filled.
//
//   frame_index against the last accepted one:
//     equal                          duplicate, dropped
//     lower, header.sequence == 1 after a higher one, or lower by more than
//     restart_frames                 the stream restarted: history reset, accepted
//     lower otherwise                out of order, dropped
//     higher by 1                    the next frame
//     higher by 2..max_bridge+1      the missing frames are bridged (kinematics::interpolate_pose)
//     higher by more                 history reset, accepted as the first frame
#include <cstdint>
#include <optional>

namespace stylecast::runtime {

struct FrameOrderRules {
  int max_bridge_frames = 5;  ///< longest gap (missing frames) bridged by interpolation
  int restart_frames = 30;    ///< a frame_index this far back means the stream restarted
};

/// The last accepted frame of a stream.
struct AcceptedFrame {
  std::uint64_t frame_index = 0;
  std::uint64_t sequence = 0;  ///< header.sequence (0: the publisher does not number)
};

enum class FrameVerdict {
  kFirst,       ///< nothing accepted yet
  kNext,        ///< the frame after the last
  kBridged,     ///< after a gap of `missing` frames, short enough to interpolate
  kGapReset,    ///< after a gap too long to bridge: the history restarts at this frame
  kRestart,     ///< the stream restarted: the history restarts at this frame
  kDuplicate,   ///< the last frame again: dropped
  kOutOfOrder,  ///< older than the last, not a restart: dropped
};

struct FrameOrder {
  FrameVerdict verdict = FrameVerdict::kFirst;
  std::uint64_t missing = 0;  ///< frames between the last and this one (kBridged, kGapReset)
};

/// Where a frame (`frame_index`, `sequence`) stands after `last`. `can_bridge`: there is a
/// pose to bridge from (otherwise a short gap resets the history too).
FrameOrder order_of_frame(const std::optional<AcceptedFrame>& last, std::uint64_t frame_index,
                          std::uint64_t sequence, const FrameOrderRules& rules, bool can_bridge);

}  // namespace stylecast::runtime
