// Every way a wire message can be malformed, one case each, with the DecodeError it must
// give. The test prints how many inputs the codec rejected (the lead reports the number).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>
#include <map>

#include "stylecast/transport/codec.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

struct MalformedCase {
  std::string name;
  Multipart frames;
  DecodeError expected;
  DecodeOptions options = {};
};

template <typename M>
Multipart mutated(const std::string& topic, M message, const std::function<void(M&)>& mutate) {
  mutate(message);
  return encode(topic, message);
}

Multipart pose(const std::function<void(msgs::PoseFrame&)>& f) {
  return mutated<msgs::PoseFrame>("pose/S1", test::sample_pose_msg(), f);
}
Multipart skeleton(const std::function<void(msgs::Skeleton&)>& f) {
  return mutated<msgs::Skeleton>("skeleton/S1", test::sample_skeleton_msg(), f);
}
Multipart demo(const std::function<void(msgs::StyleDemo&)>& f) {
  return mutated<msgs::StyleDemo>("style/S1", test::sample_style_demo_clip(), f);
}
Multipart window(const std::function<void(msgs::PredictedWindow&)>& f) {
  return mutated<msgs::PredictedWindow>("prediction/S1", test::sample_window_msg(), f);
}
Multipart status(const std::function<void(msgs::NodeStatus&)>& f) {
  return mutated<msgs::NodeStatus>("status/node-1", test::sample_status_msg(), f);
}
Multipart with_payload(std::string topic, std::string type, std::string payload) {
  return {std::move(topic), std::move(type), std::move(payload)};
}

