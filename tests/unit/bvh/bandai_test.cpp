// bvh on the real Bandai-Namco takes of ../shared/data/bandai2 (skipped when absent).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "test_support.hpp"

namespace stylecast::bvh {
namespace {

std::vector<std::filesystem::path> bandai_files(const std::string& style) {
  std::vector<std::filesystem::path> files;
  for (const auto& entry : std::filesystem::directory_iterator(test::data_dir() / "bandai2")) {
    const std::string name = entry.path().filename().string();
    if (entry.path().extension() == ".bvh" && name.find("_" + style + "_") != std::string::npos)
      files.push_back(entry.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(BvhBandai, EveryTakeOfOneStyleParsesWithAPlausibleStandingPose) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const auto files = bandai_files("normal");
  ASSERT_GE(files.size(), 40u);
  for (const auto& path : files) {
    SCOPED_TRACE(path.filename().string());
    const Motion m = read_file(path);
    const auto& sk = m.skeleton;
    ASSERT_EQ(sk.joint_count(), 22);
    EXPECT_EQ(sk.joint_names[0], "joint_Root");
    EXPECT_EQ(sk.translation_joint, sk.find("Hips"));
    EXPECT_EQ(m.channel_count(), 22 * 6);
    EXPECT_GT(m.frame_count(), 10);
    EXPECT_NEAR(m.frame_time_s, 1.0 / 30.0, 1e-6);
    EXPECT_EQ(std::count_if(sk.end_sites.begin(), sk.end_sites.end(), [](const auto& e) { return e.has_value(); }), 5);
    for (const auto order : sk.rotation_orders) EXPECT_EQ(order, kinematics::EulerOrder::kZXY);

    // Heights at the first frame. "Head" is the base of the skull (its End Site is at zero
    // length, the head top is not in the file): 129-143 cm in the walks of all 962 takes,
    // down to 119 cm in runs, which start mid-stride crouched.
    const auto p = joint_positions(m, 0);
    const bool walk = path.filename().string().find("_walk") != std::string::npos;
    const double head_cm = p(sk.find("Head"), sk.up_axis);
    EXPECT_GE(head_cm, walk ? 125.0 : 115.0);
    EXPECT_LE(head_cm, 150.0);
    double lowest_cm = 1e9;
    for (const char* foot : {"Foot_L", "Foot_R", "Toes_L", "Toes_R"}) {
      const int j = sk.find(foot);
      ASSERT_GE(j, 0) << foot;
      const double height_cm = p(j, sk.up_axis);
      EXPECT_GT(height_cm, 0.0) << foot << " below the floor";
      lowest_cm = std::min(lowest_cm, height_cm);
      // Walking, both feet are near the floor; running, one may be in the air.
      if (walk && foot[0] == 'T') {
        EXPECT_LT(height_cm, 20.0) << foot;
      }
    }
    EXPECT_LT(lowest_cm, 20.0) << "no foot near the floor";
  }
}

TEST(BvhBandai, TakeRoundTripsThroughFormat) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const auto path = test::data_dir() / "bandai2" / "dataset-2_walk_normal_001.bvh";
  const Motion first = read_file(path);
  const Motion second = parse(format(first), "formatted.bvh");
  EXPECT_EQ(second.skeleton.joint_names, first.skeleton.joint_names);
  EXPECT_EQ(second.skeleton.parents, first.skeleton.parents);
  EXPECT_EQ(second.joint_channels, first.joint_channels);
  EXPECT_EQ(second.skeleton.translation_joint, first.skeleton.translation_joint);
  for (int j = 0; j < first.skeleton.joint_count(); ++j) {
    EXPECT_EIGEN_NEAR(second.skeleton.offsets[j], first.skeleton.offsets[j], 1e-4);
    ASSERT_EQ(second.skeleton.end_sites[j].has_value(), first.skeleton.end_sites[j].has_value());
  }
  EXPECT_NEAR(second.frame_time_s, first.frame_time_s, 1e-12);
  EXPECT_EIGEN_NEAR(second.channels, first.channels, 1e-4);
}

TEST(BvhBandai, PoseClipReproducesTheTakesJointPositions) {
  STYLECAST_REQUIRE_DATA("bandai2");
  const Motion motion = read_file(test::data_dir() / "bandai2" / "dataset-2_run_normal_001.bvh");
  const kinematics::PoseClip clip = to_pose_clip(motion);
  ASSERT_EQ(clip.poses.cols(), kinematics::pose_dim(22));
  EXPECT_EQ(clip.skeleton.translation_joint, 1);
  const Motion back = from_pose_clip(clip, motion.joint_channels);
  const Motion reread = parse(format(back), "back.bvh");
  for (int f = 0; f < motion.frame_count(); f += 5) {
    const auto expected = joint_positions(motion, f);
    const double tol = 1e-6 * std::max(1.0, expected.cwiseAbs().maxCoeff());
    // Position channels of joints other than Hips equal their OFFSET up to print noise (5e-6 cm).
    EXPECT_EIGEN_NEAR(kinematics::forward_kinematics(clip.skeleton, clip.poses.row(f).transpose()), expected, 1e-4);
    EXPECT_EIGEN_NEAR(joint_positions(back, f), expected, 1e-4);
    EXPECT_EIGEN_NEAR(joint_positions(reread, f), joint_positions(back, f), tol);
  }
}

}  // namespace
}  // namespace stylecast::bvh
