// Frame deadlines: absolute, exact, and immune to late wake-ups.
#include <gtest/gtest.h>

#include <random>

#include "pacing.hpp"

namespace stylecast::sim {
namespace {

using namespace std::chrono_literals;
using std::chrono::nanoseconds;

const SteadyClock::time_point kOrigin = SteadyClock::time_point(1000s);

TEST(FramePacer, FrameNIsDueAtOriginPlusNFrameTimesOverRate) {
  const FramePacer sut(kOrigin, 1.0 / 30.0, 1.0);
  EXPECT_EQ(sut.deadline(0), kOrigin);
  EXPECT_EQ(sut.deadline(30), kOrigin + 1s);
  EXPECT_EQ(sut.deadline(1), kOrigin + nanoseconds(33'333'333));
  const FramePacer twice(kOrigin, 0.04, 2.0);
  EXPECT_EQ(twice.deadline(50), kOrigin + 1s);
}

TEST(FramePacer, DeadlinesDoNotAccumulateRoundingOverAnHour) {
  // 0.0333333 s (the Bandai files' frame time) is no whole number of nanoseconds per frame
  // after the division by the rate; summing rounded periods would drift, multiplying does not.
  const FramePacer sut(kOrigin, 0.0333333, 1.0);
  const std::uint64_t hour = 30 * 3600;
  EXPECT_EQ(sut.deadline(hour), kOrigin + nanoseconds(std::llround(static_cast<double>(hour) * 33'333'300.0)));
  const FramePacer thirds(kOrigin, 1.0 / 30.0, 1.0);
  EXPECT_EQ(thirds.deadline(hour), kOrigin + 3600s);
}

TEST(FramePacer, FirstFrameAtOrAfterIsTheResumePointOfAPause) {
  const FramePacer sut(kOrigin, 0.1, 1.0);
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin - 5s), 0u);
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin), 0u);
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin + 1ns), 1u);
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin + 1s), 10u);  // exactly on a deadline
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin + 1s + 1ns), 11u);
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin + 1050ms), 11u);
  for (std::uint64_t n = 0; n < 1000; n += 37) {
    EXPECT_EQ(sut.first_frame_at_or_after(sut.deadline(n)), n);
    EXPECT_EQ(sut.first_frame_at_or_after(sut.deadline(n) + 1ns), n + 1);
  }
}

TEST(FramePacer, FramePositionIsTheWallClockInFrames) {
  const FramePacer sut(kOrigin, 0.1, 2.0);
  EXPECT_DOUBLE_EQ(sut.frame_position(kOrigin), 0.0);
  EXPECT_DOUBLE_EQ(sut.frame_position(kOrigin + 1s), 20.0);
  EXPECT_DOUBLE_EQ(sut.frame_position(kOrigin + 125ms), 2.5);
}

TEST(FramePacer, ChangingTheFrameTimeKeepsTheDeadlineWhereItHappens) {
  FramePacer sut(kOrigin, 0.1, 1.0);
  sut.change_frame_time(10, 0.05);
  EXPECT_EQ(sut.deadline(10), kOrigin + 1s);
  EXPECT_EQ(sut.deadline(30), kOrigin + 2s);
  EXPECT_EQ(sut.first_frame_at_or_after(kOrigin + 1500ms), 20u);
  EXPECT_EQ(sut.anchor_frame(), 10u);
}

TEST(FramePacer, RejectsNonPositiveFrameTimeAndRate) {
  EXPECT_THROW(FramePacer(kOrigin, 0.0, 1.0), std::invalid_argument);
  EXPECT_THROW(FramePacer(kOrigin, 0.1, 0.0), std::invalid_argument);
  EXPECT_THROW(FramePacer(kOrigin, 0.1, -1.0), std::invalid_argument);
  EXPECT_THROW(FramePacer(kOrigin, std::nan(""), 1.0), std::invalid_argument);
  FramePacer sut(kOrigin, 0.1, 1.0);
  EXPECT_THROW(sut.change_frame_time(3, 0.0), std::invalid_argument);
}

TEST(FramePacer, LateWakeUpsNeverShiftLaterFrames) {
  // A loop that wakes up to 25 ms late (a loaded machine) and sends what is due: after a
  // simulated minute it has sent exactly the frames the wall clock asks for. The same wake-ups
  // with relative sleeps (sleep one period after each frame) fall behind by seconds.
  const FramePacer sut(kOrigin, 1.0 / 30.0, 1.0);
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> late_us(0, 25'000);
  SteadyClock::time_point now = kOrigin;
  std::uint64_t sent = 0;
  for (;;) {
    while (sut.deadline(sent) <= now) ++sent;
    if (now >= kOrigin + 60s) break;
    now = sut.deadline(sent) + std::chrono::microseconds(late_us(rng));  // sleep_until, woken late
  }
  EXPECT_EQ(sent, sut.first_frame_at_or_after(now + 1ns));
  EXPECT_LT(sut.frame_position(now) - static_cast<double>(sent - 1), 1.0);

  SteadyClock::time_point relative = kOrigin;
  std::uint64_t relative_sent = 0;
  for (; relative < kOrigin + 60s; ++relative_sent)
    relative += nanoseconds(33'333'333) + std::chrono::microseconds(late_us(rng));
  EXPECT_LT(relative_sent + 30, sent) << "relative sleeps lose more than a second per minute here";
}

TEST(EventDeadline, ScalesWithTheRate) {
  EXPECT_EQ(event_deadline(kOrigin, 5.0, 1.0), kOrigin + 5s);
  EXPECT_EQ(event_deadline(kOrigin, 5.0, 2.0), kOrigin + 2500ms);
  EXPECT_EQ(event_deadline(kOrigin, 0.0, 3.0), kOrigin);
}

}  // namespace
}  // namespace stylecast::sim
