// PUB/SUB over inproc, ipc and tcp. No fixed ports (bind to *, read the endpoint back) and
// no sleep-and-hope: a subscription reaches the publisher asynchronously (slow joiner), so
// the tests re-send until the subscriber sees a message, under a bounded deadline.
#include <gtest/gtest.h>
#include <netdb.h>
#include <sys/socket.h>

#include <atomic>
#include <chrono>
#include <thread>
#include <regex>

#include "stylecast/transport/socket.hpp"
#include "stylecast/transport/topic_stats.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr auto kHandshakeDeadline = 5s;

// Calls send() then waits up to 10 ms for a message, until one arrives or the deadline.
template <typename Send>
std::optional<Result<Envelope, DecodeFailure>> receive_while_sending(Subscriber& sub, Send&& send,
                                                                     Clock::duration deadline = kHandshakeDeadline) {
  const auto until = Clock::now() + deadline;
  while (Clock::now() < until) {
    send();
    if (auto got = sub.receive(10ms)) return got;
  }
  return std::nullopt;
}

// Reads everything already queued (the handshake may leave several copies).
int drain(Subscriber& sub, std::chrono::milliseconds quiet = 50ms) {
  int n = 0;
  while (sub.receive_raw(quiet)) ++n;
  return n;
}

TEST(Socket, InprocDeliversAPoseFrame) {
  Context context;
  Publisher pub(context, "test-pub");
  EXPECT_EQ(pub.bind("inproc://poses"), "inproc://poses");
  Subscriber sut(context);
  sut.connect("inproc://poses");
  sut.subscribe(pose_topic("S1"));

  const msgs::PoseFrame sent = test::sample_pose_msg();
  auto got = receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), sent); });
  ASSERT_TRUE(got) << "nothing received within " << std::chrono::duration<double>(kHandshakeDeadline).count() << " s";
  ASSERT_TRUE(*got) << got->error().message;
  EXPECT_EQ((*got)->topic, (Topic{TopicKind::kPose, "S1"}));
  EXPECT_EQ(std::get<msgs::PoseFrame>((*got)->message).SerializeAsString(), sent.SerializeAsString());
}

TEST(Socket, TcpWildcardBindReportsTheActualPort) {
  Context context;
  Publisher pub(context, "test-pub");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  std::smatch match;
  ASSERT_TRUE(std::regex_match(endpoint, match, std::regex(R"(tcp://127\.0\.0\.1:(\d+))"))) << endpoint;
  EXPECT_GT(std::stoi(match[1]), 0);

  Subscriber sut(context);
  sut.connect(endpoint);
  sut.subscribe_prefix("skeleton/");
  const msgs::Skeleton sent = test::sample_skeleton_msg();
  auto got = receive_while_sending(sut, [&] { pub.publish(skeleton_topic("S1"), sent); });
  ASSERT_TRUE(got);
  ASSERT_TRUE(*got) << got->error().message;
  EXPECT_EQ(std::get<msgs::Skeleton>((*got)->message).stable_id(), sent.stable_id());
}

TEST(Socket, IpcWildcardBindReportsThePath) {
  Context context;
  Publisher pub(context, "test-pub");
  const std::string endpoint = pub.bind("ipc://*");
  ASSERT_EQ(endpoint.rfind("ipc://", 0), 0u) << endpoint;
  ASSERT_NE(endpoint, "ipc://*");
  Subscriber sut(context);
  sut.connect(endpoint);
  sut.subscribe(status_topic("node-1"));
  auto got = receive_while_sending(sut, [&] { pub.publish(status_topic("node-1"), test::sample_status_msg()); });
  ASSERT_TRUE(got);
  ASSERT_TRUE(*got) << got->error().message;
  EXPECT_EQ((*got)->topic.kind, TopicKind::kStatus);
}

TEST(Socket, FanInSubscriberBindsPublishersConnect) {
  Context context;
  Subscriber sut(context);
  const std::string endpoint = sut.bind("tcp://127.0.0.1:*");
  sut.subscribe_prefix("");
  Publisher pub(context, "ui");
  pub.connect(endpoint);
  auto got = receive_while_sending(sut, [&] { pub.publish(style_topic("S1"), test::sample_style_demo_preset()); });
  ASSERT_TRUE(got);
  ASSERT_TRUE(*got) << got->error().message;
  EXPECT_EQ(std::get<msgs::StyleDemo>((*got)->message).preset(), "elderly");
}