std::vector<MalformedCase> malformed_cases() {
  const Multipart good_pose = encode("pose/S1", test::sample_pose_msg());
  const std::string pose_type = good_pose[1];
  const std::string pose_payload = good_pose[2];
  const std::string skeleton_payload = encode("skeleton/S1", test::sample_skeleton_msg())[2];
  using E = DecodeError;
  std::vector<MalformedCase> cases = {
      // Frame count.
      {"no frames", {}, E::kFrameCount},
      {"topic only", {"pose/S1"}, E::kFrameCount},
      {"no payload frame", {"pose/S1", pose_type}, E::kFrameCount},
      {"extra frame", {"pose/S1", pose_type, pose_payload, "extra"}, E::kFrameCount},
      // Topic.
      {"topic without slash", with_payload("pose", pose_type, pose_payload), E::kBadTopic},
      {"topic with empty name", with_payload("pose/", pose_type, pose_payload), E::kBadTopic},
      {"unknown topic kind", with_payload("joints/S1", pose_type, pose_payload), E::kBadTopic},
      {"topic with nested name", with_payload("pose/S1/x", pose_type, pose_payload), E::kBadTopic},
      {"topic with a space", with_payload("pose/S 1", pose_type, pose_payload), E::kBadTopic},
      {"topic with binary bytes", with_payload(std::string("pose/\x00\xff", 7), pose_type, pose_payload),
       E::kBadTopic},
      {"topic name too long", with_payload("pose/" + std::string(65, 'a'), pose_type, pose_payload), E::kBadTopic},
      // Type name.
      {"unknown type name", with_payload("pose/S1", "stylecast.msgs.Nope", pose_payload), E::kUnknownType},
      {"empty type name", with_payload("pose/S1", "", pose_payload), E::kUnknownType},
      {"foreign protobuf type", with_payload("pose/S1", "google.protobuf.Timestamp", pose_payload), E::kUnknownType},
      {"type name without package", with_payload("pose/S1", "PoseFrame", pose_payload), E::kUnknownType},
      {"skeleton on a pose topic", with_payload("pose/S1", "stylecast.msgs.Skeleton", skeleton_payload),
       E::kWrongType},
      {"pose on a status topic", with_payload("status/node-1", pose_type, pose_payload), E::kWrongType},
      // Size bound (checked before parsing).
      {"payload over the limit", with_payload("pose/S1", pose_type, std::string(1025, '\0')), E::kOversize,
       DecodeOptions{1024}},
      {"valid message over the limit", good_pose, E::kOversize, DecodeOptions{pose_payload.size() - 1}},
      // Not protobuf.
      {"garbage payload", with_payload("pose/S1", pose_type, "not a protobuf at all"), E::kUnparsable},
      {"truncated payload", with_payload("pose/S1", pose_type, pose_payload.substr(0, pose_payload.size() - 1)),
       E::kUnparsable},
      {"length prefix past the end", with_payload("pose/S1", pose_type, std::string("\x32\xff\x01", 3)),
       E::kUnparsable},
      {"invalid wire type", with_payload("pose/S1", pose_type, std::string("\x0f\x01", 2)), E::kUnparsable},
      {"field number zero", with_payload("pose/S1", pose_type, std::string("\x00\x01", 2)), E::kUnparsable},
      // Required fields.
      {"empty payload (no header)", with_payload("pose/S1", pose_type, ""), E::kMissingField},
      {"pose without skeleton_id", pose([](auto& m) { m.set_skeleton_id(0); }), E::kMissingField},
      {"pose without joint_count", pose([](auto& m) { m.set_joint_count(0); }), E::kMissingField},
      {"pose without root_position", pose([](auto& m) { m.clear_root_position(); }), E::kMissingField},
      {"skeleton without joints", skeleton([](auto& m) { m.clear_joints(); }), E::kMissingField},
      {"skeleton joint without name", skeleton([](auto& m) { m.mutable_joints(2)->clear_name(); }),
       E::kMissingField},
      {"skeleton joint without offset", skeleton([](auto& m) { m.mutable_joints(1)->clear_offset(); }),
       E::kMissingField},
      {"style demo without request", demo([](auto& m) { m.clear_request(); }), E::kMissingField},
      {"style demo with empty preset", demo([](auto& m) { m.set_preset(""); }), E::kMissingField},
      {"clip without frames", demo([](auto& m) { m.mutable_demonstration()->set_frame_count(0); }),
       E::kMissingField},
      {"window without frames", window([](auto& m) { m.clear_frames(); }), E::kMissingField},
      {"window without model_id", window([](auto& m) { m.clear_model_id(); }), E::kMissingField},
      {"window without style", window([](auto& m) { m.clear_style(); }), E::kMissingField},
      {"status subject without id", status([](auto& m) { m.mutable_subjects(0)->clear_subject_id(); }),
       E::kMissingField},
      // Sizes.
      {"rotations one short", pose([](auto& m) { m.mutable_rotations_wxyz()->RemoveLast(); }), E::kSizeMismatch},
      {"rotations one quaternion long", pose([](auto& m) { for (int i = 0; i < 4; ++i) m.add_rotations_wxyz(0.5); }),
       E::kSizeMismatch},
      {"joint_count larger than rotations", pose([](auto& m) { m.set_joint_count(5); }), E::kSizeMismatch},
      {"clip root positions short",
       demo([](auto& m) { m.mutable_demonstration()->mutable_root_positions()->RemoveLast(); }), E::kSizeMismatch},
      {"clip frame_count larger than data", demo([](auto& m) { m.mutable_demonstration()->set_frame_count(6); }),
       E::kSizeMismatch},
      {"window joint positions short", window([](auto& m) { m.mutable_joint_positions()->RemoveLast(); }),
       E::kSizeMismatch},
      {"window joint positions of one frame more",
       window([](auto& m) { for (int i = 0; i < 12; ++i) m.add_joint_positions(0.0); }), E::kSizeMismatch},
      // Non-finite numbers.
      {"NaN in a rotation", pose([](auto& m) { m.set_rotations_wxyz(5, kNaN); }), E::kNonFinite},
      {"infinite root position", pose([](auto& m) { m.mutable_root_position()->set_y(kInf); }), E::kNonFinite},
      {"NaN skeleton offset", skeleton([](auto& m) { m.mutable_joints(3)->mutable_offset()->set_x(kNaN); }),
       E::kNonFinite},
      {"infinite end site", skeleton([](auto& m) { m.mutable_joints(2)->mutable_end_site()->set_z(-kInf); }),
       E::kNonFinite},
      {"NaN skeleton frame time", skeleton([](auto& m) { m.set_frame_time_s(kNaN); }), E::kNonFinite},
      {"NaN clip root position", demo([](auto& m) { m.mutable_demonstration()->set_root_positions(4, kNaN); }),
       E::kNonFinite},
      {"infinite joint position", window([](auto& m) { m.set_joint_positions(7, kInf); }), E::kNonFinite},
      // Out of range.
      {"zero quaternion",
       pose([](auto& m) { for (int i = 4; i < 8; ++i) m.set_rotations_wxyz(i, 0.0); }), E::kOutOfRange},
      {"quaternion of norm 2", pose([](auto& m) { for (int i = 0; i < 4; ++i) m.set_rotations_wxyz(i, 1.0); }),
       E::kOutOfRange},
      {"too many joints", pose([](auto& m) { m.set_joint_count(kMaxJoints + 1); }), E::kOutOfRange},
      {"negative capture nanos", pose([](auto& m) { m.mutable_header()->mutable_capture_time()->set_nanos(-1); }),
       E::kOutOfRange},
      {"invalid publisher id", pose([](auto& m) { m.mutable_header()->set_publisher_id("a b"); }), E::kOutOfRange},
      {"unspecified length unit", skeleton([](auto& m) { m.set_length_unit(msgs::LENGTH_UNIT_UNSPECIFIED); }),
       E::kOutOfRange},
      {"unknown rotation order value",
       skeleton([](auto& m) { m.mutable_joints(0)->set_rotation_order(static_cast<msgs::RotationOrder>(99)); }),
       E::kOutOfRange},
      {"unspecified up axis", skeleton([](auto& m) { m.set_up_axis(msgs::UP_AXIS_UNSPECIFIED); }), E::kOutOfRange},
      {"translation joint out of range", skeleton([](auto& m) { m.set_translation_joint(4); }), E::kOutOfRange},
      {"negative frame time", skeleton([](auto& m) { m.set_frame_time_s(-0.01); }), E::kOutOfRange},
      {"huge finite root", pose([](auto& m) { m.mutable_root_position()->set_x(1e20); }), E::kOutOfRange},
      {"huge finite bone offset", skeleton([](auto& m) { m.mutable_joints(1)->mutable_offset()->set_y(-1e30); }),
       E::kOutOfRange},
      {"huge finite demonstration root",
       demo([](auto& m) { m.mutable_demonstration()->set_root_positions(1, 3e7); }), E::kOutOfRange},
      {"huge quaternion component", pose([](auto& m) { m.set_rotations_wxyz(0, 1e30); }), E::kOutOfRange},
      {"zero clip frame time", demo([](auto& m) { m.mutable_demonstration()->set_frame_time_s(0.0); }),
       E::kOutOfRange},
      {"style name too long", demo([](auto& m) { m.set_style_name(std::string(65, 'x')); }), E::kOutOfRange},
      {"unspecified style source", window([](auto& m) { m.mutable_style()->clear_source(); }), E::kOutOfRange},
      {"negative compute latency", window([](auto& m) { m.mutable_compute_latency()->set_seconds(-1); }),
       E::kOutOfRange},
      {"status latency with mixed signs",
       status([](auto& m) {
         m.mutable_compute_latency()->mutable_p50()->set_seconds(1);
         m.mutable_compute_latency()->mutable_p50()->set_nanos(-5);
       }),
       E::kOutOfRange},
      // Inconsistent.
      {"subject differs from topic", pose([](auto& m) { m.mutable_header()->set_subject_id("S2"); }),
       E::kInconsistent},
      {"subject missing on a subject topic", pose([](auto& m) { m.mutable_header()->clear_subject_id(); }),
       E::kInconsistent},
      {"stable_id not the content's hash", skeleton([](auto& m) { m.set_stable_id(m.stable_id() ^ 1); }),
       E::kInconsistent},
      {"offset changed under the same id",
       skeleton([](auto& m) { m.mutable_joints(1)->mutable_offset()->set_y(11.0); }), E::kInconsistent},
      {"parent after child", skeleton([](auto& m) { m.mutable_joints(1)->set_parent(2); }), E::kInconsistent},
      {"root with a parent", skeleton([](auto& m) { m.mutable_joints(0)->set_parent(0); }), E::kInconsistent},
      {"duplicate joint name", skeleton([](auto& m) { m.mutable_joints(3)->set_name("Spine"); }), E::kInconsistent},
      {"duplicate subject in status",
       status([](auto& m) { m.add_subjects()->set_subject_id(test::kSampleSubject); }), E::kInconsistent},
  };
  return cases;
}

