// bvh::parse on small texts written here: what every field of the result holds.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <charconv>
#include <cmath>
#include <random>

#include "bvh_text.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/kinematics/rotation.hpp"
#include "test_support.hpp"

namespace stylecast::bvh {
namespace {

using kinematics::EulerOrder;
using test::JointSpec;

constexpr double kPi = 3.14159265358979323846;

TEST(BvhParse, ReadsSkeletonFieldsChannelsAndFrameTime) {
  const auto joints = test::small_humanoid("ZXY");
  const auto frames = test::random_frames(joints, 4);
  const Motion sut = parse(test::make_bvh(joints, frames, 0.04), "small.bvh");

  const auto& sk = sut.skeleton;
  ASSERT_EQ(sk.joint_count(), 9);
  EXPECT_EQ(sk.joint_names[0], "Hips");
  EXPECT_EQ(sk.joint_names[5], "LeftFoot");
  EXPECT_EQ(sk.parents, (std::vector<int>{-1, 0, 1, 0, 3, 4, 0, 6, 7}));
  EXPECT_EIGEN_NEAR(sk.offsets[2], Eigen::Vector3d(0, 50, 2), 0.0);
  EXPECT_EIGEN_NEAR(sk.offsets[6], Eigen::Vector3d(-9, -5, 0), 0.0);
  ASSERT_EQ(sk.end_sites.size(), 9u);
  ASSERT_TRUE(sk.end_sites[2].has_value());
  EXPECT_EIGEN_NEAR(*sk.end_sites[2], Eigen::Vector3d(0, 15, 0), 0.0);
  EXPECT_TRUE(sk.end_sites[8].has_value());
  EXPECT_FALSE(sk.end_sites[0].has_value());
  EXPECT_FALSE(sk.end_sites[7].has_value());
  for (const EulerOrder order : sk.rotation_orders) EXPECT_EQ(order, EulerOrder::kZXY);
  EXPECT_EQ(sk.length_unit, "cm");
  EXPECT_EQ(sk.up_axis, 1);
  EXPECT_EQ(sk.translation_joint, 0);

  EXPECT_DOUBLE_EQ(sut.frame_time_s, 0.04);
  EXPECT_EQ(sut.frame_count(), 4);
  EXPECT_EQ(sut.channel_count(), 6 + 8 * 3);
  EXPECT_EQ(sut.first_channel(0), 0);
  EXPECT_EQ(sut.first_channel(1), 6);
  EXPECT_EQ(sut.first_channel(3), 12);
  EXPECT_EQ(sut.joint_channels[0], (ChannelList{Channel::kXposition, Channel::kYposition, Channel::kZposition,
                                                Channel::kZrotation, Channel::kXrotation, Channel::kYrotation}));
  for (int f = 0; f < 4; ++f)
    for (int c = 0; c < sut.channel_count(); ++c) EXPECT_NEAR(sut.channels(f, c), frames[f][c], 1e-12);
}

TEST(BvhParse, EveryEulerOrderComesFromTheChannelOrderAndRotatesAsDocumented) {
  const std::pair<const char*, EulerOrder> orders[] = {{"XYZ", EulerOrder::kXYZ}, {"XZY", EulerOrder::kXZY},
                                                       {"YXZ", EulerOrder::kYXZ}, {"YZX", EulerOrder::kYZX},
                                                       {"ZXY", EulerOrder::kZXY}, {"ZYX", EulerOrder::kZYX}};
  for (const auto& [name, order] : orders) {
    SCOPED_TRACE(name);
    const std::vector<JointSpec> joints = {{"Root", -1, {0, 0, 0}, test::three_channels(name), std::nullopt},
                                           {"Tip", 0, {1, 2, 3}, {}, Eigen::Vector3d(0, 1, 0)}};
    const std::vector<std::vector<double>> frames = {{30, -45, 60}};
    const Motion sut = parse(test::make_bvh(joints, frames), "orders.bvh");
    EXPECT_EQ(sut.skeleton.rotation_orders[0], order);
    EXPECT_EQ(sut.skeleton.rotation_orders[1], EulerOrder::kZXY);  // no rotation channels: the default

    // Intrinsic rotations in channel order: R = R_a0(30) R_a1(-45) R_a2(60).
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    for (int i = 0; i < 3; ++i)
      R = R * Eigen::AngleAxisd(frames[0][i] * kPi / 180.0, Eigen::Vector3d::Unit(name[i] - 'X')).toRotationMatrix();
    const auto p = joint_positions(sut, 0);
    EXPECT_EIGEN_NEAR(p.row(1).transpose(), R * Eigen::Vector3d(1, 2, 3), 1e-12);
  }
}

TEST(BvhParse, PositionChannelsOfAnyJointReplaceItsOffset) {
  // The Bandai-Namco convention: a non-root joint's position channels are its local
  // position, not an addition to the OFFSET. Missing components keep the OFFSET's.
  const std::vector<JointSpec> joints = {
      {"Origin", -1, {0, 0, 0}, test::six_channels("ZXY"), std::nullopt},
      {"Hips", 0, {4, 91, -400}, test::six_channels("ZXY"), std::nullopt},
      {"Spine", 1, {15, 0, 0}, {"Yposition", "Zrotation"}, Eigen::Vector3d(1, 0, 0)},
  };
  const std::vector<std::vector<double>> frames = {{0, 0, 0, 0, 0, 0, -3, 79, 483, 0, 0, 0, 7, 0}};
  const Motion sut = parse(test::make_bvh(joints, frames), "replace.bvh");
  const auto p = joint_positions(sut, 0);
  EXPECT_EIGEN_NEAR(p.row(1), Eigen::RowVector3d(-3, 79, 483), 1e-12);
  EXPECT_EIGEN_NEAR(p.row(2), Eigen::RowVector3d(-3 + 15, 79 + 7, 483), 1e-12);
  EXPECT_EQ(sut.skeleton.translation_joint, 1);
  EXPECT_EQ(sut.skeleton.rotation_orders[2], EulerOrder::kZXY);  // Zrotation, then X, Y of zero angle
}

TEST(BvhParse, ChannelSubsetsInAnyOrder) {
  const std::vector<JointSpec> joints = {
      {"Root", -1, {1, 2, 3}, {"Yrotation", "Zposition", "Xrotation"}, std::nullopt},
      {"Child", 0, {0, 10, 0}, {"Xrotation"}, Eigen::Vector3d(0, 5, 0)},
  };
  const std::vector<std::vector<double>> frames = {{90, 50, 0, 90}};
  const Motion sut = parse(test::make_bvh(joints, frames), "subset.bvh");
  EXPECT_EQ(sut.skeleton.rotation_orders[0], EulerOrder::kYXZ);
  EXPECT_EQ(sut.skeleton.rotation_orders[1], EulerOrder::kXYZ);
  EXPECT_EQ(sut.joint_channels[0], (ChannelList{Channel::kYrotation, Channel::kZposition, Channel::kXrotation}));
  const auto p = joint_positions(sut, 0);
  EXPECT_EIGEN_NEAR(p.row(0), Eigen::RowVector3d(1, 2, 50), 1e-12);
  // Ry(90) maps the child's +Y offset onto +Y (unchanged).
  EXPECT_EIGEN_NEAR(p.row(1), Eigen::RowVector3d(1, 12, 50), 1e-12);
}

TEST(BvhParse, JointWithoutChannelsHasIdentityRotation) {
  const std::string text =
      "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
      " JOINT b\n {\n  OFFSET 0 1 0\n  CHANNELS 0\n  JOINT c\n  {\n   OFFSET 0 2 0\n  }\n }\n}\n"
      "MOTION\nFrames: 1\nFrame Time: 0.01\n5 6 7\n";
  const Motion sut = parse(text, "bare.bvh");
  ASSERT_EQ(sut.skeleton.joint_count(), 3);
  EXPECT_TRUE(sut.joint_channels[1].empty());
  EXPECT_TRUE(sut.joint_channels[2].empty());
  EXPECT_EQ(sut.skeleton.rotation_orders[0], EulerOrder::kZXY);
  const auto p = joint_positions(sut, 0);
  EXPECT_EIGEN_NEAR(p.row(2), Eigen::RowVector3d(5, 9, 7), 1e-12);
}

TEST(BvhParse, CrlfTabsSpacesAndMissingFinalNewlineReadTheSame) {
  const auto joints = test::small_humanoid("YZX");
  const auto frames = test::random_frames(joints, 3);
  const Motion reference = parse(test::make_bvh(joints, frames), "lf.bvh");
  const test::TextStyle styles[] = {{"\t", "\r\n", "\t"}, {"  ", "\n", "  "}, {" \t", "\r\n", " \t "}};
  for (const auto& style : styles) {
    std::string text = test::make_bvh(joints, frames, 1.0 / 30.0, style);
    for (const bool trim : {false, true}) {
      if (trim) text.resize(text.size() - style.newline.size());
      const Motion sut = parse(text, "styled.bvh");
      EXPECT_EQ(sut.skeleton.joint_names, reference.skeleton.joint_names);
      EXPECT_EQ(sut.skeleton.parents, reference.skeleton.parents);
      EXPECT_EIGEN_NEAR(sut.channels, reference.channels, 0.0);
    }
  }
}

TEST(BvhParse, AcceptsBomTrailingBlankLinesPlusSignsAndExponents) {
  const std::string text =
      "\xEF\xBB\xBFHIERARCHY\nROOT a\n{\n\tOFFSET 0 0 0\n\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
      "\tEnd Site\n\t{\n\t\tOFFSET 0 1.87007e-05 0\n\t}\n}\nMOTION\nFrames: 2\nFrame Time: 0.04\n"
      "+1 -2.5 3e2\n\n1E-3 .5 -0\n\n\n";
  const Motion sut = parse(text, "lenient.bvh");
  ASSERT_EQ(sut.frame_count(), 2);
  EXPECT_EQ(sut.channels(0, 0), 1.0);
  EXPECT_EQ(sut.channels(0, 2), 300.0);
  EXPECT_EQ(sut.channels(1, 0), 1e-3);
  EXPECT_EQ(sut.channels(1, 1), 0.5);
  EXPECT_DOUBLE_EQ((*sut.skeleton.end_sites[0])[1], 1.87007e-05);
}

TEST(BvhParse, TranslationJointIsTheShallowestJointWhosePositionsMove) {
  const std::vector<JointSpec> joints = {
      {"Origin", -1, {0, 0, 0}, test::six_channels("ZXY"), std::nullopt},
      {"Hips", 0, {0, 90, 0}, test::six_channels("ZXY"), std::nullopt},
      {"Spine", 1, {0, 10, 0}, test::six_channels("ZXY"), std::nullopt},
      {"Leg", 0, {5, 0, 0}, test::six_channels("ZXY"), Eigen::Vector3d(0, -40, 0)},
  };
  auto frame = [](double hips_y, double spine_x, double leg_z) {
    return std::vector<double>{0, 0, 0, 0, 0, 0, 0, hips_y, 0, 0, 0, 0, spine_x, 10, 0, 0, 0, 0, 5, 0, leg_z, 0, 0, 0};
  };
  // Nothing moves: the root.
  EXPECT_EQ(parse(test::make_bvh(joints, {frame(90, 0, 0), frame(90, 0, 0)}), "a").skeleton.translation_joint, 0);
  // Print noise (Bandai's Spine differs by 5e-6) is not motion.
  EXPECT_EQ(parse(test::make_bvh(joints, {frame(90, 0.000005, 0)}), "b").skeleton.translation_joint, 0);
  // Hips moves in the second frame only.
  EXPECT_EQ(parse(test::make_bvh(joints, {frame(90, 0, 0), frame(88, 0, 0)}), "c").skeleton.translation_joint, 1);
  // Spine (depth 2) and Leg (depth 1) move: Leg is shallower.
  EXPECT_EQ(parse(test::make_bvh(joints, {frame(90, 3, 2)}), "d").skeleton.translation_joint, 3);
}

TEST(BvhParse, ZeroFramesIsAValidMotion) {
  const auto joints = test::small_humanoid();
  const Motion sut = parse(test::make_bvh(joints, {}), "empty_motion.bvh");
  EXPECT_EQ(sut.frame_count(), 0);
  EXPECT_EQ(sut.channels.cols(), sut.channel_count());
}

TEST(BvhParse, DeepChainsParseWithoutRecursion) {
  std::vector<JointSpec> joints;
  for (int j = 0; j < 3000; ++j)
    joints.push_back({"j" + std::to_string(j), j - 1, {0, 1, 0}, test::three_channels("ZXY"), std::nullopt});
  const Motion sut = parse(test::make_bvh(joints, test::random_frames(joints, 1)), "deep.bvh");
  EXPECT_EQ(sut.skeleton.joint_count(), 3000);
  EXPECT_EQ(sut.skeleton.parents.back(), 2998);
}

}  // namespace
}  // namespace stylecast::bvh

