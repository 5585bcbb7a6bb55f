// bvh::format and write_file: the written text parses back to the same motion.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <random>

#include "bvh_text.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"
#include "test_support.hpp"

namespace stylecast::bvh {
namespace {

using test::JointSpec;

void expect_same_motion(const Motion& a, const Motion& b, double tol) {
  EXPECT_EQ(a.skeleton.joint_names, b.skeleton.joint_names);
  EXPECT_EQ(a.skeleton.parents, b.skeleton.parents);
  ASSERT_EQ(a.skeleton.joint_count(), b.skeleton.joint_count());
  for (int j = 0; j < a.skeleton.joint_count(); ++j) {
    SCOPED_TRACE(a.skeleton.joint_names[j]);
    EXPECT_EIGEN_NEAR(a.skeleton.offsets[j], b.skeleton.offsets[j], tol);
    ASSERT_EQ(a.skeleton.end_sites[j].has_value(), b.skeleton.end_sites[j].has_value());
    if (a.skeleton.end_sites[j]) {
      EXPECT_EIGEN_NEAR(*a.skeleton.end_sites[j], *b.skeleton.end_sites[j], tol);
    }
    EXPECT_EQ(a.skeleton.rotation_orders[j], b.skeleton.rotation_orders[j]);
  }
  EXPECT_EQ(a.skeleton.translation_joint, b.skeleton.translation_joint);
  EXPECT_EQ(a.joint_channels, b.joint_channels);
  EXPECT_NEAR(a.frame_time_s, b.frame_time_s, 1e-12);
  EXPECT_EIGEN_NEAR(a.channels, b.channels, tol);
}

std::vector<std::vector<JointSpec>> hierarchies(const std::string& order) {
  std::vector<std::vector<JointSpec>> all;
  all.push_back(test::small_humanoid(order));
  // A single joint.
  all.push_back({{"Only", -1, {1, 2, 3}, test::six_channels(order), Eigen::Vector3d(0, 0, 4)}});
  // Bandai-like: a static origin, then 6 channels on every joint, branching at depth 3.
  all.push_back({{"joint_Root", -1, {0, 0, 0}, test::six_channels(order), std::nullopt},
                 {"Hips", 0, {4.5925, 91.4895, -427.239}, test::six_channels(order), std::nullopt},
                 {"Spine", 1, {15.7357, 0, 0}, test::six_channels(order), std::nullopt},
                 {"Shoulder_L", 2, {12.9942, -0.242716, 4.98039}, test::six_channels(order), Eigen::Vector3d::Zero()},
                 {"Shoulder_R", 2, {12.9945, -0.242716, -4.98039}, test::six_channels(order), Eigen::Vector3d::Zero()},
                 {"Leg", 1, {0, -8, 9}, test::three_channels(order), Eigen::Vector3d(0, -40, 0)}});
  // Mixed channel counts and subsets, End Sites on inner joints.
  all.push_back({{"r", -1, {0, 0, 0}, {"Yposition", "Xrotation"}, std::nullopt},
                 {"a", 0, {0, 1, 0}, test::three_channels(order), Eigen::Vector3d(1, 1, 1)},
                 {"b", 1, {0, 1, 0}, {}, std::nullopt},
                 {"c", 0, {1, 0, 0}, {"Zrotation", "Xposition", "Yrotation", "Zposition"}, std::nullopt}});
  return all;
}

TEST(BvhFormat, RoundTripsHierarchiesInAllEulerOrders) {
  for (const char* order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    for (const auto& joints : hierarchies(order)) {
      SCOPED_TRACE(std::string(order) + " " + joints[0].name);
      const Motion first = parse(test::make_bvh(joints, test::random_frames(joints, 5)), "first.bvh");
      const std::string text = format(first);
      const Motion second = parse(text, "second.bvh");
      expect_same_motion(first, second, 1e-4);
      // Shortest round-trip numbers: exact, and the canonical text is a fixed point.
      EXPECT_EIGEN_NEAR(first.channels, second.channels, 0.0);
      EXPECT_EQ(format(second), text);
    }
  }
}

TEST(BvhFormat, WritesCanonicalTabIndentedText) {
  const std::vector<JointSpec> joints = {
      {"Hips", -1, {0, 90, 0}, test::six_channels("ZXY"), std::nullopt},
      {"Head", 0, {0, 60.5, 0}, test::three_channels("ZXY"), Eigen::Vector3d(0, 10, 0)}};
  const Motion motion =
      parse(test::make_bvh(joints, {{1, 2, 3, 4, 5, 6, 7, 8, 9.25}}, 0.04, {"    ", "\r\n", "  "}), "in");
  EXPECT_EQ(format(motion),
            "HIERARCHY\n"
            "ROOT Hips\n"
            "{\n"
            "\tOFFSET 0 90 0\n"
            "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
            "\tJOINT Head\n"
            "\t{\n"
            "\t\tOFFSET 0 60.5 0\n"
            "\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
            "\t\tEnd Site\n"
            "\t\t{\n"
            "\t\t\tOFFSET 0 10 0\n"
            "\t\t}\n"
            "\t}\n"
            "}\n"
            "MOTION\n"
            "Frames: 1\n"
            "Frame Time: 0.04\n"
            "1 2 3 4 5 6 7 8 9.25\n");
}

TEST(BvhFormat, SkeletonNotInDepthFirstOrderIsWrittenDepthFirstWithItsColumns) {
  // Breadth-first numbering: 0 root, 1 and 2 its children, 3 child of 1.
  Motion motion;
  motion.skeleton.joint_names = {"root", "left", "right", "left_tip"};
  motion.skeleton.parents = {-1, 0, 0, 1};
  motion.skeleton.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(-1, 0, 0),
                             Eigen::Vector3d(0, 1, 0)};
  motion.skeleton.end_sites.assign(4, std::nullopt);
  motion.skeleton.rotation_orders.assign(4, kinematics::EulerOrder::kZXY);
  const ChannelList rot = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  motion.joint_channels = {rot, rot, rot, rot};
  motion.channels.resize(1, 12);
  motion.channels << 10, 20, 30, 40, 50, 60, 70, 80, 90, 15, 25, 35;

