#include "stylecast/kinematics/pose_vector.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "test_support.hpp"

namespace stylecast::kinematics {
namespace {

// root -> spine -> head, root -> leg: enough to see parents and offsets compose.
Skeleton small_skeleton(int translation_joint = 0) {
  Skeleton s;
  s.joint_names = {"root", "spine", "head", "leg"};
  s.parents = {-1, 0, 1, 0};
  s.offsets = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 10, 0), Eigen::Vector3d(0, 5, 0),
               Eigen::Vector3d(2, -8, 0)};
  s.end_sites.assign(4, std::nullopt);
  s.rotation_orders.assign(4, EulerOrder::kZXY);
  s.translation_joint = translation_joint;
  return s;
}

Eigen::VectorXd random_pose(const Skeleton& s, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 0.7);
  Eigen::VectorXd pose(pose_dim(s.joint_count()));
  for (Eigen::Index i = 0; i < pose.size(); ++i) pose[i] = n(rng);
  pose.head<3>() *= 50.0;
  return pose;
}

TEST(PoseVector, LayoutMatchesH36mFiles) {
  EXPECT_EQ(pose_dim(32), 99);
  EXPECT_EQ(rotation_index(0), 3);
  EXPECT_EQ(rotation_index(31), 96);
}

TEST(ForwardKinematics, RestPoseIsTheSumOfOffsets) {
  const Skeleton s = small_skeleton();
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(pose_dim(4));
  pose.head<3>() << 1, 2, 3;
  const JointPositions p = forward_kinematics(s, pose);
  EXPECT_EIGEN_NEAR(p.row(2), Eigen::RowVector3d(1, 17, 3), 1e-12);
  EXPECT_EIGEN_NEAR(p.row(3), Eigen::RowVector3d(3, -6, 3), 1e-12);
}

TEST(ForwardKinematics, ParentRotationMovesTheChildren) {
  const Skeleton s = small_skeleton();
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(pose_dim(4));
  pose.segment<3>(rotation_index(1)) << 0, 0, M_PI / 2;  // spine rotates 90 deg about Z
  const JointPositions p = forward_kinematics(s, pose);
  EXPECT_EIGEN_NEAR(p.row(1), Eigen::RowVector3d(0, 10, 0), 1e-12);  // joint itself stays
  EXPECT_EIGEN_NEAR(p.row(2), Eigen::RowVector3d(-5, 10, 0), 1e-12);
  EXPECT_EIGEN_NEAR(p.row(3), Eigen::RowVector3d(2, -8, 0), 1e-12);  // other branch untouched
}

TEST(ForwardKinematics, RejectsWrongPoseSize) {
  EXPECT_THROW(forward_kinematics(small_skeleton(), Eigen::VectorXd::Zero(5)), std::invalid_argument);
}

TEST(Canonicalise, ReferenceFrameEndsAtOriginFacingForward) {
  const Skeleton s = small_skeleton();
  std::mt19937 rng(3);
  PoseSequence poses(5, pose_dim(4));
  for (int f = 0; f < 5; ++f) poses.row(f) = random_pose(s, rng).transpose();
  const CanonicalFrame frame = canonical_frame(s, poses.row(2).transpose());
  const PoseSequence c = canonicalise(s, poses, frame);
  EXPECT_NEAR(heading_rad(s, c.row(2).transpose()), 0.0, 1e-9);
  EXPECT_NEAR(c(2, 0), 0.0, 1e-9);
  EXPECT_NEAR(c(2, 2), 0.0, 1e-9);
  EXPECT_NEAR(c(2, 1), poses(2, 1), 1e-9);  // height kept
  EXPECT_EIGEN_NEAR(decanonicalise(s, c, frame), poses, 1e-9);
}

TEST(Canonicalise, IsARigidMotionAboutTheVerticalAxis) {
  const Skeleton s = small_skeleton();
  std::mt19937 rng(5);
  PoseSequence poses(3, pose_dim(4));
  for (int f = 0; f < 3; ++f) poses.row(f) = random_pose(s, rng).transpose();
  const CanonicalFrame frame = canonical_frame(s, poses.row(0).transpose());
  const PoseSequence c = canonicalise(s, poses, frame);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(-frame.heading_rad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  for (int f = 0; f < 3; ++f) {
    const JointPositions before = forward_kinematics(s, poses.row(f).transpose());
    const JointPositions after = forward_kinematics(s, c.row(f).transpose());
    for (int j = 0; j < 4; ++j) {
      const Eigen::Vector3d expected = R * (before.row(j).transpose() - frame.origin);
      EXPECT_EIGEN_NEAR(after.row(j).transpose(), expected, 1e-9);
    }
  }
}

TEST(Canonicalise, SameMotionAtAnotherPlaceAndHeadingGivesTheSameClip) {
  // Why canonicalise: a style must not be readable off where the actor started.
  const Skeleton s = small_skeleton();
  std::mt19937 rng(11);
  PoseSequence poses(4, pose_dim(4));
  for (int f = 0; f < 4; ++f) poses.row(f) = random_pose(s, rng).transpose();
  const CanonicalFrame shift{Eigen::Vector3d(300, 0, -120), 1.1};
  const PoseSequence moved = decanonicalise(s, poses, shift);
  const PoseSequence a = canonicalise(s, poses, canonical_frame(s, poses.row(0).transpose()));
  const PoseSequence b = canonicalise(s, moved, canonical_frame(s, moved.row(0).transpose()));
  EXPECT_EIGEN_NEAR(a, b, 1e-8);
}

TEST(Skeleton, StableIdDependsOnStructure) {
  Skeleton a = small_skeleton();
  Skeleton b = small_skeleton();
  EXPECT_EQ(a.stable_id(), b.stable_id());
  b.offsets[2].y() += 0.01;
  EXPECT_NE(a.stable_id(), b.stable_id());
  EXPECT_NO_THROW(a.validate());
  a.parents[1] = 3;
  EXPECT_THROW(a.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::kinematics