// ZeroMQ matches prefixes: "pose/S1" also matches "pose/S10". subscribe() is exact.
TEST(Socket, ExactSubscriptionIgnoresLongerTopicsWithThePrefix) {
  Context context;
  Publisher pub(context, "test-pub");
  pub.bind("inproc://exact");
  Subscriber sut(context);
  sut.connect("inproc://exact");
  sut.subscribe(pose_topic("S1"));
  Subscriber all(context);
  all.connect("inproc://exact");
  all.subscribe_prefix("pose/");

  msgs::PoseFrame s10 = test::sample_pose_msg();
  s10.mutable_header()->set_subject_id("S10");
  const msgs::PoseFrame s1 = test::sample_pose_msg();
  // Handshake both subscribers, then send S10 before S1: sut must skip S10.
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), s1); }));
  ASSERT_TRUE(receive_while_sending(all, [&] { pub.publish(pose_topic("S1"), s1); }));
  drain(sut);
  drain(all);
  pub.publish(pose_topic("S10"), s10);
  pub.publish(pose_topic("S1"), s1);

  auto got = sut.receive(1s);
  ASSERT_TRUE(got && *got);
  EXPECT_EQ((*got)->topic.name, "S1");
  EXPECT_FALSE(sut.receive(50ms)) << "a second message arrived";
  auto first = all.receive(1s);
  ASSERT_TRUE(first && *first);
  EXPECT_EQ((*first)->topic.name, "S10");
}

TEST(Socket, AFloodOfUnwantedTopicsDoesNotHoldAReceiveBeyondItsTimeout) {
  // S10 matches the exact subscription S1 as a ZeroMQ prefix: every such message reaches the
  // subscriber and is dropped there. A receive must still return by its deadline while they
  // keep coming, or a node under such a flood would compute no windows.
  Context context;
  Publisher pub(context, "flood");
  pub.bind("inproc://flood");
  Subscriber sut(context);
  sut.connect("inproc://flood");
  sut.subscribe(pose_topic("S1"));
  msgs::PoseFrame s10 = test::sample_pose_msg();
  s10.mutable_header()->set_subject_id("S10");
  const msgs::PoseFrame s1 = test::sample_pose_msg();
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), s1); }));
  drain(sut);
  std::atomic<bool> stop{false};
  std::atomic<long> sent{0};
  const auto flood_end = Clock::now() + 3s;  // bounded: without the deadline check the test ends too
  std::thread flood([&] {  // the publisher is used by this thread alone from here on
    while (!stop.load() && Clock::now() < flood_end) {
      pub.publish(pose_topic("S10"), s10);
      sent.fetch_add(1);
    }
  });
  while (sent.load() < 1000) std::this_thread::yield();
  const auto t0 = Clock::now();
  for (int i = 0; i < 5; ++i) EXPECT_FALSE(sut.receive_raw(20ms).has_value());
  const auto elapsed = Clock::now() - t0;
  stop = true;
  flood.join();
  EXPECT_LT(elapsed, 1s) << "five 20-ms receives took " << std::chrono::duration<double>(elapsed).count() << " s";
}

TEST(Socket, MalformedMessageIsATypedErrorAndTheSocketKeepsWorking) {
  Context context;
  Publisher pub(context, "fault-injector");
  pub.bind("inproc://faults");
  Subscriber sut(context);
  sut.connect("inproc://faults");
  sut.subscribe(pose_topic("S1"));
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), test::sample_pose_msg()); }));
  drain(sut);

  pub.publish_raw({pose_topic("S1"), "stylecast.msgs.PoseFrame", "garbage!"});
  pub.publish_raw({pose_topic("S1")});
  pub.publish_raw({pose_topic("S1"), "a", "b", "c", "d", "e", "f", "g", "h", "i", "j"});
  pub.publish(pose_topic("S1"), test::sample_pose_msg());

  DecodeErrorCounts rejected;
  std::vector<DecodeError> errors;
  int valid = 0;
  while (auto got = sut.receive(200ms)) {
    if (*got) {
      ++valid;
    } else {
      rejected.add(got->error().error);
      errors.push_back(got->error().error);
    }
  }
  EXPECT_EQ(valid, 1);
  EXPECT_EQ(errors, (std::vector<DecodeError>{DecodeError::kUnparsable, DecodeError::kFrameCount,
                                              DecodeError::kFrameCount}));
}