TEST(MalformedInput, LargePositionsWithinTheBoundAreAccepted) {
  // The positive control of the "huge finite" cases: 9.9 km in cm is a position like any other.
  EXPECT_TRUE(decode(pose([](auto& m) { m.mutable_root_position()->set_x(-9.9e5); })));
  EXPECT_TRUE(decode(demo([](auto& m) { m.mutable_demonstration()->set_root_positions(1, 9.9e5); })));
}

TEST(MalformedInput, EveryCaseGivesItsDecodeError) {
  DecodeErrorCounts rejected;
  std::map<DecodeError, int> expected_counts;
  const std::vector<MalformedCase> cases = malformed_cases();
  for (const MalformedCase& c : cases) {
    Result<Envelope, DecodeFailure> sut = Failure{DecodeFailure{}};
    ASSERT_NO_THROW(sut = decode(c.frames, c.options)) << c.name;
    ++expected_counts[c.expected];
    if (sut) {
      ADD_FAILURE() << c.name << ": accepted, expected " << to_string(c.expected);
      continue;
    }
    rejected.add(sut.error().error);
    EXPECT_EQ(to_string(sut.error().error), to_string(c.expected)) << c.name << ": " << sut.error().message;
    EXPECT_FALSE(sut.error().message.empty()) << c.name;
    EXPECT_EQ(sut.error().topic, c.frames.empty() ? std::string() : c.frames[0]) << c.name;
  }
  // Every DecodeError is exercised.
  for (const DecodeError e : kAllDecodeErrors) {
    EXPECT_GT(expected_counts[e], 0) << "no case for " << to_string(e);
    EXPECT_EQ(rejected[e], static_cast<std::uint64_t>(expected_counts[e])) << to_string(e);
  }
  EXPECT_EQ(rejected.total(), cases.size());
  std::cout << "[ rejected  ] the codec rejected " << rejected.total() << " of " << cases.size()
            << " malformed inputs:";
  for (const DecodeError e : kAllDecodeErrors) std::cout << " " << to_string(e) << "=" << rejected[e];
  std::cout << "\n";
}

