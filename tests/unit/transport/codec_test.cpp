// Wire codec: round trips of every message type, topic helpers, forward compatibility and
// robustness against arbitrary bytes. The malformed cases one by one: malformed_test.cpp.
#include <google/protobuf/util/message_differencer.h>
#include <gtest/gtest.h>

#include <random>
#include <type_traits>
#include <variant>

#include "stylecast/transport/codec.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

using google::protobuf::util::MessageDifferencer;

template <typename M>
void expect_round_trip(TopicKind kind, const M& original) {
  const std::string topic = make_topic(kind, kind == TopicKind::kStatus ? "node-1" : test::kSampleSubject);
  ASSERT_FALSE(validate(original)) << validate(original)->message;
  const Multipart frames = encode(topic, original);
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0], topic);
  EXPECT_EQ(frames[1], M::descriptor()->full_name());

  const auto sut = decode(frames);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EQ(sut->topic.kind, kind);
  const M* decoded = std::get_if<M>(&sut->message);
  ASSERT_NE(decoded, nullptr);
  EXPECT_TRUE(MessageDifferencer::Equals(original, *decoded)) << original.DebugString() << "\n---\n"
                                                              << decoded->DebugString();

  const auto typed = decode_as<M>(frames);
  ASSERT_TRUE(typed) << typed.error().message;
  EXPECT_TRUE(MessageDifferencer::Equals(original, *typed));
}

TEST(Codec, PoseFrameRoundTrips) { expect_round_trip(TopicKind::kPose, test::sample_pose_msg()); }
TEST(Codec, SkeletonRoundTrips) { expect_round_trip(TopicKind::kSkeleton, test::sample_skeleton_msg()); }
TEST(Codec, StyleDemoWithClipRoundTrips) { expect_round_trip(TopicKind::kStyle, test::sample_style_demo_clip()); }
TEST(Codec, StyleDemoWithPresetRoundTrips) { expect_round_trip(TopicKind::kStyle, test::sample_style_demo_preset()); }
TEST(Codec, StyleDemoClearRoundTrips) { expect_round_trip(TopicKind::kStyle, test::sample_style_demo_clear()); }
TEST(Codec, PredictedWindowRoundTrips) { expect_round_trip(TopicKind::kPrediction, test::sample_window_msg()); }
TEST(Codec, NodeStatusRoundTrips) { expect_round_trip(TopicKind::kStatus, test::sample_status_msg()); }

TEST(Codec, TopicKindsNameTheGeneratedTypes) {
  EXPECT_EQ(message_type_for(TopicKind::kPose), msgs::PoseFrame::descriptor()->full_name());
  EXPECT_EQ(message_type_for(TopicKind::kSkeleton), msgs::Skeleton::descriptor()->full_name());
  EXPECT_EQ(message_type_for(TopicKind::kStyle), msgs::StyleDemo::descriptor()->full_name());
  EXPECT_EQ(message_type_for(TopicKind::kPrediction), msgs::PredictedWindow::descriptor()->full_name());
  EXPECT_EQ(message_type_for(TopicKind::kStatus), msgs::NodeStatus::descriptor()->full_name());
}

TEST(Codec, DecodeErrorsMapOneToOneOntoRejectReasons) {
  std::set<int> reasons;
  std::set<std::string_view> names;
  for (const DecodeError e : kAllDecodeErrors) {
    reasons.insert(to_reject_reason(e));
    names.insert(to_string(e));
    EXPECT_NE(to_reject_reason(e), msgs::REJECT_REASON_UNSPECIFIED);
    EXPECT_EQ(msgs::RejectReason_Name(to_reject_reason(e)), "REJECT_REASON_" + [&] {
      std::string upper(to_string(e));
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      return upper;
    }());
  }
  EXPECT_EQ(reasons.size(), kAllDecodeErrors.size());
  EXPECT_EQ(names.size(), kAllDecodeErrors.size());
}

// A newer publisher may add fields: an older reader must ignore them, not reject.
TEST(Codec, UnknownFieldsFromANewerSchemaAreIgnored) {
  Multipart frames = encode(pose_topic(test::kSampleSubject), test::sample_pose_msg());
  frames[2] += std::string("\xa8\x06\x2a", 3);  // field 101, varint 42
  frames[2] += std::string("\xb2\x06\x03" "abc", 6);  // field 102, length-delimited "abc"
  const auto sut = decode(frames);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EQ(std::get<msgs::PoseFrame>(sut->message).frame_index(), 42u);
}

TEST(Codec, DecodeAsAnotherTypeIsWrongType) {
  const Multipart frames = encode(skeleton_topic(test::kSampleSubject), test::sample_skeleton_msg());
  const auto sut = decode_as<msgs::PoseFrame>(frames);
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().error, DecodeError::kWrongType);
  EXPECT_EQ(sut.error().topic, "skeleton/S1");
}