TEST(Socket, ReceiveWithoutDataReturnsEmptyAfterTheTimeout) {
  Context context;
  Subscriber sut(context);
  sut.bind("inproc://silent");
  sut.subscribe_prefix("");
  const auto start = Clock::now();
  EXPECT_FALSE(sut.receive(50ms));
  const auto waited = Clock::now() - start;
  EXPECT_GE(waited, 50ms);
  EXPECT_LT(waited, 2s);
  EXPECT_FALSE(sut.receive_raw(0ms));
}

TEST(Socket, SocketFailuresThrowTransportError) {
  Context context;
  Publisher pub(context, "test-pub");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  Publisher second(context, "test-pub-2");
  try {
    second.bind(endpoint);
    FAIL() << "binding " << endpoint << " twice succeeded";
  } catch (const TransportError& e) {
    EXPECT_EQ(e.error_number(), EADDRINUSE);
    EXPECT_NE(std::string(e.what()).find(endpoint), std::string::npos) << e.what();
  }
  EXPECT_THROW(second.bind("udp://127.0.0.1:5"), TransportError);
  EXPECT_THROW(second.connect("127.0.0.1:5555"), TransportError);
  EXPECT_THROW(second.bind("tcp://no-such-interface-xyz:*"), TransportError);
}

TEST(Socket, PublishingMisuseThrows) {
  Context context;
  Publisher pub(context, "test-pub");
  EXPECT_THROW(pub.publish("pose/S 1", test::sample_pose_msg()), std::invalid_argument);
  EXPECT_THROW(pub.publish(skeleton_topic("S1"), test::sample_pose_msg()), std::invalid_argument);
  EXPECT_THROW(Publisher(context, "bad id"), std::invalid_argument);
  SocketOptions small;
  small.max_message_bytes = 64;
  Publisher limited(context, "limited", small);
  EXPECT_THROW(limited.publish(prediction_topic("S1"), test::sample_window_msg()), std::length_error);
}

