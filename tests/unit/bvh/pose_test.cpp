// BVH <-> canonical pose vectors: same joint positions both ways.
#include <gtest/gtest.h>

#include "bvh_text.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "test_support.hpp"

namespace stylecast::bvh {
namespace {

using test::JointSpec;

/// Positions agree to `relative` of the motion's extent (at least 1 unit).
void expect_same_positions(const kinematics::JointPositions& a, const kinematics::JointPositions& b, double relative) {
  ASSERT_EQ(a.rows(), b.rows());
  const double scale = std::max(1.0, a.cwiseAbs().maxCoeff());
  EXPECT_EIGEN_NEAR(a, b, relative * scale);
}

/// Frames where only the translation joint's position channels move; the others hold the OFFSET.
std::vector<std::vector<double>> frames_moving_only(const std::vector<JointSpec>& joints, int translation_joint,
                                                    int count, unsigned seed) {
  auto frames = test::random_frames(joints, count, seed);
  for (auto& frame : frames) {
    std::size_t c = 0;
    for (std::size_t j = 0; j < joints.size(); ++j)
      for (const auto& name : joints[j].channels) {
        if (name.find("position") != std::string::npos && static_cast<int>(j) != translation_joint)
          frame[c] = joints[j].offset[name[0] - 'X'];
        ++c;
      }
  }
  return frames;
}

std::vector<JointSpec> bandai_like(const std::string& order) {
  return {{"joint_Root", -1, {0, 0, 0}, test::six_channels(order), std::nullopt},
          {"Hips", 0, {4.5925, 91.4895, -427.239}, test::six_channels(order), std::nullopt},
          {"Spine", 1, {15.7357, 0, 0}, test::six_channels(order), std::nullopt},
          {"Head", 2, {30, 0, 0}, test::six_channels(order), Eigen::Vector3d::Zero()},
          {"UpperLeg_L", 1, {-2, 0, 9}, test::six_channels(order), std::nullopt},
          {"Foot_L", 4, {40, 0, 0}, test::six_channels(order), Eigen::Vector3d(0, 3, 5)}};
}

TEST(BvhPose, ToPoseClipHoldsTranslationAndExpmapsAndMatchesFk) {
  const auto joints = test::small_humanoid("ZXY");
  const Motion motion = parse(test::make_bvh(joints, test::random_frames(joints, 6)), "clip.bvh");
  const kinematics::PoseClip sut = to_pose_clip(motion);
  ASSERT_EQ(sut.frame_count(), 6);
  ASSERT_EQ(sut.poses.cols(), kinematics::pose_dim(9));
  EXPECT_EQ(sut.skeleton.translation_joint, 0);
  EXPECT_DOUBLE_EQ(sut.frame_time_s, motion.frame_time_s);
  for (int f = 0; f < 6; ++f) {
    EXPECT_EIGEN_NEAR(sut.poses.row(f).head<3>(), motion.channels.row(f).head<3>(), 0.0);
    EXPECT_LE(sut.poses.row(f).segment<3>(kinematics::rotation_index(4)).norm(), 3.14159265358979323846 + 1e-12);
    expect_same_positions(kinematics::forward_kinematics(sut.skeleton, sut.poses.row(f).transpose()),
                          joint_positions(motion, f), 1e-12);
  }
}

TEST(BvhPose, BandaiLikeTranslationJointIsHipsInThePoseVector) {
  const auto joints = bandai_like("ZXY");
  const Motion motion = parse(test::make_bvh(joints, frames_moving_only(joints, 1, 4, 3)), "bandai_like.bvh");
  ASSERT_EQ(motion.skeleton.translation_joint, 1);
  const kinematics::PoseClip sut = to_pose_clip(motion);
  EXPECT_EIGEN_NEAR(sut.poses.row(2).head<3>(), motion.channels.row(2).segment<3>(6), 0.0);
  for (int f = 0; f < 4; ++f)
    expect_same_positions(kinematics::forward_kinematics(sut.skeleton, sut.poses.row(f).transpose()),
                          joint_positions(motion, f), 1e-12);
}

TEST(BvhPose, BvhToPoseClipToBvhKeepsJointPositionsInEveryOrderAndLayout) {
  for (const char* order : {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"}) {
    const std::vector<std::pair<std::vector<JointSpec>, int>> cases = {{test::small_humanoid(order), 0},
                                                                       {bandai_like(order), 1}};
    for (const auto& [joints, translation_joint] : cases) {
      SCOPED_TRACE(std::string(order) + " " + joints[0].name);
      const Motion motion =
          parse(test::make_bvh(joints, frames_moving_only(joints, translation_joint, 8, 11)), "orig.bvh");
      const kinematics::PoseClip clip = to_pose_clip(motion);
      for (const bool own_layout : {true, false}) {
        const auto layout = own_layout ? motion.joint_channels : default_channel_layout(clip.skeleton);
        const Motion back = from_pose_clip(clip, layout);
        EXPECT_EQ(back.joint_channels, layout);
        EXPECT_EQ(back.skeleton.translation_joint, translation_joint);
        const Motion reread = parse(format(back), "back.bvh");
        for (int f = 0; f < motion.frame_count(); ++f) {
          expect_same_positions(joint_positions(back, f), joint_positions(motion, f), 1e-6);
          expect_same_positions(joint_positions(reread, f), joint_positions(motion, f), 1e-6);
        }
      }
    }
  }
}

TEST(BvhPose, FromPoseClipWithAnotherOrderKeepsPositions) {
  const auto joints = test::small_humanoid("ZXY");
  const Motion motion = parse(test::make_bvh(joints, test::random_frames(joints, 5)), "zxy.bvh");
  const kinematics::PoseClip clip = to_pose_clip(motion);
  std::vector<ChannelList> layout = default_channel_layout(clip.skeleton);
  for (auto& list : layout) {
    for (auto& c : list) {  // ZXY -> ZYX
      if (c == Channel::kXrotation) {
        c = Channel::kYrotation;
      } else if (c == Channel::kYrotation) {
        c = Channel::kXrotation;
      }
    }
  }
  const Motion back = from_pose_clip(clip, layout);
  EXPECT_EQ(back.skeleton.rotation_orders[3], kinematics::EulerOrder::kZYX);
  for (int f = 0; f < 5; ++f) expect_same_positions(joint_positions(back, f), joint_positions(motion, f), 1e-6);
}

TEST(BvhPose, DefaultChannelLayout) {
  const auto joints = bandai_like("YXZ");
  const Motion motion = parse(test::make_bvh(joints, frames_moving_only(joints, 1, 2, 5)), "layout.bvh");
  const auto sut = default_channel_layout(motion.skeleton);
  ASSERT_EQ(sut.size(), 6u);
  const ChannelList six = {Channel::kXposition, Channel::kYposition, Channel::kZposition,
                           Channel::kYrotation, Channel::kXrotation, Channel::kZrotation};
  EXPECT_EQ(sut[0], six);
  EXPECT_EQ(sut[1], six);  // the translation joint
  EXPECT_EQ(sut[2], (ChannelList{Channel::kYrotation, Channel::kXrotation, Channel::kZrotation}));
  EXPECT_EQ(sut[5].size(), 3u);
}

TEST(BvhPose, FromPoseClipRejectsLayoutsThatCannotCarryThePoses) {
  const auto joints = test::small_humanoid("ZXY");
  const Motion motion = parse(test::make_bvh(joints, test::random_frames(joints, 2)), "m.bvh");
  const kinematics::PoseClip clip = to_pose_clip(motion);
  auto layout = default_channel_layout(clip.skeleton);

  auto no_translation = layout;
  no_translation[0] = {Channel::kZrotation, Channel::kXrotation, Channel::kYrotation};
  EXPECT_THROW(from_pose_clip(clip, no_translation), std::invalid_argument);

  auto too_short = layout;
  too_short.pop_back();
  EXPECT_THROW(from_pose_clip(clip, too_short), std::invalid_argument);

  auto no_rotation = layout;
  no_rotation[4].clear();  // LeftLeg rotates in the random frames
  EXPECT_THROW(from_pose_clip(clip, no_rotation), std::invalid_argument);

  auto one_axis = layout;
  one_axis[4] = {Channel::kXrotation};
  EXPECT_THROW(from_pose_clip(clip, one_axis), std::invalid_argument);

  // A joint whose rotations are all identity may drop its rotation channels.
  kinematics::PoseClip still = clip;
  still.poses.block(0, kinematics::rotation_index(4), still.frame_count(), 3).setZero();
  EXPECT_NO_THROW(from_pose_clip(still, no_rotation));
}

}  // namespace
}  // namespace stylecast::bvh
