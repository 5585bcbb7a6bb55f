// The live scorer: matching predicted frames with real frames by index, horizons, the
// zero-velocity guess, rolling windows, restarts and units.
#include <gtest/gtest.h>

#include <chrono>

#include "stylecast/eval/live_score.hpp"

namespace stylecast::eval {
namespace {

using namespace std::chrono_literals;
using Clock = LiveScorer::Clock;
using kinematics::JointPositions;

constexpr double kFrameTime = 1.0 / 30.0;

// Two joints, both at x = value (mm): distances between two such frames are |a - b|.
JointPositions at(double x) {
  JointPositions p(2, 3);
  p << x, 0, 0, x, 0, 0;
  return p;
}

ObservedFrame real(std::uint64_t index, double x) { return ObservedFrame{index, at(x)}; }

// A window of `m` frames starting at `first`, frame k at x = base + k.
PredictionSample window(std::uint64_t first, int m, double base) {
  PredictionSample w;
  w.first_frame_index = first;
  w.frame_time_s = kFrameTime;
  for (int k = 0; k < m; ++k) w.positions_mm.push_back(at(base + k));
  w.window_latency_ms = 4.0;
  w.compute_latency_ms = 1.5;
  w.style = "elderly";
  return w;
}

TEST(LiveScoreHelpers, UnitsAndHorizons) {
  EXPECT_DOUBLE_EQ(kinematics::millimetres_per_unit("cm"), 10.0);
  EXPECT_DOUBLE_EQ(kinematics::millimetres_per_unit("mm"), 1.0);
  EXPECT_DOUBLE_EQ(kinematics::millimetres_per_unit("m"), 1000.0);
  EXPECT_DOUBLE_EQ(kinematics::millimetres_per_unit("in"), 25.4);
  EXPECT_THROW(kinematics::millimetres_per_unit("furlong"), std::invalid_argument);
  EXPECT_EQ(frames_ahead(100, 1.0 / 30), 3);
  EXPECT_EQ(frames_ahead(200, 1.0 / 30), 6);
  EXPECT_EQ(frames_ahead(333, 1.0 / 30), 10);
  EXPECT_EQ(frames_ahead(100, 1.0 / 25), 2);  // 2.5 frames: halves round down (80 ms)
  EXPECT_EQ(frames_ahead(200, 1.0 / 25), 5);
  EXPECT_EQ(frames_ahead(333, 1.0 / 25), 8);
  EXPECT_EQ(frames_ahead(1, 1.0 / 25), 1);
  EXPECT_EQ(frames_ahead(100, 1e-300), 1 << 30);  // a frame time off the wire: bounded (found by fuzz_codec)
  JointPositions a(2, 3), b(2, 3);
  a << 0, 0, 0, 0, 0, 0;
  b << 3, 4, 0, 0, 0, 1;
  EXPECT_DOUBLE_EQ(mean_joint_distance(a, b), 3.0);  // (5 + 1) / 2
  EXPECT_THROW(mean_joint_distance(a, JointPositions(3, 3)), std::invalid_argument);
}

TEST(LiveScorer, ScoresEachHorizonWhenItsRealFrameArrives) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  for (std::uint64_t i = 0; i < 10; ++i) sut.add_observed("S1", real(i, 0.0), t0);
  // Last observed frame 9; predicted frames 10..19 at x = 100 + k.
  sut.add_prediction("S1", window(10, 10, 100.0), t0);
  auto r = sut.report(t0);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].horizons[0].samples, 0u);  // nothing to match yet

  // Real frames 10..19 at x = i: the 100 ms frame (k = 2, index 12) is off by 100 + 2 - 12.
  for (std::uint64_t i = 10; i < 20; ++i) sut.add_observed("S1", real(i, static_cast<double>(i)), t0);
  r = sut.report(t0);
  ASSERT_EQ(r[0].horizons.size(), 3u);
  const HorizonScore& h100 = r[0].horizons[0];
  EXPECT_EQ(h100.frames, 3);
  EXPECT_NEAR(h100.actual_ms, 100.0, 1e-9);
  EXPECT_EQ(h100.samples, 1u);
  EXPECT_DOUBLE_EQ(*h100.model_mm, 90.0);          // |102 - 12|
  EXPECT_DOUBLE_EQ(*h100.zero_velocity_mm, 12.0);  // frame 9 at 0 held still vs 12
  EXPECT_DOUBLE_EQ(*r[0].horizons[1].model_mm, 90.0);  // k = 5: |105 - 15|
  EXPECT_DOUBLE_EQ(*r[0].horizons[1].zero_velocity_mm, 15.0);
  EXPECT_DOUBLE_EQ(*r[0].horizons[2].model_mm, 90.0);  // k = 9: |109 - 19|
  EXPECT_DOUBLE_EQ(*r[0].horizons[2].zero_velocity_mm, 19.0);
  EXPECT_EQ(r[0].windows, 1u);
  EXPECT_EQ(r[0].frames, 20u);
  EXPECT_EQ(r[0].style, "elderly");
  EXPECT_EQ(r[0].window_latency.samples, 1u);
  EXPECT_DOUBLE_EQ(r[0].window_latency.p50_ms, 4.0);
  EXPECT_DOUBLE_EQ(r[0].compute_latency.max_ms, 1.5);
}

