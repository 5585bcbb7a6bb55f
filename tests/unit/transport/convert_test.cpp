// Messages <-> the canonical pose layout, and the time helpers.
#include <gtest/gtest.h>

#include <cmath>

#include "stylecast/kinematics/rotation.hpp"
#include "stylecast/transport/convert.hpp"
#include "stylecast/transport/time.hpp"
#include "test_support.hpp"
#include "transport_samples.hpp"

namespace stylecast::transport {
namespace {

using test::sample_pose;
using test::sample_poses;
using test::sample_skeleton;

TEST(ConvertSkeleton, RoundTripKeepsEveryFieldAndTheStableId) {
  const kinematics::Skeleton original = sample_skeleton();
  const msgs::Skeleton msg = skeleton_to_msg(original, 0.02);
  EXPECT_EQ(msg.stable_id(), original.stable_id());
  EXPECT_EQ(msg.length_unit(), msgs::LENGTH_UNIT_CENTIMETER);
  EXPECT_EQ(msg.up_axis(), msgs::UP_AXIS_Y);
  EXPECT_DOUBLE_EQ(msg.frame_time_s(), 0.02);
  ASSERT_EQ(msg.joints_size(), 4);
  EXPECT_EQ(msg.joints(3).rotation_order(), msgs::ROTATION_ORDER_XYZ);
  EXPECT_TRUE(msg.joints(2).has_end_site());
  EXPECT_FALSE(msg.joints(1).has_end_site());

  const auto sut = skeleton_from_msg(msg);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EQ(sut->joint_names, original.joint_names);
  EXPECT_EQ(sut->parents, original.parents);
  EXPECT_EQ(sut->rotation_orders, original.rotation_orders);
  EXPECT_EQ(sut->translation_joint, original.translation_joint);
  EXPECT_EQ(sut->up_axis, original.up_axis);
  EXPECT_EQ(sut->length_unit, original.length_unit);
  for (int j = 0; j < original.joint_count(); ++j) {
    EXPECT_EQ(sut->offsets[j], original.offsets[j]) << j;
    EXPECT_EQ(sut->end_sites[j].has_value(), original.end_sites[j].has_value()) << j;
  }
  EXPECT_EQ(*sut->end_sites[2], *original.end_sites[2]);
  EXPECT_EQ(sut->stable_id(), msg.stable_id());
}

TEST(ConvertSkeleton, EveryLengthUnitAndUpAxisMaps) {
  kinematics::Skeleton s = sample_skeleton();
  for (const char* unit : {"m", "cm", "mm", "in"}) {
    s.length_unit = unit;
    for (int axis = 0; axis < 3; ++axis) {
      s.up_axis = axis;
      const auto back = skeleton_from_msg(skeleton_to_msg(s, 0.01));
      ASSERT_TRUE(back) << back.error().message;
      EXPECT_EQ(back->length_unit, unit);
      EXPECT_EQ(back->up_axis, axis);
    }
  }
}

TEST(ConvertSkeleton, BadSkeletonsThrowOnTheWayOut) {
  kinematics::Skeleton s = sample_skeleton();
  s.length_unit = "furlong";
  EXPECT_THROW(skeleton_to_msg(s, 0.01), std::invalid_argument);
  EXPECT_THROW(skeleton_to_msg(sample_skeleton(), 0.0), std::invalid_argument);
  s = sample_skeleton();
  s.parents[1] = 3;
  EXPECT_THROW(skeleton_to_msg(s, 0.01), std::invalid_argument);
}

TEST(ConvertSkeleton, FromMsgRejectsAnIdThatIsNotTheHash) {
  msgs::Skeleton msg = skeleton_to_msg(sample_skeleton(), 0.01);
  msg.mutable_joints(0)->set_name("Pelvis");
  const auto sut = skeleton_from_msg(msg);
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().error, DecodeError::kInconsistent);
}

TEST(ConvertPose, RoundTripReproducesThePose) {
  const kinematics::Skeleton s = sample_skeleton();
  const PoseLayout layout = PoseLayout::of(s);
  const Eigen::VectorXd pose = sample_pose(s.joint_count(), 3);
  const msgs::PoseFrame msg = pose_to_msg(layout, pose, 17);
  EXPECT_EQ(msg.skeleton_id(), s.stable_id());
  EXPECT_EQ(msg.frame_index(), 17u);
  EXPECT_EQ(msg.joint_count(), 4u);
  EXPECT_EQ(msg.rotations_wxyz_size(), 16);
  EXPECT_DOUBLE_EQ(msg.root_position().x(), 13.0);

  const auto sut = pose_from_msg(layout, msg);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EIGEN_NEAR(*sut, pose, 1e-12);
}

// The wire order is (w, x, y, z): a quarter turn about z is (cos 45, 0, 0, sin 45).
TEST(ConvertPose, QuaternionsAreWrittenWFirst) {
  const PoseLayout layout{123, 1};
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(6);
  pose(5) = EIGEN_PI / 2;  // expmap of joint 0 = (0, 0, pi/2)
  const msgs::PoseFrame msg = pose_to_msg(layout, pose, 0);
  EXPECT_NEAR(msg.rotations_wxyz(0), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(msg.rotations_wxyz(1), 0.0, 1e-15);
  EXPECT_NEAR(msg.rotations_wxyz(2), 0.0, 1e-15);
  EXPECT_NEAR(msg.rotations_wxyz(3), std::sqrt(0.5), 1e-15);
}

TEST(ConvertPose, NegatedQuaternionsGiveTheSamePose) {
  const kinematics::Skeleton s = sample_skeleton();
  const PoseLayout layout = PoseLayout::of(s);
  const Eigen::VectorXd pose = sample_pose(s.joint_count(), 1);
  msgs::PoseFrame msg = pose_to_msg(layout, pose, 0);
  for (double& v : *msg.mutable_rotations_wxyz()) v = -v;
  const auto sut = pose_from_msg(layout, msg);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EIGEN_NEAR(*sut, pose, 1e-12);
}

TEST(ConvertPose, RotationsNearPiAndZeroSurvive) {
  const PoseLayout layout{99, 3};
  Eigen::VectorXd pose(kinematics::pose_dim(3));
  pose << 1, 2, 3, 0, 0, 0, 0, EIGEN_PI - 1e-6, 0, 1e-9, 0, 0;
  const auto sut = pose_from_msg(layout, pose_to_msg(layout, pose, 0));
  ASSERT_TRUE(sut) << sut.error().message;
  for (int j = 0; j < 3; ++j)
    EXPECT_TRUE(kinematics::expmap_to_matrix(sut->segment<3>(3 + 3 * j))
                    .isApprox(kinematics::expmap_to_matrix(pose.segment<3>(3 + 3 * j)), 1e-9))
        << "joint " << j;
}

TEST(ConvertPose, WrongJointCountIsASizeMismatch) {
  const kinematics::Skeleton s = sample_skeleton();
  const msgs::PoseFrame msg = pose_to_msg(PoseLayout::of(s), sample_pose(4), 0);
  const auto sut = pose_from_msg(PoseLayout{s.stable_id(), 5}, msg);
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().error, DecodeError::kSizeMismatch);
  EXPECT_EQ(sut.error().message, "joint_count 4, the skeleton has 5 joints");
}

TEST(ConvertPose, AnotherSkeletonsFrameIsInconsistent) {
  const kinematics::Skeleton s = sample_skeleton();
  const msgs::PoseFrame msg = pose_to_msg(PoseLayout::of(s), sample_pose(4), 0);
  const auto sut = pose_from_msg(PoseLayout{s.stable_id() + 1, 4}, msg);
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().error, DecodeError::kInconsistent);
}

