// kinematics/retarget.hpp: names of the common conventions, and poses carried between a
// skeleton and a renamed, Z-up, metre, A-pose copy of it.
#include "stylecast/kinematics/retarget.hpp"

#include <gtest/gtest.h>

#include <random>

#include <Eigen/Geometry>

#include "stylecast/common/error.hpp"
#include "stylecast/kinematics/rotation.hpp"
#include "test_support.hpp"

namespace stylecast::kinematics {
namespace {

using Side = JointMeaning::Side;

TEST(JointMeaning, TheConventionsNamesMeanTheSameParts) {
  struct Case {
    const char* name;
    Side side;
    const char* part;
  };
  const Case cases[] = {
      {"mixamorig:LeftUpLeg", Side::kLeft, "thigh"}, {"thigh.L", Side::kLeft, "thigh"},
      {"LThigh", Side::kLeft, "thigh"},              {"UpperLeg_L", Side::kLeft, "thigh"},
      {"L_Hip", Side::kLeft, "thigh"},               {"RightLeg", Side::kRight, "shin"},
      {"shin.R", Side::kRight, "shin"},              {"LowerLeg_R", Side::kRight, "shin"},
      {"Hips", Side::kCentre, "hips"},               {"Hip", Side::kCentre, "hips"},
      {"Armature|Hips", Side::kCentre, "hips"},      {"mixamorig:Spine1", Side::kCentre, "chest"},
      {"Chest", Side::kCentre, "chest"},             {"LeftForeArm", Side::kLeft, "forearm"},
      {"LFArm", Side::kLeft, "forearm"},             {"upper_arm.L", Side::kLeft, "upper_arm"},
      {"UpperArm_R", Side::kRight, "upper_arm"},     {"RightToeBase", Side::kRight, "toe"},
      {"Toes_L", Side::kLeft, "toe"},                {"Shoulder_L", Side::kLeft, "shoulder"},
      {"LeftShoulder", Side::kLeft, "shoulder"},     {"joint_Root", Side::kCentre, ""},
  };
  for (const Case& c : cases) {
    const JointMeaning m = joint_meaning(c.name);
    EXPECT_EQ(m.part, c.part) << c.name;
    EXPECT_EQ(m.side, c.side) << c.name;
  }
}

// A small Bandai-Namco-like skeleton (Y up, cm, T-pose arm) and its copy as another rig would
// export it (Mixamo names, Z up, metres), optionally with the arm hanging in an A-pose.
Skeleton bandai_like() {
  Skeleton s;
  s.joint_names = {"joint_Root", "Hips", "Spine", "Head", "UpperArm_L", "LowerArm_L", "UpperLeg_L", "LowerLeg_L", "Foot_L"};
  s.parents = {-1, 0, 1, 2, 2, 4, 1, 6, 7};
  s.offsets = {{0, 0, 0},   {0, 95, 0},  {0, 20, 0},   {0, 40, 0},  {15, 30, 0},
               {28, 0, 0},  {9, -5, 0},  {0, -42, 0},  {0, -40, 3}};
  s.end_sites.assign(s.parents.size(), std::nullopt);
  s.rotation_orders.assign(s.parents.size(), EulerOrder::kZXY);
  s.translation_joint = 1;
  s.up_axis = 1;
  s.length_unit = "cm";
  return s;
}

Skeleton exported(bool a_pose) {
  Skeleton s = bandai_like();
  s.joint_names = {"Armature", "mixamorig:Hips", "mixamorig:Spine", "mixamorig:Head", "mixamorig:LeftArm",
                   "mixamorig:LeftForeArm", "mixamorig:LeftUpLeg", "mixamorig:LeftLeg", "mixamorig:LeftFoot"};
  const Eigen::Matrix3d c = up_axis_change(1, 2);
  for (auto& o : s.offsets) o = c * o / 100.0;
  // A-pose: the upper arm (UpperArm_L -> LowerArm_L) hangs 46 degrees below level.
  if (a_pose) s.offsets[5] = c * Eigen::Vector3d(28 * std::cos(0.8), -28 * std::sin(0.8), 0) / 100.0;
  s.up_axis = 2;
  s.length_unit = "m";
  return s;
}

Eigen::VectorXd random_pose(const Skeleton& s, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> angle(-0.6, 0.6);
  Eigen::VectorXd pose(pose_dim(s.joint_count()));
  pose.head<3>() << 40, 93, -25;
  for (int i = 3; i < pose.size(); ++i) pose[i] = angle(rng);
  pose.segment<3>(3).setZero();  // the fixed origin does not turn
  return pose;
}

TEST(Retarget, AnotherRigsNamesUnitsAndUpAxisGiveTheSameWorldPositions) {
  const Skeleton source = bandai_like(), target = exported(false);
  const JointMap map = match_joints(source, target);
  EXPECT_EQ(map.unmapped(target), std::vector<std::string>{"Armature"}) << map.describe(source, target);
  const Retargeter r(source, target, map);
  EXPECT_NEAR(r.path_scale(), 0.01, 1e-12);  // cm -> m, same body
  const Eigen::Matrix3d c = up_axis_change(1, 2);
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const Eigen::VectorXd pose = random_pose(source, seed);
    const JointPositions expected = (forward_kinematics(source, pose) / 100.0) * c.transpose();
    EXPECT_EIGEN_NEAR(forward_kinematics(target, r.apply_pose(pose)), expected, 1e-9);
  }
}

TEST(Retarget, ATPoseRigDrivesAnAPoseModelAndTheWayBackIsExact) {
  const Skeleton source = bandai_like(), target = exported(true);
  const Retargeter there(source, target, match_joints(source, target));
  // At rest the source's upper arm is level: the A-pose target's is turned level too.
  Eigen::VectorXd rest = Eigen::VectorXd::Zero(pose_dim(source.joint_count()));
  rest.head<3>() = source.offsets[1];
  const JointPositions p = forward_kinematics(target, there.apply_pose(rest));
  const Eigen::Vector3d upper_arm = (p.row(5) - p.row(4)).transpose();
  EXPECT_NEAR(upper_arm.normalized().dot(Eigen::Vector3d::UnitX()), 1.0, 1e-9) << upper_arm.transpose();
  // Back: the inverse map, the inverse alignment.
  const Retargeter back(target, source, there.inverse_map());
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const Eigen::VectorXd pose = random_pose(source, seed);
    const Eigen::VectorXd again = back.apply_pose(there.apply_pose(pose));
    EXPECT_EIGEN_NEAR(forward_kinematics(source, again), forward_kinematics(source, pose), 1e-9);
  }
}