TEST(LiveScorer, AWindowWhoseFramesAlreadyArrivedIsScoredAtOnce) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  for (std::uint64_t i = 0; i < 30; ++i) sut.add_observed("S1", real(i, static_cast<double>(i)), t0);
  sut.add_prediction("S1", window(10, 10, 10.0), t0);  // a perfect prediction, late
  const auto r = sut.report(t0);
  EXPECT_DOUBLE_EQ(*r[0].horizons[0].model_mm, 0.0);
  EXPECT_DOUBLE_EQ(*r[0].horizons[0].zero_velocity_mm, 3.0);  // 12 - 9
}

TEST(LiveScorer, HorizonsBeyondTheWindowAreNotScored) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  sut.add_observed("S1", real(9, 0.0), t0);
  sut.add_prediction("S1", window(10, 5, 0.0), t0);  // 5 frames: 100 ms yes, 200 and 333 ms no
  for (std::uint64_t i = 10; i < 60; ++i) sut.add_observed("S1", real(i, 0.0), t0);
  const auto r = sut.report(t0);
  EXPECT_EQ(r[0].horizons[0].samples, 1u);
  EXPECT_EQ(r[0].horizons[1].samples, 0u);
  EXPECT_FALSE(r[0].horizons[1].model_mm.has_value());
  EXPECT_EQ(r[0].horizons[1].unmatched, 0u);  // not unmatched: never asked
}

TEST(LiveScorer, ADroppedRealFrameCountsAsUnmatchedOnceTheStreamMovesOn) {
  LiveScoreOptions options;
  options.match_slack_frames = 5;
  LiveScorer sut(options);
  const auto t0 = Clock::now();
  sut.add_observed("S1", real(9, 0.0), t0);
  sut.add_prediction("S1", window(10, 10, 0.0), t0);
  for (std::uint64_t i = 10; i < 40; ++i)
    if (i != 12) sut.add_observed("S1", real(i, 0.0), t0);  // frame 12 (the 100 ms one) lost
  const auto r = sut.report(t0);
  EXPECT_EQ(r[0].horizons[0].samples, 0u);
  EXPECT_EQ(r[0].horizons[0].unmatched, 1u);
  EXPECT_EQ(r[0].horizons[1].samples, 1u);
  EXPECT_EQ(r[0].horizons[1].unmatched, 0u);
}

TEST(LiveScorer, MissingLastObservedFrameScoresTheModelButNotZeroVelocity) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  sut.add_prediction("S1", window(10, 10, 0.0), t0);  // frame 9 never seen
  for (std::uint64_t i = 10; i < 20; ++i) sut.add_observed("S1", real(i, 1.0), t0);
  const auto r = sut.report(t0);
  EXPECT_DOUBLE_EQ(*r[0].horizons[0].model_mm, 1.0);
  EXPECT_FALSE(r[0].horizons[0].zero_velocity_mm.has_value());
}

TEST(LiveScorer, SubjectsAreScoredSeparately) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  sut.add_observed("A", real(9, 0.0), t0);
  sut.add_observed("B", real(9, 0.0), t0);
  sut.add_prediction("A", window(10, 10, 0.0), t0);
  sut.add_prediction("B", window(10, 10, 50.0), t0);
  for (std::uint64_t i = 10; i < 20; ++i) {
    sut.add_observed("A", real(i, 0.0), t0);
    sut.add_observed("B", real(i, 0.0), t0);
  }
  const auto r = sut.report(t0);
  ASSERT_EQ(r.size(), 2u);
  EXPECT_EQ(r[0].subject, "A");
  EXPECT_DOUBLE_EQ(*r[0].horizons[0].model_mm, 2.0);   // k = 2
  EXPECT_DOUBLE_EQ(*r[1].horizons[0].model_mm, 52.0);
}

TEST(LiveScorer, RollingReportForgetsOldSamplesTotalsKeepThem) {
  LiveScoreOptions options;
  options.window = 1000ms;
  LiveScorer sut(options);
  const auto t0 = Clock::now();
  sut.add_observed("S1", real(9, 0.0), t0);
  sut.add_prediction("S1", window(10, 10, 10.0), t0);
  for (std::uint64_t i = 10; i < 20; ++i) sut.add_observed("S1", real(i, 0.0), t0);
  const auto t1 = t0 + 5s;
  sut.add_observed("S1", real(29, 0.0), t1);
  sut.add_prediction("S1", window(30, 10, 0.0), t1);
  for (std::uint64_t i = 30; i < 40; ++i) sut.add_observed("S1", real(i, 0.0), t1);
  const auto rolling = sut.report(t1);
  EXPECT_EQ(rolling[0].horizons[0].samples, 1u);
  EXPECT_DOUBLE_EQ(*rolling[0].horizons[0].model_mm, 2.0);  // only the second window
  EXPECT_EQ(rolling[0].windows, 1u);
  const auto totals = sut.totals();
  EXPECT_EQ(totals[0].horizons[0].samples, 2u);
  EXPECT_DOUBLE_EQ(*totals[0].horizons[0].model_mm, (12.0 + 2.0) / 2);
  EXPECT_EQ(totals[0].windows, 2u);
  EXPECT_EQ(totals[0].window_latency.samples, 2u);
  EXPECT_DOUBLE_EQ(totals[0].window_latency.mean_ms, 4.0);
}