TEST(ConvertPose, MalformedFrameIsAnErrorNotACrash) {
  const kinematics::Skeleton s = sample_skeleton();
  msgs::PoseFrame msg = pose_to_msg(PoseLayout::of(s), sample_pose(4), 0);
  msg.mutable_rotations_wxyz()->Truncate(7);
  const auto sut = pose_from_msg(PoseLayout::of(s), msg);
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().error, DecodeError::kSizeMismatch);
}

TEST(ConvertPose, CallerBugsThrow) {
  const PoseLayout layout{1, 4};
  EXPECT_THROW(pose_to_msg(layout, Eigen::VectorXd::Zero(14), 0), std::invalid_argument);
  Eigen::VectorXd nan_pose = Eigen::VectorXd::Zero(15);
  nan_pose(4) = std::nan("");
  EXPECT_THROW(pose_to_msg(layout, nan_pose, 0), std::invalid_argument);
  EXPECT_THROW(pose_to_msg(PoseLayout{}, Eigen::VectorXd::Zero(3), 0), std::invalid_argument);
  EXPECT_THROW(clip_to_msg(layout, kinematics::PoseSequence(0, 15), 0.1), std::invalid_argument);
  EXPECT_THROW(clip_to_msg(layout, sample_poses(4, 2), -1.0), std::invalid_argument);
}

