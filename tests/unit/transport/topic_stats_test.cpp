#include "stylecast/transport/topic_stats.hpp"

#include <gtest/gtest.h>

#include <vector>

#include <chrono>
#include <cstdint>
#include <initializer_list>
#include <string>

#include "stylecast/transport/message_summary.hpp"

namespace stylecast::transport {
namespace {

using Clock = TopicStatistics::Clock;
using std::chrono::milliseconds;

const Clock::time_point kT0 = Clock::time_point() + std::chrono::hours(1);

msgs::Header header(std::uint64_t sequence, const std::string& publisher = "sim") {
  msgs::Header h;
  h.set_publisher_id(publisher);
  h.set_sequence(sequence);
  return h;
}

// Feeds `sequences` on one topic, one every 10 ms.
SequenceCounts counts_after(const std::vector<std::uint64_t>& sequences) {
  TopicStatistics sut;
  Clock::time_point t = kT0;
  for (std::uint64_t s : sequences) {
    sut.feed("pose/S1", header(s), t);
    t += milliseconds(10);
  }
  return sut.report("pose/S1")->sequence;
}

std::string describe(const SequenceCounts& c) {
  return "missing " + std::to_string(c.missing) + ", gaps " + std::to_string(c.gaps) + ", duplicates " +
         std::to_string(c.duplicates) + ", out_of_order " + std::to_string(c.out_of_order) + ", restarts " +
         std::to_string(c.restarts) + ", unsequenced " + std::to_string(c.unsequenced);
}

// ---------------------------------------------------------------------------------------
// Rate

TEST(TopicStatistics, SteadyThirtyHertzGivesThirtyHertzAndZeroSpread) {
  TopicStatistics sut(10);
  const auto period = std::chrono::nanoseconds(1'000'000'000 / 30);
  for (int i = 0; i < 50; ++i) sut.feed("pose/S1", header(static_cast<std::uint64_t>(i + 1)), kT0 + i * period);
  const TopicReport r = *sut.report("pose/S1");
  EXPECT_EQ(r.messages, 50u);
  EXPECT_EQ(r.window_messages, 10u);
  ASSERT_TRUE(r.rate_hz && r.interval && r.mean_rate_hz);
  EXPECT_NEAR(*r.rate_hz, 30.0, 1e-6);
  EXPECT_NEAR(*r.mean_rate_hz, 30.0, 1e-6);
  EXPECT_NEAR(r.interval->mean_s, 1.0 / 30, 1e-9);
  EXPECT_NEAR(r.interval->min_s, 1.0 / 30, 1e-9);
  EXPECT_NEAR(r.interval->max_s, 1.0 / 30, 1e-9);
  EXPECT_NEAR(r.interval->stddev_s, 0.0, 1e-9);
  EXPECT_TRUE(r.sequence.clean()) << describe(r.sequence);
}

TEST(TopicStatistics, AlternatingIntervalsGiveTheirMinMaxAndStd) {
  TopicStatistics sut;
  Clock::time_point t = kT0;
  for (int i = 0; i < 11; ++i) {  // 10 intervals: 30, 40, 30, 40, ... ms
    sut.feed("pose/S1", header(static_cast<std::uint64_t>(i + 1)), t);
    t += milliseconds(i % 2 == 0 ? 30 : 40);
  }
  const TopicReport r = *sut.report("pose/S1");
  ASSERT_TRUE(r.interval);
  EXPECT_NEAR(r.interval->mean_s, 0.035, 1e-9);
  EXPECT_NEAR(r.interval->min_s, 0.030, 1e-9);
  EXPECT_NEAR(r.interval->max_s, 0.040, 1e-9);
  EXPECT_NEAR(r.interval->stddev_s, 0.005, 1e-9);
  EXPECT_NEAR(*r.rate_hz, 1.0 / 0.035, 1e-6);
}

TEST(TopicStatistics, WindowRateFollowsARateChangeWhileMeanRateCoversTheRun) {
  TopicStatistics sut(5);
  Clock::time_point t = kT0;
  std::uint64_t s = 0;
  for (int i = 0; i < 10; ++i, t += milliseconds(100)) sut.feed("pose/S1", header(++s), t);  // 10 Hz
  t -= milliseconds(100);
  for (int i = 0; i < 10; ++i) sut.feed("pose/S1", header(++s), t += milliseconds(50));      // then 20 Hz
  const TopicReport r = *sut.report("pose/S1");
  EXPECT_EQ(r.window_messages, 5u);
  EXPECT_NEAR(*r.rate_hz, 20.0, 1e-6);
  EXPECT_NEAR(*r.mean_rate_hz, 19.0 / 1.4, 1e-6);  // 19 intervals over 0.9 s + 0.5 s
}

TEST(TopicStatistics, OneMessageHasNoRate) {
  TopicStatistics sut;
  sut.feed("pose/S1", header(1), kT0);
  const TopicReport r = *sut.report("pose/S1");
  EXPECT_EQ(r.messages, 1u);
  EXPECT_FALSE(r.rate_hz);
  EXPECT_FALSE(r.interval);
  EXPECT_FALSE(r.mean_rate_hz);
  EXPECT_NE(format_rate_line(r).find("- Hz"), std::string::npos) << format_rate_line(r);
}

TEST(TopicStatistics, MessagesAtTheSameInstantHaveNoRate) {
  TopicStatistics sut;
  sut.feed("pose/S1", header(1), kT0);
  sut.feed("pose/S1", header(2), kT0);
  EXPECT_FALSE(sut.report("pose/S1")->rate_hz);
}

TEST(TopicStatistics, TopicsAreMeasuredSeparately) {
  TopicStatistics sut;
  for (int i = 0; i < 11; ++i) {
    sut.feed("pose/S1", header(static_cast<std::uint64_t>(i + 1)), kT0 + i * milliseconds(100));
    if (i % 2 == 0) sut.feed("pose/S2", header(static_cast<std::uint64_t>(i / 2 + 1)), kT0 + i * milliseconds(100));
  }
  const auto reports = sut.report();
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[0].topic, "pose/S1");
  EXPECT_EQ(reports[1].topic, "pose/S2");
  EXPECT_NEAR(*reports[0].rate_hz, 10.0, 1e-6);
  EXPECT_NEAR(*reports[1].rate_hz, 5.0, 1e-6);
  EXPECT_EQ(sut.total_messages(), 17u);
  EXPECT_FALSE(sut.report("pose/S3"));
}

TEST(TopicStatistics, ReceiveTimeGoingBackwardsThrows) {
  TopicStatistics sut;
  sut.feed("pose/S1", header(1), kT0);
  EXPECT_THROW(sut.feed("pose/S1", header(2), kT0 - milliseconds(1)), std::invalid_argument);
  sut.feed("pose/S2", header(1), kT0 - milliseconds(1));  // per topic
}

TEST(TopicStatistics, WindowBelowTwoIsRejected) {
  EXPECT_THROW(TopicStatistics(1), std::invalid_argument);
  EXPECT_NO_THROW(TopicStatistics(2));
}

// ---------------------------------------------------------------------------------------
// Sequence numbers

TEST(TopicStatisticsSequence, ConsecutiveNumbersAreClean) {
  const SequenceCounts c = counts_after({1, 2, 3, 4, 5});
  EXPECT_TRUE(c.clean()) << describe(c);
}

TEST(TopicStatisticsSequence, FirstMessageStartsTheCountAfterALateJoin) {
  const SequenceCounts c = counts_after({100, 101, 102});
  EXPECT_TRUE(c.clean()) << describe(c);
}

TEST(TopicStatisticsSequence, SkippedNumbersAreMissingInGaps) {
  const SequenceCounts c = counts_after({1, 2, 5, 6, 10, 11});
  EXPECT_EQ(c.missing, 5u) << describe(c);  // 3, 4 and 7, 8, 9
  EXPECT_EQ(c.gaps, 2u);
  EXPECT_EQ(c.duplicates, 0u);
  EXPECT_EQ(c.out_of_order, 0u);
}

TEST(TopicStatisticsSequence, TwoSingleLossesAreTwoDropsAndARestartAfterTenThousandIsNotALoss) {
  const SequenceCounts c = counts_after({1, 2, 4, 6, 7});
  EXPECT_EQ(c.missing, 2u) << describe(c);  // 3 and 5
  EXPECT_EQ(c.gaps, 2u);
  EXPECT_EQ(c.duplicates + c.out_of_order + c.restarts, 0u);
  std::vector<std::uint64_t> restarted;
  for (std::uint64_t i = 1; i <= 10000; ++i) restarted.push_back(i);
  for (std::uint64_t i = 1; i <= 3; ++i) restarted.push_back(i);
  const SequenceCounts r = counts_after(restarted);
  EXPECT_EQ(r.restarts, 1u) << describe(r);
  EXPECT_EQ(r.missing, 0u);
  EXPECT_EQ(r.duplicates, 0u);
  EXPECT_EQ(r.out_of_order, 0u);
}

TEST(TopicStatisticsSequence, LateNumberIsOutOfOrderAndNoLongerMissing) {
  const SequenceCounts c = counts_after({1, 2, 4, 3, 5});
  EXPECT_EQ(c.missing, 0u) << describe(c);
  EXPECT_EQ(c.out_of_order, 1u);
  EXPECT_EQ(c.gaps, 0u);  // the gap was seen, then filled: reordering, not loss
  EXPECT_EQ(c.duplicates, 0u);
}

TEST(TopicStatisticsSequence, PartlyFilledGapStaysAGap) {
  const SequenceCounts c = counts_after({1, 5, 3, 6, 4});
  EXPECT_EQ(c.missing, 1u) << describe(c);  // 2
  EXPECT_EQ(c.gaps, 1u);
  EXPECT_EQ(c.out_of_order, 2u);
}

TEST(TopicStatisticsSequence, OnlyTheFilledOfSeveralGapsCloses) {
  const SequenceCounts c = counts_after({1, 3, 5, 4, 6});
  EXPECT_EQ(c.missing, 1u) << describe(c);  // 2
  EXPECT_EQ(c.gaps, 1u);
  EXPECT_EQ(c.out_of_order, 1u);
}

TEST(TopicStatisticsSequence, GapBeyondTheHorizonNeverCloses) {
  constexpr std::uint64_t kH = TopicStatistics::kSequenceHorizon;
  TopicStatistics sut;
  Clock::time_point t = kT0;
  auto feed = [&](std::uint64_t s) { sut.feed("pose/S1", header(s), t += milliseconds(1)); };
  feed(1);
  feed(3);            // 2 missing
  feed(3 + kH);       // 2 leaves memory
  feed(2);            // late beyond memory: out of order, still missing
  const SequenceCounts c = sut.report("pose/S1")->sequence;
  EXPECT_EQ(c.gaps, 2u) << describe(c);
  EXPECT_EQ(c.missing, 1u + (kH - 1));
  EXPECT_EQ(c.out_of_order, 1u);
}

TEST(TopicStatisticsSequence, RepeatOfTheHighestIsADuplicate) {
  const SequenceCounts c = counts_after({1, 2, 2, 3});
  EXPECT_EQ(c.duplicates, 1u) << describe(c);
  EXPECT_EQ(c.missing + c.out_of_order + c.restarts, 0u);
}

TEST(TopicStatisticsSequence, RepeatOfAnOlderNumberIsADuplicate) {
  const SequenceCounts c = counts_after({1, 2, 3, 4, 2});
  EXPECT_EQ(c.duplicates, 1u) << describe(c);
  EXPECT_EQ(c.out_of_order, 0u);
}

TEST(TopicStatisticsSequence, FilledGapNumberAgainIsADuplicate) {
  const SequenceCounts c = counts_after({1, 3, 2, 2});
  EXPECT_EQ(c.out_of_order, 1u) << describe(c);
  EXPECT_EQ(c.duplicates, 1u);
  EXPECT_EQ(c.missing, 0u);
}

TEST(TopicStatisticsSequence, LatchedResendsAreDuplicates) {
  const SequenceCounts c = counts_after({1, 1, 1, 2, 2});
  EXPECT_EQ(c.duplicates, 3u) << describe(c);
  EXPECT_EQ(c.restarts, 0u);
}

TEST(TopicStatisticsSequence, FallingBackToOneIsARestartNotADuplicate) {
  const SequenceCounts c = counts_after({1, 2, 3, 4, 5, 1, 2, 3});
  EXPECT_EQ(c.restarts, 1u) << describe(c);
  EXPECT_EQ(c.duplicates, 0u);
  EXPECT_EQ(c.missing, 0u);
}

TEST(TopicStatisticsSequence, MissingBeforeARestartStaysCounted) {
  const SequenceCounts c = counts_after({1, 2, 5, 1, 2, 3});
  EXPECT_EQ(c.missing, 2u) << describe(c);
  EXPECT_EQ(c.restarts, 1u);
}

TEST(TopicStatisticsSequence, NumberFromBeforeTheJoinIsOutOfOrder) {
  const SequenceCounts c = counts_after({100, 99, 101});
  EXPECT_EQ(c.out_of_order, 1u) << describe(c);
  EXPECT_EQ(c.duplicates, 0u);
}

TEST(TopicStatisticsSequence, ZeroIsUnsequencedAndBreaksNothing) {
  const SequenceCounts c = counts_after({1, 0, 2, 0, 3});
  EXPECT_EQ(c.unsequenced, 2u) << describe(c);
  EXPECT_EQ(c.missing + c.duplicates + c.out_of_order + c.restarts, 0u);
}

TEST(TopicStatisticsSequence, HugeGapIsCountedWithoutRememberingEveryNumber) {
  constexpr std::uint64_t kFar = 1'000'000'000'000;
  const SequenceCounts c = counts_after({1, kFar, kFar - 1, 5});
  EXPECT_EQ(c.gaps, 1u) << describe(c);
  EXPECT_EQ(c.missing, kFar - 3);      // kFar - 2 skipped, one of them arrived late
  EXPECT_EQ(c.out_of_order, 2u);       // kFar - 1 (remembered) and 5 (beyond the horizon)
  EXPECT_EQ(c.duplicates, 0u);
}

TEST(TopicStatisticsSequence, PublishersOnOneTopicAreCountedSeparately) {
  TopicStatistics sut;
  Clock::time_point t = kT0;
  for (std::uint64_t s = 1; s <= 5; ++s) {
    sut.feed("pose/S1", header(s, "sim"), t += milliseconds(10));
    sut.feed("pose/S1", header(s == 3 ? 4 : s, "rig"), t += milliseconds(10));  // rig: 1 2 4 4 5
  }
  const TopicReport r = *sut.report("pose/S1");
  EXPECT_EQ(r.messages, 10u);
  ASSERT_EQ(r.publishers.size(), 2u);
  EXPECT_EQ(r.publishers[0].publisher_id, "rig");
  EXPECT_EQ(r.publishers[0].messages, 5u);
  EXPECT_EQ(r.publishers[0].sequence.missing, 1u);
  EXPECT_EQ(r.publishers[0].sequence.duplicates, 1u);
  EXPECT_EQ(r.publishers[0].last_sequence, 5u);
  EXPECT_EQ(r.publishers[1].publisher_id, "sim");
  EXPECT_TRUE(r.publishers[1].sequence.clean()) << describe(r.publishers[1].sequence);
  EXPECT_EQ(r.sequence.missing, 1u);  // the topic's sum
  EXPECT_EQ(r.sequence.duplicates, 1u);
}

TEST(TopicStatisticsSequence, SameNumbersOnDifferentTopicsAreIndependent) {
  TopicStatistics sut;
  sut.feed("pose/S1", header(1), kT0);
  sut.feed("skeleton/S1", header(1), kT0);
  sut.feed("pose/S1", header(2), kT0);
  EXPECT_TRUE(sut.report("skeleton/S1")->sequence.clean());
  EXPECT_TRUE(sut.report("pose/S1")->sequence.clean());
}

// ---------------------------------------------------------------------------------------
// Rejected messages and envelopes

TEST(TopicStatistics, RejectedMessagesAreCountedOutsideRateAndSequence) {
  TopicStatistics sut;
  sut.feed("pose/S1", header(1), kT0);
  sut.feed_rejected(DecodeFailure{DecodeError::kUnparsable, "pose/S1", "pose/S1: payload is not a PoseFrame"},
                    kT0 + milliseconds(5));
  sut.feed("pose/S1", header(3), kT0 + milliseconds(10));  // 2 was the rejected one
  sut.feed_rejected(DecodeFailure{DecodeError::kFrameCount, "", "1 frame"}, kT0 + milliseconds(11));
  sut.feed_rejected(DecodeFailure{DecodeError::kBadTopic, std::string("bad\x01topic", 9), "bad topic"},
                    kT0 + milliseconds(12));

  const TopicReport r = *sut.report("pose/S1");
  EXPECT_EQ(r.messages, 2u);
  EXPECT_EQ(r.rejected, 1u);
  EXPECT_EQ(r.rejected_by_error[DecodeError::kUnparsable], 1u);
  EXPECT_EQ(r.last_rejection, "unparsable: pose/S1: payload is not a PoseFrame");
  EXPECT_EQ(r.window_messages, 2u);
  EXPECT_NEAR(*r.rate_hz, 100.0, 1e-6);
  EXPECT_EQ(r.sequence.missing, 1u);
  EXPECT_TRUE(sut.report("(no topic)"));
  EXPECT_TRUE(sut.report("bad?topic"));  // made printable
  EXPECT_EQ(sut.total_rejected(), 3u);
  EXPECT_EQ(sut.total_messages(), 2u);
}

TEST(TopicStatistics, EnvelopeIsFedWithItsTopicAndHeader) {
  msgs::NodeStatus status;
  *status.mutable_header() = header(7, "node-1");
  TopicStatistics sut;
  sut.feed(Envelope{Topic{TopicKind::kStatus, "node-1"}, status}, kT0);
  const TopicReport r = *sut.report("status/node-1");
  ASSERT_EQ(r.publishers.size(), 1u);
  EXPECT_EQ(r.publishers[0].publisher_id, "node-1");
  EXPECT_EQ(r.publishers[0].first_sequence, 7u);
}

// ---------------------------------------------------------------------------------------
// Text

TEST(TopicStatisticsText, RateLineShowsRateIntervalsAndSequenceHealth) {
  TopicStatistics sut;
  Clock::time_point t = kT0;
  for (std::uint64_t s : {1, 2, 3, 6, 7, 8, 10}) sut.feed("pose/walker", header(s), t += milliseconds(40));
  const std::string line = format_rate_line(*sut.report("pose/walker"), 14);
  EXPECT_EQ(line.rfind("pose/walker     ", 0), 0u) << line;
  EXPECT_NE(line.find("25.00 Hz"), std::string::npos) << line;
  EXPECT_NE(line.find("interval 40.0 ms (min 40.0, max 40.0, std 0.0)"), std::string::npos) << line;
  EXPECT_NE(line.find("msgs 7"), std::string::npos) << line;
  EXPECT_NE(line.find("missing 3 (2 gaps)  dup 0  reorder 0"), std::string::npos) << line;
}

TEST(TopicStatisticsText, SummaryHasARowPerTopicAndPerPublisherWhenSeveral) {
  TopicStatistics sut;
  Clock::time_point t = kT0;
  for (std::uint64_t s = 1; s <= 4; ++s) {
    sut.feed("pose/S1", header(s, "sim"), t += milliseconds(50));
    sut.feed("pose/S1", header(s, "rig"), t);
    sut.feed("skeleton/S1", header(1, "sim"), t);
  }
  const std::string text = format_summary(sut.report(), 2.0);
  EXPECT_NE(text.find("TOPIC"), std::string::npos) << text;
  EXPECT_NE(text.find("MEAN_HZ"), std::string::npos) << text;
  EXPECT_NE(text.find("pose/S1 "), std::string::npos) << text;
  EXPECT_NE(text.find("  @ rig"), std::string::npos) << text;
  EXPECT_NE(text.find("  @ sim"), std::string::npos) << text;
  EXPECT_NE(text.find("skeleton/S1"), std::string::npos) << text;
  EXPECT_NE(text.find("12 messages on 2 topics in 2.0 s: 0 missing in 0 gaps, 3 duplicates"), std::string::npos)
      << text;
}

// ---------------------------------------------------------------------------------------
// Message summaries

msgs::PoseFrame pose_frame(int joints) {
  msgs::PoseFrame m;
  *m.mutable_header() = header(42, "sim");
  m.mutable_header()->set_subject_id("walker");
  m.mutable_header()->mutable_capture_time()->set_seconds(1'700'000'000);
  m.mutable_header()->mutable_capture_time()->set_nanos(123'456'789);
  m.mutable_header()->mutable_publish_time()->set_seconds(1'700'000'000);
  m.mutable_header()->mutable_publish_time()->set_nanos(125'456'789);
  m.set_skeleton_id(0x3f2a9c0011223344);
  m.set_frame_index(41);
  m.set_joint_count(static_cast<std::uint32_t>(joints));
  m.mutable_root_position()->set_x(12.3);
  m.mutable_root_position()->set_y(93.1);
  m.mutable_root_position()->set_z(-4.5);
  for (int j = 0; j < joints; ++j)
    for (double v : {1.0, 0.0, 0.0, 0.0}) m.add_rotations_wxyz(v);
  return m;
}

TEST(MessageSummary, PoseFrameShowsHeaderFrameJointsAndFirstValuesOnly) {
  const Envelope e{Topic{TopicKind::kPose, "walker"}, pose_frame(38)};
  const std::string text = summarize(e);
  EXPECT_EQ(text.rfind("pose/walker  PoseFrame  seq 42  from sim  subject walker\n", 0), 0u) << text;
  EXPECT_NE(text.find("captured 2023-11-14T22:13:20.123Z  published +2.0 ms"), std::string::npos) << text;
  EXPECT_NE(text.find("frame 41  skeleton 0x3f2a9c0011223344  38 joints"), std::string::npos) << text;
  EXPECT_NE(text.find("root_position (12.300, 93.100, -4.500)"), std::string::npos) << text;
  EXPECT_NE(text.find("[1.0000 0.0000 0.0000 0.0000 | 1.0000 0.0000 0.0000 0.0000 ...] (152 values)"),
            std::string::npos)
      << text;
  EXPECT_LT(text.size(), 600u) << "a summary is a few lines, not every value";
  EXPECT_EQ(text.back(), '\n');
}

TEST(MessageSummary, FullAppendsEveryValue) {
  SummaryOptions options;
  options.full = true;
  const std::string text = summarize(Envelope{Topic{TopicKind::kPose, "walker"}, pose_frame(38)}, options);
  std::size_t count = 0;
  for (std::size_t at = text.find("rotations_wxyz: "); at != std::string::npos; at = text.find("rotations_wxyz: ", at + 1))
    ++count;
  EXPECT_EQ(count, 152u);
}

TEST(MessageSummary, AgeAppearsWhenTheReceiveTimeIsKnown) {
  SummaryOptions options;
  options.receive_time = std::chrono::system_clock::time_point(std::chrono::seconds(1'700'000'000)) +
                         std::chrono::microseconds(130'456);
  const std::string text = summarize(Envelope{Topic{TopicKind::kPose, "walker"}, pose_frame(2)}, options);
  EXPECT_NE(text.find("age 5.0 ms"), std::string::npos) << text;
}

TEST(MessageSummary, PredictedWindowShowsFramesJointsModelAndStyle) {
  msgs::PredictedWindow w;
  *w.mutable_header() = header(3, "node-1");
  w.set_first_frame_index(100);
  w.set_model_id("bandai2-meta-v1@3f2a9c");
  w.mutable_style()->set_source(msgs::STYLE_SOURCE_PRESET);
  w.mutable_style()->set_name("proud");
  w.mutable_compute_latency()->set_nanos(4'200'000);
  msgs::PoseClip& clip = *w.mutable_frames();
  clip.set_frame_count(60);
  clip.set_joint_count(32);
  clip.set_frame_time_s(1.0 / 30);
  for (int i = 0; i < 60 * 3; ++i) clip.add_root_positions(i);
  for (int i = 0; i < 60 * 32 * 4; ++i) clip.add_rotations_wxyz(i % 4 == 0 ? 1.0 : 0.0);
  for (int i = 0; i < 60 * 32 * 3; ++i) w.add_joint_positions(0.5);
  const std::string text = summarize(Envelope{Topic{TopicKind::kPrediction, "S1"}, w});
  EXPECT_NE(text.find("first_frame 100"), std::string::npos) << text;
  EXPECT_NE(text.find("60 frames x 32 joints  frame_time 33.333 ms (30.00 fps)"), std::string::npos) << text;
  EXPECT_NE(text.find("(7680 values)"), std::string::npos) << text;
  EXPECT_NE(text.find("(5760 values)"), std::string::npos) << text;
  EXPECT_NE(text.find("model \"bandai2-meta-v1@3f2a9c\"  style preset \"proud\"  compute_latency 4.2 ms"),
            std::string::npos)
      << text;
  EXPECT_LT(text.size(), 1000u) << text;
}

TEST(MessageSummary, NodeStatusShowsTheAuthenticatorsCountsAndLastRefusal) {
  msgs::NodeStatus st;
  *st.mutable_header() = header(7, "node-1");
  st.set_model_id("bandai-locomotion@1");
  const std::string plain = summarize(Envelope{Topic{TopicKind::kStatus, "node-1"}, st});
  EXPECT_EQ(plain.find("auth:"), std::string::npos) << "no auth line without CURVE:\n" << plain;

  msgs::AuthStatus& a = *st.mutable_auth();
  a.set_publishers_accepted(2);
  a.set_publishers_rejected(5);
  a.set_allowed_publishers(1);
  a.set_subscribers_accepted(3);
  a.set_last_rejected_key("rq:rM>}U?@Lns47E1%kR.o@n%FcmmsL/@{H8]yf7");
  a.set_last_rejected_address("127.0.0.1");
  a.set_last_rejected_reason("key not in the publishers' allow-list");
  const std::string text = summarize(Envelope{Topic{TopicKind::kStatus, "node-1"}, st});
  EXPECT_NE(text.find("  auth: publishers 2 accepted, 5 rejected (1 allowed)  subscribers 3 accepted, 0 rejected "
                      "(any CURVE client)\n"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("  last rejected: key rq:rM>}U?@Lns47E1%kR.o@n%FcmmsL/@{H8]yf7 from 127.0.0.1: key not in the "
                      "publishers' allow-list\n"),
            std::string::npos)
      << text;
}

TEST(MessageSummary, RejectedMessageIsOneLineWithTheReason) {
  EXPECT_EQ(summarize(DecodeFailure{DecodeError::kUnparsable, "pose/S1", "pose/S1: not a PoseFrame"}),
            "pose/S1  REJECTED unparsable: pose/S1: not a PoseFrame");
}

TEST(MessageSummary, JsonUsesProtoFieldNamesAndPrintsZeros) {
  msgs::PoseFrame m = pose_frame(1);
  m.set_frame_index(0);
  const std::string json = message_to_json(m);
  EXPECT_NE(json.find("\"frame_index\":\"0\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"publisher_id\":\"sim\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"capture_time\":\"2023-11-14T22:13:20.123456789Z\""), std::string::npos) << json;
  EXPECT_EQ(json.find('\n'), std::string::npos);
}

TEST(MessageSummary, TimestampsAndWireTextAreFormattedForLogs) {
  google::protobuf::Timestamp t;
  EXPECT_EQ(format_timestamp(t), "(unset)");
  t.set_seconds(1'700'000'000);
  t.set_nanos(999'999'999);
  EXPECT_EQ(format_timestamp(t), "2023-11-14T22:13:20.999Z");
  t.set_nanos(-1);
  EXPECT_EQ(format_timestamp(t).rfind("(invalid", 0), 0u);
  EXPECT_EQ(printable_wire_text(""), "(empty)");
  EXPECT_EQ(printable_wire_text(std::string("a\0b\n", 4)), "a?b?");
  EXPECT_EQ(printable_wire_text("abcdef", 3), "abc...");
}

}  // namespace
}  // namespace stylecast::transport