  const Motion reread = parse(format(motion), "bfs.bvh");
  EXPECT_EQ(reread.skeleton.joint_names, (std::vector<std::string>{"root", "left", "left_tip", "right"}));
  EXPECT_EQ(reread.skeleton.parents, (std::vector<int>{-1, 0, 1, 0}));
  EXPECT_EIGEN_NEAR(reread.channels.row(0).segment(6, 3), Eigen::RowVector3d(15, 25, 35), 0.0);
  const auto before = joint_positions(motion, 0);
  const auto after = joint_positions(reread, 0);
  const int order[] = {0, 1, 3, 2};  // reread joint -> original joint
  for (int j = 0; j < 4; ++j) EXPECT_EIGEN_NEAR(after.row(j), before.row(order[j]), 1e-12);
}

TEST(BvhFormat, NumbersRoundTripExactly) {
  // Both number paths: values with at most 6 decimals and arbitrary doubles of any magnitude.
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> mantissa(-1.0, 1.0);
  std::uniform_int_distribution<int> exponent(-14, 9);
  std::uniform_int_distribution<long long> micro(-1000000000000000LL, 1000000000000000LL);
  Motion motion = parse(test::make_bvh({{"r", -1, {0, 0, 0}, test::three_channels("ZXY"), std::nullopt}}, {}), "m");
  motion.channels.resize(4000, 3);
  for (Eigen::Index i = 0; i < motion.channels.size(); ++i) {
    const double v = i % 2 ? static_cast<double>(micro(rng)) / 1e6 : mantissa(rng) * std::pow(10.0, exponent(rng));
    motion.channels.data()[i] = v;
  }
  motion.channels(0, 0) = -0.0;
  motion.channels(0, 1) = 1e9;
  motion.channels(0, 2) = -1e9;
  motion.channels(1, 0) = 0.1 + 0.2;
  motion.channels(1, 1) = 5e-324;
  motion.channels(1, 2) = -0.000001;
  const Motion reread = parse(format(motion), "numbers.bvh");
  ASSERT_EQ(reread.frame_count(), motion.frame_count());
  for (Eigen::Index i = 0; i < motion.channels.size(); ++i) {
    ASSERT_EQ(reread.channels.data()[i], motion.channels.data()[i]) << i;
    ASSERT_EQ(std::signbit(reread.channels.data()[i]), std::signbit(motion.channels.data()[i])) << i;
  }
  EXPECT_NE(format(motion).find("\n-0 1000000000 -1000000000\n0.30000000000000004 5e-324 -0.000001\n"),
            std::string::npos);
}

TEST(BvhFormat, WriteFileThenReadFile) {
  const auto joints = test::small_humanoid("XZY");
  const Motion motion = parse(test::make_bvh(joints, test::random_frames(joints, 3)), "mem");
  const auto path =
      std::filesystem::temp_directory_path() / ("stylecast_bvh_write_" + std::to_string(::getpid()) + ".bvh");
  write_file(path, motion);
  const Motion reread = read_file(path);
  std::filesystem::remove(path);
  expect_same_motion(motion, reread, 0.0);
}

TEST(BvhFormat, RejectsMotionsThatCannotBeWritten) {
  const auto joints = test::small_humanoid();
  Motion motion = parse(test::make_bvh(joints, test::random_frames(joints, 1)), "mem");
  Motion bad_name = motion;
  bad_name.skeleton.joint_names[1] = "Left Arm";
  EXPECT_THROW(format(bad_name), std::invalid_argument);
  Motion repeated_name = motion;
  repeated_name.skeleton.joint_names[2] = repeated_name.skeleton.joint_names[1];
  EXPECT_THROW(format(repeated_name), std::invalid_argument);
  Motion bad_value = motion;
  bad_value.channels(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(format(bad_value), std::invalid_argument);
  Motion bad_shape = motion;
  bad_shape.joint_channels[1].pop_back();
  EXPECT_THROW(format(bad_shape), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::bvh

namespace stylecast::bvh {
namespace {

TEST(BvhReadFile, UnreadablePathsThrowInputErrorNamingThePath) {
  const auto missing = std::filesystem::temp_directory_path() / "stylecast_no_such_file.bvh";
  try {
    read_file(missing);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), missing.string());
    EXPECT_NE(e.message().find("cannot open"), std::string::npos) << e.what();
  }
  try {
    read_file(std::filesystem::temp_directory_path());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), std::filesystem::temp_directory_path().string());
  }
}

}  // namespace
}  // namespace stylecast::bvh