TEST(Socket, StampNumbersMessagesPerTopic) {
  Context context;
  Publisher sut(context, "sim");
  msgs::Header h;
  h.set_subject_id("S1");
  sut.stamp("pose/S1", h);
  EXPECT_EQ(h.sequence(), 1u);
  sut.stamp("pose/S1", h);
  EXPECT_EQ(h.sequence(), 2u);
  sut.stamp("pose/S2", h);
  EXPECT_EQ(h.sequence(), 1u);
  EXPECT_EQ(h.publisher_id(), "sim");
  EXPECT_EQ(h.subject_id(), "S1");
  EXPECT_TRUE(h.has_publish_time());
  EXPECT_GT(h.publish_time().seconds(), 1'700'000'000);
}

TEST(Socket, ForgottenTopicsFreeTheirCounterAndRestartAtOne) {
  Context context;
  Publisher sut(context, "node");
  msgs::Header h;
  for (int i = 0; i < 1000; ++i) sut.stamp("prediction/S" + std::to_string(i), h);
  sut.stamp("prediction/S0", h);
  EXPECT_EQ(h.sequence(), 2u);
  EXPECT_EQ(sut.topics_stamped(), 1000u);
  for (int i = 0; i < 1000; ++i) sut.forget("prediction/S" + std::to_string(i));
  sut.forget("prediction/never-stamped");
  EXPECT_EQ(sut.topics_stamped(), 0u);
  sut.stamp("prediction/S0", h);
  EXPECT_EQ(h.sequence(), 1u);
}

// With nobody reading, a PUB/SUB pair over inproc queues at most about SNDHWM + RCVHWM
// messages; the rest are dropped, and publishing never blocks.
TEST(Socket, HighWaterMarksBoundTheQueue) {
  Context context;
  SocketOptions options;
  options.send_high_water_mark = 10;
  options.receive_high_water_mark = 10;
  Publisher pub(context, "flood", options);
  pub.bind("inproc://flood");
  Subscriber sut(context, options);
  sut.connect("inproc://flood");
  sut.subscribe_prefix("pose/");
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("handshake"), [] {
    msgs::PoseFrame m = test::sample_pose_msg();
    m.mutable_header()->set_subject_id("handshake");
    return m;
  }()); }));
  drain(sut);

  // The subscriber stalls while 1000 sequence-numbered messages go out: publishing never
  // blocks, the queue holds what the high-water marks allow, and the rest is dropped.
  constexpr int kSent = 1000;
  auto send = [&](int i) {
    msgs::PoseFrame m = test::sample_pose_msg(static_cast<std::uint64_t>(i));
    m.mutable_header()->set_subject_id("S1");
    pub.stamp(pose_topic("S1"), *m.mutable_header());
    pub.publish(pose_topic("S1"), m);
  };
  const auto start = Clock::now();
  for (int i = 0; i < kSent; ++i) send(i);
  EXPECT_LT(Clock::now() - start, 5s) << "publishing blocked";
  TopicStatistics stats;
  int received = 0;
  auto take = [&](std::chrono::milliseconds quiet) {
    while (auto got = sut.receive(quiet)) {
      ASSERT_TRUE(*got) << got->error().message;
      stats.feed(**got, Clock::now());
      ++received;
    }
  };
  take(100ms);
  const int queued = received;
  // Resumed: one more message, and the receiver's gap detector accounts for every drop.
  const auto resumed = receive_while_sending(sut, [&] { send(kSent); });
  ASSERT_TRUE(resumed && *resumed);
  stats.feed(**resumed, Clock::now());
  ++received;
  take(50ms);
  std::cout << "[ hwm       ] " << queued << " of " << kSent << " queued with SNDHWM = RCVHWM = 10\n";
  EXPECT_GT(queued, 0);
  EXPECT_LE(queued, 2 * (options.send_high_water_mark + options.receive_high_water_mark));
  const SequenceCounts c = stats.report(pose_topic("S1"))->sequence;
  const std::uint64_t sent_in_all = stats.report(pose_topic("S1"))->publishers.front().last_sequence;
  EXPECT_EQ(static_cast<std::uint64_t>(received) + c.missing, sent_in_all) << "every drop is counted, exactly";
  EXPECT_EQ(c.missing, static_cast<std::uint64_t>(kSent - queued)) << "the drops are what did not fit the queue";
  EXPECT_EQ(c.duplicates + c.out_of_order + c.restarts, 0u);
}

// ZMQ_MAXMSGSIZE: the subscriber drops a connection that sends an oversize frame; the
// socket survives, reconnects, and later messages arrive.
TEST(Socket, OversizeMessageIsDroppedByTheSubscriberWhichKeepsWorking) {
  Context context;
  Publisher pub(context, "test-pub");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  SocketOptions small;
  small.max_message_bytes = 1024;
  Subscriber sut(context, small);
  sut.connect(endpoint);
  sut.subscribe_prefix("");
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), test::sample_pose_msg()); }));
  drain(sut);

  const std::string oversize(4096, 'x');
  pub.publish_raw({pose_topic("S1"), "stylecast.msgs.PoseFrame", oversize});
  std::optional<Result<Envelope, DecodeFailure>> after;
  const auto until = Clock::now() + kHandshakeDeadline;
  int oversize_seen = 0;
  while (Clock::now() < until) {
    if (auto raw = sut.receive_raw(10ms)) {
      if (raw->size() == 3 && raw->at(2).size() > small.max_message_bytes) ++oversize_seen;
      if (decode(*raw)) {
        after = decode(*raw);
        break;
      }
      continue;
    }
    pub.publish(pose_topic("S1"), test::sample_pose_msg());
  }
  EXPECT_EQ(oversize_seen, 0);
  ASSERT_TRUE(after) << "no message after the oversize one within the deadline";
  EXPECT_TRUE(*after);
  EXPECT_EQ(sut.restored_connection_count(), 1u);
}