TEST(LiveScorer, AStreamRestartDropsOpenWindows) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  for (std::uint64_t i = 100; i < 110; ++i) sut.add_observed("S1", real(i, 0.0), t0);
  sut.add_prediction("S1", window(110, 10, 0.0), t0);
  for (std::uint64_t i = 0; i < 20; ++i) sut.add_observed("S1", real(i + 0, 5.0), t0);  // restarted at 0
  for (std::uint64_t i = 110; i < 120; ++i) sut.add_observed("S1", real(i, 7.0), t0);
  auto r = sut.report(t0);
  EXPECT_EQ(r[0].horizons[0].samples, 0u);  // the old window was not matched against the new stream
  // Positive control: a window on the restarted stream is scored against it (frame 122 at 7,
  // predicted at 7 + 2).
  sut.add_prediction("S1", window(120, 10, 7.0), t0);
  for (std::uint64_t i = 120; i < 130; ++i) sut.add_observed("S1", real(i, 7.0), t0);
  r = sut.report(t0);
  EXPECT_EQ(r[0].horizons[0].samples, 1u);
  EXPECT_DOUBLE_EQ(*r[0].horizons[0].model_mm, 2.0);
  EXPECT_DOUBLE_EQ(*r[0].horizons[0].zero_velocity_mm, 0.0);  // frame 119 at 7 held still
}

TEST(LiveScorer, AWindowOfAnotherJointCountIsRejectedNotScored) {
  LiveScorer sut;
  const auto t0 = Clock::now();
  sut.add_observed("S1", real(9, 0.0), t0);
  PredictionSample w = window(10, 10, 0.0);
  for (auto& p : w.positions_mm) p = JointPositions::Zero(5, 3);
  sut.add_prediction("S1", std::move(w), t0);
  for (std::uint64_t i = 10; i < 20; ++i) sut.add_observed("S1", real(i, 0.0), t0);
  const auto r = sut.report(t0);
  EXPECT_EQ(r[0].rejected, 1u);
  EXPECT_EQ(r[0].horizons[0].samples, 0u);
}

TEST(LiveScorer, HorizonsAcrossACutInTheRealStreamAreCountedNotScored) {
  LiveScorer sut;  // 10 m/s: 333 mm per frame at 30 fps
  const auto t0 = Clock::now();
  auto observe = [&](std::uint64_t i, double x) { sut.add_observed("S1", ObservedFrame{i, at(x), kFrameTime}, t0); };
  for (std::uint64_t i = 0; i < 10; ++i) observe(i, 10.0 * i);  // 0.3 m/s
  sut.add_prediction("S1", window(10, 10, 100.0), t0);
  for (std::uint64_t i = 10; i < 14; ++i) observe(i, 10.0 * i);
  for (std::uint64_t i = 14; i < 20; ++i) observe(i, 5000.0 + i);  // frame 14 jumps 5 m: the take looped
  const auto r = sut.report(t0);
  EXPECT_EQ(r[0].horizons[0].samples, 1u);  // frame 12: before the cut
  EXPECT_EQ(r[0].horizons[0].cut, 0u);
  EXPECT_EQ(r[0].horizons[1].samples, 0u);  // frame 15 and 19: after it
  EXPECT_EQ(r[0].horizons[1].cut, 1u);
  EXPECT_EQ(r[0].horizons[2].cut, 1u);
  EXPECT_FALSE(r[0].horizons[2].zero_velocity_mm.has_value());
  // The next window starts after the cut and is scored normally.
  sut.add_prediction("S1", window(20, 10, 5020.0), t0);
  for (std::uint64_t i = 20; i < 30; ++i) observe(i, 5000.0 + i);
  EXPECT_EQ(sut.report(t0)[0].horizons[2].samples, 1u);
}

TEST(LiveScorer, RejectsBadOptionsAndWindows) {
  LiveScoreOptions none;
  none.horizons_ms = {};
  EXPECT_THROW(LiveScorer{none}, std::invalid_argument);
  LiveScorer sut;
  PredictionSample w = window(1, 3, 0.0);
  w.frame_time_s = 0;
  EXPECT_THROW(sut.add_prediction("S1", w, Clock::now()), std::invalid_argument);
  EXPECT_THROW(sut.add_prediction("S1", PredictionSample{}, Clock::now()), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::eval