// The same checks apply to messages built in code, without the topic.
TEST(MalformedInput, ValidateReportsContentProblemsWithoutTopic) {
  msgs::PoseFrame m = test::sample_pose_msg();
  EXPECT_FALSE(validate(m));
  m.set_rotations_wxyz(0, kNaN);
  const auto problem = validate(m);
  ASSERT_TRUE(problem);
  EXPECT_EQ(problem->error, DecodeError::kNonFinite);
  EXPECT_EQ(problem->message, "rotations_wxyz[0] is nan");
}

TEST(MalformedInput, QuaternionsWithinToleranceOfUnitNormAreAccepted) {
  msgs::PoseFrame m = test::sample_pose_msg();
  for (int i = 0; i < 4; ++i) m.set_rotations_wxyz(i, m.rotations_wxyz(i) * (1.0 + 0.5 * kQuaternionNormTolerance));
  EXPECT_FALSE(validate(m));
  for (int i = 0; i < 4; ++i) m.set_rotations_wxyz(i, m.rotations_wxyz(i) * (1.0 + 2.0 * kQuaternionNormTolerance));
  ASSERT_TRUE(validate(m));
  EXPECT_EQ(validate(m)->error, DecodeError::kOutOfRange);
}

}  // namespace
}  // namespace stylecast::transport