TEST(ConvertClip, RoundTripReproducesEveryFrame) {
  const kinematics::Skeleton s = sample_skeleton();
  const PoseLayout layout = PoseLayout::of(s);
  const kinematics::PoseSequence poses = sample_poses(s.joint_count(), 6);
  const msgs::PoseClip msg = clip_to_msg(layout, poses, 0.04);
  EXPECT_EQ(msg.frame_count(), 6u);
  EXPECT_EQ(msg.root_positions_size(), 18);
  EXPECT_EQ(msg.rotations_wxyz_size(), 96);
  const auto sut = clip_from_msg(layout, msg);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EIGEN_NEAR(*sut, poses, 1e-12);
}

TEST(ConvertWindow, JointPositionsAreTheForwardKinematicsOfTheFrames) {
  const kinematics::Skeleton s = sample_skeleton();
  const kinematics::PoseSequence poses = sample_poses(s.joint_count(), 4);
  const msgs::PredictedWindow msg = window_to_msg(s, poses, 100, 0.05);
  EXPECT_EQ(msg.first_frame_index(), 100u);
  EXPECT_EQ(msg.frames().frame_count(), 4u);
  EXPECT_DOUBLE_EQ(msg.frames().frame_time_s(), 0.05);
  ASSERT_EQ(msg.joint_positions_size(), 3 * 4 * 4);

  const auto sut = window_from_msg(PoseLayout::of(s), msg);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EIGEN_NEAR(sut->poses, poses, 1e-12);
  ASSERT_EQ(sut->joint_positions.size(), 4u);
  for (int f = 0; f < 4; ++f) {
    const kinematics::JointPositions expected = kinematics::forward_kinematics(s, poses.row(f).transpose());
    EXPECT_EIGEN_NEAR(sut->joint_positions[f], expected, 1e-12);
  }
  // The root follows the translation channel.
  EXPECT_NEAR(sut->joint_positions[2](0, 0), poses(2, 0), 1e-12);
}