// zmq_poll looks ahead: it takes the first frame of the next message off its connection
// before the caller asks for it. libzmq 4.3 aborts the process ("!_more", src/fq.cpp) if
// that connection is then disconnected before the rest is read, which the subscriber's
// connection repair once did when a publisher closed right after its last message while the
// subscriber waited in poll (the repair now reads first, and leaves connections that libzmq
// reconnects by itself alone). Every round must end with that last message read, whole.
TEST(Socket, APublisherClosingRightAfterItsLastMessageNeverAbortsTheSubscriber) {
  constexpr int kRounds = 60;
  msgs::PoseFrame last_frame = test::sample_pose_msg();
  last_frame.mutable_header()->set_subject_id("last");
  for (int round = 0; round < kRounds; ++round) {
    Context subscriber_context;
    Subscriber sut(subscriber_context);
    sut.subscribe_prefix("");
    Context publisher_context;
    auto pub = std::make_unique<Publisher>(publisher_context, "closing");
    pub->set_linger(1000ms);
    const std::string endpoint = pub->bind("tcp://127.0.0.1:*");
    sut.connect(endpoint);
    ASSERT_TRUE(receive_while_sending(sut, [&] { pub->publish(pose_topic("S1"), test::sample_pose_msg()); }));
    drain(sut, 20ms);
    // The subscriber waits in poll while the last message and the close arrive.
    std::thread last([&] {
      std::this_thread::yield();
      pub->publish(pose_topic("last"), last_frame);
      pub.reset();
    });
    bool got_last = false;
    const auto until = Clock::now() + kHandshakeDeadline;
    while (!got_last && Clock::now() < until)
      if (auto got = sut.receive(50ms)) got_last = *got && (*got)->topic.name == "last";
    last.join();
    ASSERT_TRUE(got_last) << "round " << round << ": the last message was lost";
  }
}

// A publisher that sends faster than the subscriber reads and then exits: everything it sent
// is read, although its connection is gone by then (libzmq reconnects by itself; the
// subscriber must not drop the connection, and its queue with it, to restore it).
TEST(Socket, APublisherThatExitsLeavesEverythingItSentToBeRead) {
  Context subscriber_context;
  SocketOptions options;
  options.receive_high_water_mark = 0;
  Subscriber sut(subscriber_context, options);
  sut.subscribe_prefix("pose/");
  constexpr int kSent = 2000;
  {
    Context publisher_context;
    SocketOptions unlimited;
    unlimited.send_high_water_mark = 0;
    Publisher pub(publisher_context, "exiting", unlimited);
    pub.set_linger(5000ms);
    const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
    sut.connect(endpoint);
    ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("warmup"), test::sample_pose_msg()); }));
    drain(sut, 20ms);
    for (int i = 0; i < kSent; ++i) pub.publish(pose_topic("S1"), test::sample_pose_msg(static_cast<std::uint64_t>(i)));
  }  // the publisher's context ends: its linger hands everything over, then the connection closes
  int received = 0;
  while (auto got = sut.receive(500ms)) {
    ASSERT_TRUE(*got) << got->error().message;
    received += (*got)->topic.name == "S1";
  }
  EXPECT_EQ(received, kSent);
  EXPECT_EQ(sut.restored_connection_count(), 0u) << "libzmq reconnects after a close by itself";
}

