// The local-motion layout (pose_vector.hpp: to_local, from_local, local_velocity): what makes
// the Bandai-Namco model's encoder incremental is that every feature it reads is the same
// whatever frame the motion is expressed in.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "stylecast/kinematics/pose_vector.hpp"
#include "test_support.hpp"

namespace stylecast::kinematics {
namespace {

Skeleton walker_skeleton() {
  Skeleton s;
  s.joint_names = {"root", "hips", "spine", "leg"};
  s.parents = {-1, 0, 1, 1};
  s.offsets = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, 10, 0),
               Eigen::Vector3d(2, -8, 0)};
  s.end_sites.assign(4, std::nullopt);
  s.rotation_orders.assign(4, EulerOrder::kZXY);
  s.translation_joint = 1;  // as in Bandai-Namco: a static root above the hips
  return s;
}

/// A walk that turns by `turn` rad per frame (more than pi in total over 40 frames at 0.12).
PoseSequence turning_walk(const Skeleton& s, double turn, std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 0.2);
  const int F = 40;
  PoseSequence poses = PoseSequence::Zero(F, pose_dim(s.joint_count()));
  Eigen::Vector3d position(30, 90, -20);
  double heading = 2.5;
  for (int f = 0; f < F; ++f) {
    heading += turn;
    position += Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitY()) * Eigen::Vector3d(0, 0, 4);
    poses.row(f).head<3>() = position.transpose();
    // Pitch only (about the side axis): it leaves the heading of the forward axis exact.
    const Eigen::Matrix3d tilt = expmap_to_matrix(Eigen::Vector3d(n(rng), 0, 0));
    const Eigen::Matrix3d R = Eigen::AngleAxisd(heading, Eigen::Vector3d::UnitY()).toRotationMatrix() * tilt;
    poses.row(f).segment<3>(rotation_index(1)) = matrix_to_expmap(R).transpose();
    for (int j : {2, 3}) poses.row(f).segment<3>(rotation_index(j)) << n(rng), n(rng), n(rng);
  }
  return poses;
}

PoseSequence moved(const Skeleton& s, const PoseSequence& poses, double yaw, const Eigen::Vector3d& shift) {
  CanonicalFrame f;
  f.origin = shift;
  f.heading_rad = yaw;
  return decanonicalise(s, poses, f);
}

TEST(LocalMotion, RoundTripsAndTheReferenceIsAtTheOriginWithHeadingZero) {
  const Skeleton s = walker_skeleton();
  std::mt19937 rng(1);
  const PoseSequence poses = turning_walk(s, 0.12, rng);
  const auto t = trajectory_dims(s);
  for (Eigen::Index ref : {Eigen::Index{0}, Eigen::Index{17}, poses.rows() - 1}) {
    CanonicalFrame frame;
    const PoseSequence local = to_local(s, poses, ref, &frame);
    ASSERT_EQ(local.cols(), local_dim(s.joint_count()));
    EXPECT_NEAR(local(ref, t.heading), 0.0, 1e-9);
    EXPECT_NEAR(local(ref, t.forward), 0.0, 1e-9);
    EXPECT_NEAR(local(ref, t.side), 0.0, 1e-9);
    EXPECT_EIGEN_NEAR(from_local(s, local, frame), poses, 1e-9);
    // Unwrapped: 40 frames of 0.12 rad is more than pi, and the heading never jumps.
    for (Eigen::Index f = 1; f < local.rows(); ++f) EXPECT_NEAR(local(f, t.heading) - local(f - 1, t.heading), 0.12, 1e-9);
  }
}

TEST(LocalMotion, FeaturesDoNotDependOnWhereOrWhichWayTheMotionHappens) {
  const Skeleton s = walker_skeleton();
  std::mt19937 rng(2);
  const PoseSequence a = turning_walk(s, -0.05, rng);
  const PoseSequence b = moved(s, a, 1.9, Eigen::Vector3d(-300, 0, 1200));
  const auto t = trajectory_dims(s);
  // Different references too: features of a frame must not depend on the reference.
  const PoseSequence la = to_local(s, a, a.rows() - 1), lb = to_local(s, b, 5);
  for (Eigen::Index f = 1; f < a.rows(); ++f) {
    const Eigen::VectorXd va = local_velocity(t, la.row(f - 1).transpose(), la.row(f).transpose());
    const Eigen::VectorXd vb = local_velocity(t, lb.row(f - 1).transpose(), lb.row(f).transpose());
    EXPECT_EIGEN_NEAR(va, vb, 1e-9);
    for (int k = 0; k < la.cols(); ++k) {
      if (k != t.forward && k != t.side && k != t.heading) {
        EXPECT_NEAR(la(f, k), lb(f, k), 1e-9) << "dim " << k;
      }
    }
  }
}