TEST(Retarget, TheRestSubtreeFixesTheTurnAboutABoneNotJustItsDirection) {
  // A source that faces another way at rest: its arm and leg turned 90 degrees about the
  // vertical (the spine, the hips' first bone, is vertical, so its direction alone cannot
  // tell). At rest the target's thigh and foot must point where the source's do.
  const Skeleton target = bandai_like();
  Skeleton source = target;
  const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int j : {4, 5, 6, 7, 8}) source.offsets[j] = turn * source.offsets[j];
  const Retargeter r(source, target, match_joints(source, target));
  Eigen::VectorXd rest = Eigen::VectorXd::Zero(pose_dim(source.joint_count()));
  rest.head<3>() = source.offsets[1];
  const JointPositions ps = forward_kinematics(source, rest);
  const JointPositions pt = forward_kinematics(target, r.apply_pose(rest));
  const Eigen::Vector3d hip_s = (ps.row(6) - ps.row(1)).transpose(), hip_t = (pt.row(6) - pt.row(1)).transpose();
  EXPECT_NEAR(hip_t.normalized().dot(hip_s.normalized()), 1.0, 1e-9) << hip_t.transpose() << " vs " << hip_s.transpose();
  const Eigen::Vector3d foot_s = (ps.row(8) - ps.row(7)).transpose(), foot_t = (pt.row(8) - pt.row(7)).transpose();
  EXPECT_NEAR(foot_t.normalized().dot(foot_s.normalized()), 1.0, 1e-9) << foot_t.transpose() << " vs " << foot_s.transpose();
}