TEST(Codec, DecodeFailureNamesTopicTypeAndField) {
  msgs::PoseFrame m = test::sample_pose_msg();
  m.mutable_rotations_wxyz()->RemoveLast();
  const auto sut = decode(encode(pose_topic("S1"), m));
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().message,
            "pose/S1 (stylecast.msgs.PoseFrame): rotations_wxyz has 15 values, expected 4 * joint_count = 16");
}

// Random corruption of valid messages: decode must return (a value or an error) and never
// throw or crash. Run under STYLECAST_SANITIZE=ON to catch memory errors too.
TEST(Codec, RandomlyCorruptedMessagesNeverCrashTheDecoder) {
  const std::vector<Multipart> valid = {
      encode(pose_topic("S1"), test::sample_pose_msg()),
      encode(skeleton_topic("S1"), test::sample_skeleton_msg()),
      encode(style_topic("S1"), test::sample_style_demo_clip()),
      encode(prediction_topic("S1"), test::sample_window_msg()),
      encode(status_topic("node-1"), test::sample_status_msg()),
  };
  std::mt19937 rng(20240101);
  DecodeErrorCounts rejected;
  int accepted = 0;
  constexpr int kTrials = 4000;
  for (int trial = 0; trial < kTrials; ++trial) {
    Multipart frames = valid[trial % valid.size()];
    std::string& payload = frames[2];
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits && !payload.empty(); ++e) {
      const std::size_t at = rng() % payload.size();
      switch (rng() % 3) {
        case 0: payload[at] = static_cast<char>(rng()); break;             // overwrite a byte
        case 1: payload.erase(at, 1 + rng() % 8); break;                  // drop bytes
        case 2: payload.insert(at, 1, static_cast<char>(rng())); break;   // insert a byte
      }
    }
    Result<Envelope, DecodeFailure> sut = Failure{DecodeFailure{DecodeError::kFrameCount, {}, {}}};
    ASSERT_NO_THROW(sut = decode(frames)) << "trial " << trial;
    if (sut) {
      ++accepted;
      // What is accepted is a valid message in every respect: its re-encoding decodes to the
      // same message (no field the validator let through is lost or changed on the way).
      const Envelope& env = sut.value();
      std::visit(
          [&](const auto& msg) {
            const Multipart again = encode(frames[0], msg);
            const auto redecoded = decode(again);
            ASSERT_TRUE(redecoded) << "trial " << trial << ": " << redecoded.error().message;
            const auto* same = std::get_if<std::decay_t<decltype(msg)>>(&redecoded.value().message);
            ASSERT_NE(same, nullptr) << "trial " << trial;
            EXPECT_EQ(same->SerializeAsString(), msg.SerializeAsString()) << "trial " << trial;
          },
          env.message);
    } else {
      rejected.add(sut.error().error);
    }
  }
  std::cout << "[ corrupted ] " << kTrials << " corrupted messages: " << rejected.total() << " rejected, " << accepted
            << " still valid\n";
  EXPECT_GT(rejected.total(), static_cast<std::uint64_t>(kTrials / 2));
  EXPECT_GT(accepted, 0);  // some edits land in a value and leave a valid message: checked above
}

TEST(Topic, BuildsAndParsesEveryKind) {
  for (const TopicKind kind : kAllTopicKinds) {
    const std::string topic = make_topic(kind, "walker_2.b-c");
    const auto parsed = parse_topic(topic);
    ASSERT_TRUE(parsed) << topic;
    EXPECT_EQ(parsed->kind, kind);
    EXPECT_EQ(parsed->name, "walker_2.b-c");
    EXPECT_EQ(to_string(*parsed), topic);
  }
  EXPECT_EQ(pose_topic("S1"), "pose/S1");
  EXPECT_EQ(skeleton_topic("S1"), "skeleton/S1");
  EXPECT_EQ(style_topic("S1"), "style/S1");
  EXPECT_EQ(prediction_topic("S1"), "prediction/S1");
  EXPECT_EQ(status_topic("node-1"), "status/node-1");
}

TEST(Topic, RejectsMalformedNames) {
  for (const char* bad : {"", "a/b", "a b", "S1\n", "\xc3\xa9", "pose/"})
    EXPECT_THROW(make_topic(TopicKind::kPose, bad), std::invalid_argument) << bad;
  EXPECT_THROW(make_topic(TopicKind::kPose, std::string(kMaxNameLength + 1, 'a')), std::invalid_argument);
  EXPECT_NO_THROW(make_topic(TopicKind::kPose, std::string(kMaxNameLength, 'a')));
  for (const char* bad : {"", "pose", "pose/", "Pose/S1", "poses/S1", "pose/S1/x", "/S1", "status/a b"})
    EXPECT_FALSE(parse_topic(bad)) << bad;
}

}  // namespace
}  // namespace stylecast::transport
