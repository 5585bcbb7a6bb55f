#include "stylecast/runtime/frame_order.hpp"

namespace stylecast::runtime {

FrameOrder order_of_frame(const std::optional<AcceptedFrame>& last, std::uint64_t frame_index,
                          std::uint64_t sequence, const FrameOrderRules& rules, bool can_bridge) {
  if (!last) return {FrameVerdict::kFirst, 0};
  const std::uint64_t previous = last->frame_index;
  // A restarted publisher numbers its messages from 1 again. A sequence that went back to 1,
  // or back by more than the restart span, is a restart even when sequence 1 was lost or the
  // new stream's first index repeats the last one. (A duplicate keeps its sequence; a late
  // frame is a few below the last, one per frame dropped between it and its successor.)
  const auto span = static_cast<std::uint64_t>(rules.restart_frames);
  const bool sequence_restarted =
      sequence != 0 && sequence < last->sequence && (sequence == 1 || last->sequence - sequence > span);
  if (frame_index == previous && !sequence_restarted) return {FrameVerdict::kDuplicate, 0};
  if (frame_index <= previous) {
    const bool restarted = sequence_restarted || previous - frame_index > span;
    return {restarted ? FrameVerdict::kRestart : FrameVerdict::kOutOfOrder, 0};
  }
  const std::uint64_t missing = frame_index - previous - 1;
  if (missing == 0) return {FrameVerdict::kNext, 0};
  const bool bridged = missing <= static_cast<std::uint64_t>(rules.max_bridge_frames) && can_bridge;
  return {bridged ? FrameVerdict::kBridged : FrameVerdict::kGapReset, missing};
}

}  // namespace stylecast::runtime