namespace stylecast::bvh {
namespace {

TEST(BvhParse, NumbersParseToTheSameDoubleAsFromChars) {
  // The parser has its own path for plain decimals; it must agree with from_chars bit for bit.
  std::mt19937_64 rng(5);
  std::vector<std::string> values;
  for (int i = 0; i < 20000; ++i) {
    const int digits = 1 + static_cast<int>(rng() % 19);
    std::string text;
    for (int d = 0; d < digits; ++d) text += static_cast<char>('0' + rng() % 10);
    const auto point = rng() % (text.size() + 1);
    if (point < text.size() && rng() % 4 != 0) text.insert(point, ".");
    if (rng() % 2) text = "-" + text;
    double probe = 0.0;
    std::from_chars(text.data(), text.data() + text.size(), probe);
    if (std::fabs(probe) <= 1e9) values.push_back(text);
  }
  values.push_back("900719925.4740993");  // mantissa 2^53 + 1: not exact, left to from_chars
  values.push_back("900719925.4740992");  // mantissa 2^53: the fast path's limit
  values.push_back("0.9007199254740993");
  values.push_back("-0.000000");
  values.push_back("123.");
  values.push_back(".000001");
  std::string text =
      "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 1 Xposition\n}\nMOTION\nFrames: " + std::to_string(values.size()) +
      "\nFrame Time: 0.1\n";
  for (const auto& v : values) text += v + "\n";
  const Motion sut = parse(text, "numbers.bvh");
  ASSERT_EQ(sut.frame_count(), static_cast<int>(values.size()));
  for (std::size_t i = 0; i < values.size(); ++i) {
    double expected = 0.0;
    std::from_chars(values[i].data(), values[i].data() + values[i].size(), expected);
    ASSERT_EQ(sut.channels(static_cast<Eigen::Index>(i), 0), expected) << values[i];
    ASSERT_EQ(std::signbit(sut.channels(static_cast<Eigen::Index>(i), 0)), std::signbit(expected)) << values[i];
  }
}

}  // namespace
}  // namespace stylecast::bvh