TEST(LocalMotion, LocalVelocityIsTheStepInThePreviousFramesHeadingFrame) {
  const Skeleton s = walker_skeleton();
  std::mt19937 rng(3);
  const PoseSequence poses = turning_walk(s, 0.1, rng);
  const auto t = trajectory_dims(s);
  const PoseSequence local = to_local(s, poses, 0);
  for (Eigen::Index f = 1; f < poses.rows(); ++f) {
    // The same step computed by canonicalising both frames to the previous one.
    const CanonicalFrame prev = canonical_frame(s, poses.row(f - 1).transpose());
    const PoseSequence c = canonicalise(s, poses.middleRows(f - 1, 2), prev);
    const Eigen::VectorXd v = local_velocity(t, local.row(f - 1).transpose(), local.row(f).transpose());
    EXPECT_NEAR(v[t.forward], c(1, t.forward) - c(0, t.forward), 1e-9);
    EXPECT_NEAR(v[t.side], c(1, t.side) - c(0, t.side), 1e-9);
    // The walk steps 4 units along its own forward axis after turning.
    EXPECT_NEAR(std::hypot(v[t.forward], v[t.side]), 4.0, 1e-9);
    EXPECT_NEAR(v[t.heading], 0.1, 1e-9);
  }
}

TEST(LocalMotion, RejectsAReferenceOutsideTheSequence) {
  const Skeleton s = walker_skeleton();
  std::mt19937 rng(4);
  const PoseSequence poses = turning_walk(s, 0.0, rng);
  EXPECT_THROW(to_local(s, poses, poses.rows()), std::invalid_argument);
  EXPECT_THROW(from_local(s, poses, CanonicalFrame{}), std::invalid_argument);  // pose_dim wide, not local_dim
}

}  // namespace
}  // namespace stylecast::kinematics

namespace stylecast::kinematics {
namespace {

TEST(RotationReferences, KeepAJointTurningThroughPiFreeOfExpMapJumps) {
  // A joint held at nearly pi about one axis and swinging about another: its exp map jumps
  // (the axis flips) as the angle crosses pi; relative to its mean rotation it does not.
  const Skeleton s = walker_skeleton();
  PoseSequence poses = PoseSequence::Zero(50, pose_dim(s.joint_count()));
  const Eigen::Matrix3d base = Eigen::AngleAxisd(M_PI - 0.02, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int f = 0; f < 50; ++f) {
    const Eigen::Matrix3d R = base * Eigen::AngleAxisd(0.3 * std::sin(f / 5.0), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                              Eigen::AngleAxisd(0.2 * std::cos(f / 7.0), Eigen::Vector3d::UnitX()).toRotationMatrix();
    poses.row(f).segment<3>(rotation_index(3)) = matrix_to_expmap(R).transpose();
  }
  auto largest_step = [](const PoseSequence& p) {
    double worst = 0;
    for (Eigen::Index f = 1; f < p.rows(); ++f)
      worst = std::max(worst, (p.row(f).segment<3>(rotation_index(3)) - p.row(f - 1).segment<3>(rotation_index(3))).norm());
    return worst;
  };
  EXPECT_GT(largest_step(poses), 3.0);  // the jump this is about
  const auto refs = mean_joint_rotations({poses}, s.joint_count());
  PoseSequence relative = poses;
  relative_to_references(relative, refs, false);
  EXPECT_LT(largest_step(relative), 0.1);
  relative_to_references(relative, refs, true);
  for (Eigen::Index f = 0; f < poses.rows(); ++f)  // the same rotations back (exp maps may differ by 2 pi)
    EXPECT_TRUE(expmap_to_matrix(relative.row(f).segment<3>(rotation_index(3)).transpose())
                    .isApprox(expmap_to_matrix(poses.row(f).segment<3>(rotation_index(3)).transpose()), 1e-9));
}

}  // namespace
}  // namespace stylecast::kinematics