// Payload sweep over tcp, 1 KB up to the configured maximum: every size arrives
// byte-identical and decodes; one byte more is refused by the sender (Publisher::publish) and,
// sent raw by a rogue publisher, by the receiver (the connection is dropped and restored,
// counted), while a second publisher's messages keep arriving.
TEST(Socket, PayloadsUpToTheMaximumArriveByteIdenticalAndOneByteMoreIsRefused) {
  Context context;
  Publisher pub(context, "sweep");
  Publisher rogue(context, "rogue");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  const std::string rogue_endpoint = rogue.bind("tcp://127.0.0.1:*");
  Subscriber sut(context);
  sut.connect(endpoint);
  sut.connect(rogue_endpoint);
  sut.subscribe_prefix("style/");
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(style_topic("S1"), test::sample_style_demo_preset()); }));
  ASSERT_TRUE(receive_while_sending(sut, [&] { rogue.publish(style_topic("R1"), test::sample_style_demo_preset()); }));
  drain(sut);

  // StyleDemo clips: about 1 KB (30 joints, 1 frame), then 1024-joint clips of 1, 8 and 64
  // frames, and the largest that fits the maximum (frames by bisection on the encoded size).
  auto demo_of = [&](int joints, int frames) {
    msgs::StyleDemo m = test::sample_style_demo_preset();
    *m.mutable_demonstration() =
        clip_to_msg(PoseLayout{1, joints}, test::sample_poses(joints, frames), 1.0 / 30);
    return m;
  };
  constexpr int kJoints = 1024;
  int lo = 1, hi = 512;
  while (lo + 1 < hi) {
    const int mid = (lo + hi) / 2;
    (demo_of(kJoints, mid).ByteSizeLong() <= kDefaultMaxMessageBytes ? lo : hi) = mid;
  }
  std::vector<msgs::StyleDemo> sweep = {demo_of(30, 1), demo_of(kJoints, 1), demo_of(kJoints, 8),
                                        demo_of(kJoints, 64), demo_of(kJoints, lo)};
  EXPECT_GT(sweep.back().ByteSizeLong(), kDefaultMaxMessageBytes - 40 * kJoints) << "the largest is near the maximum";
  for (const msgs::StyleDemo& m : sweep) {
    SCOPED_TRACE(m.ByteSizeLong());
    pub.publish(style_topic("S1"), m);
    auto raw = sut.receive_raw(5s);
    ASSERT_TRUE(raw.has_value());
    ASSERT_EQ(raw->size(), 3u);
    EXPECT_EQ(raw->at(2), m.SerializeAsString());
    auto decoded = decode(*raw);
    ASSERT_TRUE(decoded) << decoded.error().message;
  }
  // The boundary itself, byte for byte: a frame of exactly the maximum is carried.
  const std::string exactly_max(kDefaultMaxMessageBytes, 'm');
  pub.publish_raw({style_topic("S1"), "stylecast.msgs.StyleDemo", exactly_max});
  auto at_max = sut.receive_raw(5s);
  ASSERT_TRUE(at_max.has_value()) << "a payload of exactly the maximum was not carried";
  EXPECT_EQ(at_max->at(2), exactly_max);
  // One byte over: the sender refuses...
  const msgs::StyleDemo over = demo_of(kJoints, hi);
  ASSERT_GT(over.ByteSizeLong(), kDefaultMaxMessageBytes);
  EXPECT_THROW(pub.publish(style_topic("S1"), over), std::length_error);
  // ...and a raw frame of max + 1 bytes from the rogue is refused by the receiver.
  rogue.publish_raw({style_topic("R1"), "stylecast.msgs.StyleDemo", std::string(kDefaultMaxMessageBytes + 1, 'x')});
  std::uint64_t from_pub = 0, oversize = 0;
  const auto until = Clock::now() + kHandshakeDeadline;
  while ((from_pub < 3 || sut.restored_connection_count() == 0) && Clock::now() < until) {
    pub.publish(style_topic("S1"), test::sample_style_demo_preset());
    while (auto raw = sut.receive_raw(10ms)) {
      if (raw->size() == 3 && raw->at(2).size() > kDefaultMaxMessageBytes) ++oversize;
      if (raw->front() == style_topic("S1")) ++from_pub;
    }
  }
  EXPECT_EQ(oversize, 0u);
  EXPECT_EQ(sut.restored_connection_count(), 1u) << "the rogue's connection was dropped and restored once";
  EXPECT_GE(from_pub, 3u) << "the other publisher stopped getting through";
}

// Host-name endpoints need a resolver entry for "localhost"; a bare chroot or container may
// have no /etc/hosts at all. Those tests say so and skip instead of timing out.
bool localhost_resolves() {
  addrinfo hints{};
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const int rc = getaddrinfo("localhost", nullptr, &hints, &found);
  if (found) freeaddrinfo(found);
  return rc == 0;
}

#define SKIP_WITHOUT_LOCALHOST() \
  if (!localhost_resolves()) GTEST_SKIP() << "\"localhost\" does not resolve here (no /etc/hosts?)"