TEST(ConvertWindow, PositionsInAnotherUnitAndUpAxisSaySoAndDecodeBackIntoTheSkeletons) {
  const kinematics::Skeleton s = sample_skeleton();  // cm, Y up
  const kinematics::PoseSequence poses = sample_poses(s.joint_count(), 3);
  const msgs::PredictedWindow msg = window_to_msg(s, poses, 7, 0.05, PositionFrame{"m", 2});
  EXPECT_EQ(msg.position_unit(), "m");
  EXPECT_EQ(msg.position_up_axis(), 2u);
  ASSERT_EQ(msg.root_trajectory_size(), 3 * 3);
  const int J = s.joint_count();
  for (int f = 0; f < 3; ++f) {
    const kinematics::JointPositions p = kinematics::forward_kinematics(s, poses.row(f).transpose());
    for (int j = 0; j < J; ++j) {  // Y up, cm -> Z up, m: (x, y, z) -> (x, -z, y) / 100
      EXPECT_NEAR(msg.joint_positions(3 * (f * J + j) + 0), p(j, 0) / 100, 1e-12);
      EXPECT_NEAR(msg.joint_positions(3 * (f * J + j) + 1), -p(j, 2) / 100, 1e-12);
      EXPECT_NEAR(msg.joint_positions(3 * (f * J + j) + 2), p(j, 1) / 100, 1e-12);
    }
    for (int a = 0; a < 3; ++a)
      EXPECT_DOUBLE_EQ(msg.root_trajectory(3 * f + a), msg.joint_positions(3 * (f * J + s.translation_joint) + a));
  }
  const auto sut = window_from_msg(PoseLayout::of(s), msg);
  ASSERT_TRUE(sut) << sut.error().message;
  for (int f = 0; f < 3; ++f)
    EXPECT_EIGEN_NEAR(sut->joint_positions[f], kinematics::forward_kinematics(s, poses.row(f).transpose()), 1e-9);
  // The skeleton's own: said by nothing, the root trajectory still there.
  const msgs::PredictedWindow own = window_to_msg(s, poses, 7, 0.05);
  EXPECT_TRUE(own.position_unit().empty());
  EXPECT_EQ(own.position_up_axis(), 0u);
  EXPECT_EQ(own.root_trajectory_size(), 9);
  // What a decoder refuses: an unknown unit or axis, a trajectory of the wrong size.
  msgs::PredictedWindow bad = msg;
  bad.set_position_unit("furlong");
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), bad).error().error, DecodeError::kOutOfRange);
  bad = msg;
  bad.set_position_up_axis(3);
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), bad).error().error, DecodeError::kOutOfRange);
  bad = msg;
  bad.add_root_trajectory(0.0);
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), bad).error().error, DecodeError::kSizeMismatch);
  EXPECT_THROW(window_to_msg(s, poses, 7, 0.05, PositionFrame{"furlong", 0}), std::invalid_argument);
}

TEST(ConvertWindow, ASpreadTravelsInThePositionUnitAndDecodesBackIntoTheSkeletons) {
  const kinematics::Skeleton s = sample_skeleton();  // cm
  const kinematics::PoseSequence poses = sample_poses(s.joint_count(), 3);
  const int J = s.joint_count();
  Eigen::MatrixXd spread(3, J);
  for (int f = 0; f < 3; ++f)
    for (int j = 0; j < J; ++j) spread(f, j) = 1.0 + f + 0.1 * j;
  const msgs::PredictedWindow msg = window_to_msg(s, poses, 7, 0.05, PositionFrame{"m", 2}, spread);
  ASSERT_EQ(msg.joint_spread_size(), 3 * J);
  for (int f = 0; f < 3; ++f)
    for (int j = 0; j < J; ++j) EXPECT_NEAR(msg.joint_spread(f * J + j), spread(f, j) / 100, 1e-12);  // cm -> m
  const auto sut = window_from_msg(PoseLayout::of(s), msg);
  ASSERT_TRUE(sut) << sut.error().message;
  EXPECT_EIGEN_NEAR(sut->joint_spread, spread, 1e-12);
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), window_to_msg(s, poses, 7, 0.05))->joint_spread.size(), 0);
  msgs::PredictedWindow bad = msg;
  bad.add_joint_spread(0.0);
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), bad).error().error, DecodeError::kSizeMismatch);
  bad = msg;
  bad.set_joint_spread(1, -0.5);
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), bad).error().error, DecodeError::kOutOfRange);
  bad.set_joint_spread(1, std::nan(""));
  EXPECT_EQ(window_from_msg(PoseLayout::of(s), bad).error().error, DecodeError::kNonFinite);
  EXPECT_THROW(window_to_msg(s, poses, 7, 0.05, {}, Eigen::MatrixXd::Ones(2, J)), std::invalid_argument);
}

