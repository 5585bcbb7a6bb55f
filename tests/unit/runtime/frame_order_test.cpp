// The frame-order rules on their own (frame_order.hpp); the tracker's tests check them in place.
#include "stylecast/runtime/frame_order.hpp"

#include <gtest/gtest.h>

namespace stylecast::runtime {
namespace {

const FrameOrderRules kRules{5, 30};

FrameVerdict verdict(std::uint64_t last_index, std::uint64_t last_sequence, std::uint64_t index,
                     std::uint64_t sequence, bool can_bridge = true) {
  return order_of_frame(AcceptedFrame{last_index, last_sequence}, index, sequence, kRules, can_bridge).verdict;
}

TEST(FrameOrder, EveryRowOfTheTable) {
  EXPECT_EQ(order_of_frame(std::nullopt, 7, 1, kRules, false).verdict, FrameVerdict::kFirst);
  EXPECT_EQ(verdict(100, 50, 101, 51), FrameVerdict::kNext);
  EXPECT_EQ(verdict(100, 50, 100, 50), FrameVerdict::kDuplicate);
  EXPECT_EQ(verdict(100, 50, 98, 51), FrameVerdict::kOutOfOrder);
  EXPECT_EQ(verdict(100, 50, 69, 51), FrameVerdict::kRestart);  // 31 back: beyond restart_frames
  EXPECT_EQ(verdict(100, 50, 99, 1), FrameVerdict::kRestart);   // the publisher numbers from 1 again
  EXPECT_EQ(verdict(100, 50, 100, 1), FrameVerdict::kRestart);  // ... even repeating the last index
  EXPECT_EQ(verdict(100, 50, 100, 0), FrameVerdict::kDuplicate);  // sequence 0: not numbered
  const FrameOrder bridged = order_of_frame(AcceptedFrame{100, 50}, 106, 51, kRules, true);
  EXPECT_EQ(bridged.verdict, FrameVerdict::kBridged);
  EXPECT_EQ(bridged.missing, 5u);
  const FrameOrder reset = order_of_frame(AcceptedFrame{100, 50}, 107, 51, kRules, true);
  EXPECT_EQ(reset.verdict, FrameVerdict::kGapReset);
  EXPECT_EQ(reset.missing, 6u);
  EXPECT_EQ(verdict(100, 50, 102, 51, false), FrameVerdict::kGapReset);  // nothing to bridge from
}

}  // namespace
}  // namespace stylecast::runtime