// libzmq reports the dropped connection under its numeric address: only that publisher's
// connection is restored, also when another endpoint is named by host.
TEST(Socket, OnlyTheConnectionThatSentAnOversizeMessageIsRestored) {
  SKIP_WITHOUT_LOCALHOST();
  Context context;
  Publisher faulty(context, "faulty");
  Publisher healthy(context, "healthy");
  const std::string faulty_endpoint = faulty.bind("tcp://127.0.0.1:*");
  const std::string healthy_endpoint = healthy.bind("tcp://127.0.0.1:*");
  const std::string healthy_by_name = "tcp://localhost:" + healthy_endpoint.substr(healthy_endpoint.rfind(':') + 1);
  SocketOptions small;
  small.max_message_bytes = 1024;
  Subscriber sut(context, small);
  sut.connect(faulty_endpoint);
  sut.connect(healthy_by_name);
  sut.subscribe(pose_topic("S1"));
  sut.subscribe(pose_topic("S2"));
  msgs::PoseFrame s2 = test::sample_pose_msg();
  s2.mutable_header()->set_subject_id("S2");
  auto handshake = [&](Publisher& pub, const std::string& subject, const msgs::PoseFrame& m) {
    const auto until = Clock::now() + kHandshakeDeadline;
    while (Clock::now() < until) {
      pub.publish(pose_topic(subject), m);
      while (auto got = sut.receive(10ms))
        if (*got && (*got)->topic.name == subject) return true;
    }
    return false;
  };
  ASSERT_TRUE(handshake(faulty, "S1", test::sample_pose_msg()));
  ASSERT_TRUE(handshake(healthy, "S2", s2));

  faulty.publish_raw({pose_topic("S1"), "stylecast.msgs.PoseFrame", std::string(4096, 'x')});
  ASSERT_TRUE(handshake(faulty, "S1", test::sample_pose_msg())) << "the faulty publisher's connection stayed down";
  EXPECT_EQ(sut.restored_connection_count(), 1u) << "the host-name endpoint was reconnected too";
  ASSERT_TRUE(handshake(healthy, "S2", s2));
}

TEST(Socket, AnEndpointGivenByHostNameIsRestoredToo) {
  SKIP_WITHOUT_LOCALHOST();
  Context context;
  Publisher pub(context, "faulty");
  const std::string endpoint = pub.bind("tcp://127.0.0.1:*");
  SocketOptions small;
  small.max_message_bytes = 1024;
  Subscriber sut(context, small);
  sut.connect("tcp://localhost:" + endpoint.substr(endpoint.rfind(':') + 1));
  sut.subscribe(pose_topic("S1"));
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), test::sample_pose_msg()); }));
  drain(sut);
  pub.publish_raw({pose_topic("S1"), "stylecast.msgs.PoseFrame", std::string(4096, 'x')});
  auto got = receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), test::sample_pose_msg()); });
  ASSERT_TRUE(got && *got) << "the connection stayed down";
  EXPECT_EQ(sut.restored_connection_count(), 1u);
}

// inproc bypasses ZMQ_MAXMSGSIZE; the codec's bound still rejects the payload.
TEST(Socket, OversizeOverInprocIsRejectedByTheCodec) {
  Context context;
  Publisher pub(context, "test-pub");
  pub.bind("inproc://big");
  SocketOptions small;
  small.max_message_bytes = 1024;
  Subscriber sut(context, small);
  sut.connect("inproc://big");
  sut.subscribe_prefix("");
  ASSERT_TRUE(receive_while_sending(sut, [&] { pub.publish(pose_topic("S1"), test::sample_pose_msg()); }));
  drain(sut);
  pub.publish_raw({pose_topic("S1"), "stylecast.msgs.PoseFrame", std::string(4096, 'x')});
  auto got = sut.receive(1s);
  ASSERT_TRUE(got);
  ASSERT_FALSE(*got);
  EXPECT_EQ(got->error().error, DecodeError::kOversize);
}

TEST(Socket, ContextMayGoOutOfScopeBeforeItsSockets) {
  std::optional<Publisher> pub;
  std::optional<Subscriber> sub;
  {
    Context context;
    pub.emplace(context, "test-pub");
    sub.emplace(context);
  }
  pub->bind("inproc://orphan");
  sub->connect("inproc://orphan");
  sub->subscribe_prefix("");
  auto got = receive_while_sending(*sub, [&] { pub->publish(pose_topic("S1"), test::sample_pose_msg()); });
  ASSERT_TRUE(got && *got);
}

}  // namespace
}  // namespace stylecast::transport