TEST(ConvertWindow, WrongSizedPositionsAreASizeMismatch) {
  const kinematics::Skeleton s = sample_skeleton();
  msgs::PredictedWindow msg = window_to_msg(s, sample_poses(4, 2), 0, 0.05);
  msg.add_joint_positions(1.0);
  const auto sut = window_from_msg(PoseLayout::of(s), msg);
  ASSERT_FALSE(sut);
  EXPECT_EQ(sut.error().error, DecodeError::kSizeMismatch);
}

TEST(Time, SystemTimeRoundTripsToTheNanosecond) {
  const auto now = std::chrono::system_clock::now();
  const google::protobuf::Timestamp t = to_timestamp(now);
  EXPECT_TRUE(is_valid(t));
  EXPECT_EQ(to_system_time(t), now);
}

TEST(Time, TimesBeforeTheEpochKeepNanosPositive) {
  const auto t = to_timestamp(std::chrono::system_clock::time_point(std::chrono::nanoseconds(-1'500'000'000)));
  EXPECT_EQ(t.seconds(), -2);
  EXPECT_EQ(t.nanos(), 500'000'000);
  EXPECT_EQ(to_system_time(t).time_since_epoch(), std::chrono::nanoseconds(-1'500'000'000));
}

TEST(Time, SteadyTimeMapsNearWallClockAndRoundTrips) {
  const auto steady = std::chrono::steady_clock::now();
  const auto system = std::chrono::system_clock::now();
  const google::protobuf::Timestamp t = to_timestamp(steady);
  EXPECT_EQ(to_steady_time(t), steady);
  // The anchor is one reading of both clocks: the mapped time is close to the wall clock.
  EXPECT_LT(std::chrono::abs(to_system_time(t) - system), std::chrono::seconds(1));
  // Steady intervals are preserved exactly.
  const auto later = to_timestamp(steady + std::chrono::milliseconds(1234));
  EXPECT_EQ(to_system_time(later) - to_system_time(t), std::chrono::milliseconds(1234));
}

TEST(Time, NowIsOnTheSteadyClockLikeTheCaptureTimes) {
  // now_timestamp() and to_timestamp(steady) share one anchor: between them is exactly the
  // steady time that passed, whatever the wall clock did (steps would show in system_clock).
  const auto before = std::chrono::steady_clock::now();
  const auto now = to_steady_time(now_timestamp());
  const auto after = std::chrono::steady_clock::now();
  EXPECT_LE(before, now);
  EXPECT_LE(now, after);
}

TEST(Time, DurationsKeepTheSignOfSeconds) {
  const auto d = to_duration(std::chrono::nanoseconds(-1'250'000'000));
  EXPECT_EQ(d.seconds(), -1);
  EXPECT_EQ(d.nanos(), -250'000'000);
  EXPECT_TRUE(is_valid(d));
  EXPECT_EQ(to_nanoseconds(d), std::chrono::nanoseconds(-1'250'000'000));
  EXPECT_EQ(to_nanoseconds(to_duration(std::chrono::microseconds(3500))), std::chrono::microseconds(3500));
  google::protobuf::Duration mixed;
  mixed.set_seconds(1);
  mixed.set_nanos(-1);
  EXPECT_FALSE(is_valid(mixed));
  google::protobuf::Timestamp bad;
  bad.set_nanos(1'000'000'000);
  EXPECT_FALSE(is_valid(bad));
  bad.set_nanos(0);
  bad.set_seconds(253402300799);  // 9999-12-31: valid protobuf, beyond nanosecond time points
  EXPECT_FALSE(is_valid(bad));
}

}  // namespace
}  // namespace stylecast::transport