TEST(Retarget, ASkeletonThatCannotPlaceTheBodyIsRefusedNamingTheMissingJoints) {
  Skeleton arm;
  arm.joint_names = {"Shoulder", "Elbow", "Wrist"};
  arm.parents = {-1, 0, 1};
  arm.offsets = {{0, 0, 0}, {30, 0, 0}, {25, 0, 0}};
  arm.end_sites.assign(3, std::nullopt);
  arm.rotation_orders.assign(3, EulerOrder::kZXY);
  const Skeleton target = bandai_like();
  try {
    Retargeter(arm, target, match_joints(arm, target));
    FAIL() << "accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("'Hips' has no source"), std::string::npos) << what;
    EXPECT_NE(what.find("UpperLeg_L"), std::string::npos) << what;
  }
  EXPECT_THROW(match_joints(arm, target, {{"Hips", "Pelvis"}}), InputError);  // no such source joint
}

TEST(InterpolatePose, SlerpsRotationsAndLerpsTheRoot) {
  Eigen::VectorXd a = Eigen::VectorXd::Zero(6), b = Eigen::VectorXd::Zero(6);
  b[0] = 2.0;
  b[4] = 1.0;  // 1 rad about y
  const Eigen::VectorXd mid = interpolate_pose(a, b, 0.5);
  EXPECT_NEAR(mid[0], 1.0, 1e-12);
  EXPECT_NEAR(mid[4], 0.5, 1e-9);
}

TEST(Resample, SixtyFramesASecondBecomeThirtyAndBackAlongTheSameMotion) {
  // A turn about Z at 1 rad/s and a walk at 1 m/s, sampled at 60 fps for 1 s (61 frames).
  PoseSequence at60(61, pose_dim(1));
  for (int f = 0; f < 61; ++f) {
    const double t = f / 60.0;
    at60.row(f) << t, 0, 0, 0, 0, t;
  }
  const PoseSequence at30 = resample(at60, 1 / 60.0, 1 / 30.0);
  ASSERT_EQ(at30.rows(), 31);
  for (int k = 0; k < 31; ++k) {
    EXPECT_NEAR(at30(k, 0), k / 30.0, 1e-12);
    EXPECT_NEAR(at30(k, 5), k / 30.0, 1e-12);
  }
  // Up again: the frames in between are interpolated on the same turn (slerp is exact on it).
  const PoseSequence again = resample(at30, 1 / 30.0, 1 / 60.0);
  ASSERT_EQ(again.rows(), 61);
  EXPECT_EIGEN_NEAR(again, at60, 1e-9);
  // 50 -> 30 fps (H3.6M's rate to the locomotion model's): 1 s of 51 frames gives 31.
  EXPECT_EQ(resample(PoseSequence::Zero(51, pose_dim(2)), 1 / 50.0, 1 / 30.0).rows(), 31);
  EXPECT_THROW(resample(at60, 0.0, 1 / 30.0), std::invalid_argument);
}

TEST(SamplePoses, AtAnyOffsetAndStepAndHeldAtTheEnds) {
  // A walk at 1 m/s with a turn at 1 rad/s, 30 fps for 1 s; sampled at 120 fps from 10 ms on.
  PoseSequence at30(31, pose_dim(1));
  for (int f = 0; f < 31; ++f) at30.row(f) << f / 30.0, 0, 0, 0, 0, f / 30.0;
  const PoseSequence s = sample_poses(at30, 1 / 30.0, 0.01, 1 / 120.0, 125);
  ASSERT_EQ(s.rows(), 125);
  for (int k = 0; k < 125; ++k) {
    const double t = std::min(0.01 + k / 120.0, 1.0);  // past 1 s: the last frame
    EXPECT_NEAR(s(k, 0), t, 1e-12) << k;
    EXPECT_NEAR(s(k, 5), t, 1e-9) << k;
  }
  EXPECT_NEAR(sample_poses(at30, 1 / 30.0, -0.5, 0.1, 1)(0, 0), 0.0, 1e-12);  // before the start: the first
  EXPECT_EQ(sample_poses(at30, 1 / 30.0, 0, 0.1, 0).rows(), 0);
  EXPECT_THROW(sample_poses(at30, 1 / 30.0, 0, 0.0, 3), std::invalid_argument);
  EXPECT_THROW(sample_poses(PoseSequence(0, pose_dim(1)), 1 / 30.0, 0, 0.1, 3), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::kinematics
