// LatchedPublisher: a subscriber that joins after the state was published gets it within 1 s.
#include <gtest/gtest.h>

#include <chrono>

#include "stylecast/transport/latched_publisher.hpp"
#include "stylecast/transport/topic_stats.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(LatchedPublisher, LateSubscriberGetsTheStateWithinOneSecond) {
  // The slow joiner: skeleton and style were published before anyone listened; poses stream
  // at 100 Hz. A late subscriber has both latched messages within 1 s, and from its first
  // pose on it misses none (the receivers' gap detector).
  Context context;
  Publisher pub(context, "sim");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  LatchedPublisher sut(pub, 250ms);
  msgs::Skeleton skeleton = test::sample_skeleton_msg();
  pub.stamp(skeleton_topic("S1"), *skeleton.mutable_header());
  sut.publish(skeleton_topic("S1"), skeleton);  // nobody is listening yet: lost
  msgs::StyleDemo style = test::sample_style_demo_preset();
  pub.stamp(style_topic("S1"), *style.mutable_header());
  sut.publish(style_topic("S1"), style);
  std::uint64_t frame = 0;
  auto send_pose = [&] {
    msgs::PoseFrame pose = test::sample_pose_msg(frame++);
    pose.mutable_header()->set_subject_id("S1");
    pub.stamp(pose_topic("S1"), *pose.mutable_header());
    pub.publish(pose_topic("S1"), pose);
  };

  Subscriber late(context);
  const auto joined = Clock::now();
  late.connect(endpoint);
  late.subscribe(skeleton_topic("S1"));
  late.subscribe(style_topic("S1"));
  late.subscribe(pose_topic("S1"));
  std::optional<msgs::Skeleton> got_skeleton;
  std::optional<msgs::StyleDemo> got_style;
  std::optional<Clock::duration> skeleton_after, style_after;
  TopicStatistics poses;
  std::uint64_t poses_received = 0;
  auto next_pose = Clock::now();
  while ((!got_skeleton || !got_style || poses_received < 50) && Clock::now() - joined < 3s) {
    if (Clock::now() >= next_pose) {
      send_pose();
      next_pose += 10ms;
    }
    sut.poll();
    auto got = late.receive(2ms);
    if (!got) continue;
    ASSERT_TRUE(*got) << got->error().message;
    const auto at = Clock::now() - joined;
    if (const auto* k = std::get_if<msgs::Skeleton>(&(*got)->message); k && !got_skeleton) got_skeleton = *k, skeleton_after = at;
    if (const auto* d = std::get_if<msgs::StyleDemo>(&(*got)->message); d && !got_style) got_style = *d, style_after = at;
    if (std::holds_alternative<msgs::PoseFrame>((*got)->message)) {
      poses.feed(**got, Clock::now());
      ++poses_received;
    }
  }
  ASSERT_TRUE(got_skeleton) << "the latched skeleton never arrived";
  ASSERT_TRUE(got_style) << "the latched style never arrived";
  EXPECT_LT(*skeleton_after, 1s);
  EXPECT_LT(*style_after, 1s);
  std::cout << "[ latched   ] late subscriber had the skeleton after "
            << std::chrono::duration_cast<std::chrono::milliseconds>(*skeleton_after).count() << " ms, the style after "
            << std::chrono::duration_cast<std::chrono::milliseconds>(*style_after).count() << " ms\n";
  EXPECT_EQ(got_skeleton->header().sequence(), skeleton.header().sequence()) << "a re-send is the same message";
  EXPECT_EQ(got_skeleton->SerializeAsString(), skeleton.SerializeAsString());
  EXPECT_EQ(got_style->SerializeAsString(), style.SerializeAsString());
  ASSERT_GE(poses_received, 50u);
  const SequenceCounts c = poses.report(pose_topic("S1"))->sequence;
  EXPECT_TRUE(c.clean()) << "missing " << c.missing << ", duplicates " << c.duplicates << " after the first pose";
}

TEST(LatchedPublisher, PollResendsOnlyWhenThePeriodHasPassed) {
  Context context;
  Publisher pub(context, "sim");
  pub.bind("inproc://latched");
  LatchedPublisher sut(pub, 100ms);
  const auto t0 = Clock::now();
  EXPECT_EQ(sut.next_due(), Clock::time_point::max());
  sut.publish(skeleton_topic("S1"), test::sample_skeleton_msg(), t0);
  sut.publish(style_topic("S1"), test::sample_style_demo_preset(), t0 + 50ms);
  EXPECT_EQ(sut.size(), 2u);
  EXPECT_EQ(sut.next_due(), t0 + 100ms);
  EXPECT_EQ(sut.poll(t0 + 99ms), 0u);
  EXPECT_EQ(sut.poll(t0 + 100ms), 1u);
  EXPECT_EQ(sut.poll(t0 + 150ms), 1u);
  EXPECT_EQ(sut.poll(t0 + 160ms), 0u);
  EXPECT_EQ(sut.next_due(), t0 + 200ms);
  sut.forget(skeleton_topic("S1"));
  EXPECT_EQ(sut.size(), 1u);
  EXPECT_EQ(sut.poll(t0 + 10s), 1u);
}

TEST(LatchedPublisher, ANewMessageReplacesTheTopicsState) {
  Context context;
  Publisher pub(context, "ui");
  pub.bind("inproc://replace");
  LatchedPublisher sut(pub, 1ms);
  sut.publish(style_topic("S1"), test::sample_style_demo_preset());
  sut.publish(style_topic("S1"), test::sample_style_demo_clear());
  EXPECT_EQ(sut.size(), 1u);
  // Joins after both: whatever it receives comes from poll(), i.e. the latest state.
  Subscriber sub(context);
  sub.connect("inproc://replace");
  sub.subscribe(style_topic("S1"));
  std::optional<Result<Envelope, DecodeFailure>> got;
  const auto until = Clock::now() + 5s;
  while (!got && Clock::now() < until) {
    sut.poll();
    got = sub.receive(5ms);
  }
  ASSERT_TRUE(got && *got);
  EXPECT_TRUE(std::get<msgs::StyleDemo>((*got)->message).has_clear());
}

TEST(LatchedPublisher, RejectsWhatPublisherRejects) {
  Context context;
  Publisher pub(context, "sim");
  LatchedPublisher sut(pub);
  EXPECT_THROW(sut.publish(pose_topic("S1"), test::sample_skeleton_msg()), std::invalid_argument);
  EXPECT_EQ(sut.size(), 0u);
  EXPECT_THROW(LatchedPublisher(pub, 0ms), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::transport
