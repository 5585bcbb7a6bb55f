// LatchedPublisher: a subscriber that joins after the state was published gets it within 1 s.
#include <gtest/gtest.h>

#include <chrono>

#include "stylecast/transport/latched_publisher.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

TEST(LatchedPublisher, LateSubscriberGetsTheStateWithinOneSecond) {
  Context context;
  Publisher pub(context, "sim");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  LatchedPublisher sut(pub, 250ms);
  msgs::Skeleton skeleton = test::sample_skeleton_msg();
  pub.stamp(skeleton_topic("S1"), *skeleton.mutable_header());
  sut.publish(skeleton_topic("S1"), skeleton);  // nobody is listening yet: lost

  Subscriber late(context);
  const auto joined = Clock::now();
  late.connect(endpoint);
  late.subscribe(skeleton_topic("S1"));
  std::optional<Result<Envelope, DecodeFailure>> got;
  while (!got && Clock::now() - joined < 2s) {
    sut.poll();
    got = late.receive(10ms);
  }
  const auto waited = Clock::now() - joined;
  ASSERT_TRUE(got) << "the latched skeleton never arrived";
  ASSERT_TRUE(*got) << got->error().message;
  EXPECT_LT(waited, 1s);
  std::cout << "[ latched   ] late subscriber had the skeleton after "
            << std::chrono::duration_cast<std::chrono::milliseconds>(waited).count() << " ms\n";
  const auto& received = std::get<msgs::Skeleton>((*got)->message);
  EXPECT_EQ(received.header().sequence(), skeleton.header().sequence()) << "a re-send is the same message";
  EXPECT_EQ(received.SerializeAsString(), skeleton.SerializeAsString());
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
