// Property tests for every rotation conversion pair, stamped out for every Euler order,
// over random rotations and the near-singular cases (angle ~0, ~pi, gimbal lock).
#include "stylecast/kinematics/rotation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "test_support.hpp"

namespace stylecast::kinematics {
namespace {

std::vector<Eigen::Matrix3d> sample_rotations() {
  std::vector<Eigen::Matrix3d> out;
  std::mt19937 rng(42);
  std::normal_distribution<double> normal;
  for (int i = 0; i < 500; ++i) {
    Eigen::Quaterniond q(normal(rng), normal(rng), normal(rng), normal(rng));
    out.push_back(q.normalized().toRotationMatrix());
  }
  // Near-singular cases of the exponential map: angle ~0 and ~pi, about random axes.
  for (double angle : {0.0, 1e-12, 1e-9, 1e-6, 1e-3, M_PI - 1e-3, M_PI - 1e-6, M_PI - 1e-9, M_PI}) {
    for (int k = 0; k < 5; ++k) {
      Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
      out.push_back(Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix());
    }
  }
  return out;
}

void expect_same_rotation(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b, double tol) {
  EXPECT_EIGEN_NEAR(a, b, tol);
}

TEST(ExpMap, MatrixRoundTripIsIdentityForEveryRotation) {
  for (const auto& R : sample_rotations()) {
    const Eigen::Vector3d e = matrix_to_expmap(R);
    EXPECT_LE(e.norm(), M_PI + 1e-12);
    expect_same_rotation(expmap_to_matrix(e), R, 1e-9);
  }
}

TEST(ExpMap, QuaternionRoundTrip) {
  for (const auto& R : sample_rotations()) {
    const Eigen::Quaterniond q = matrix_to_quaternion(R);
    EXPECT_GE(q.w(), 0.0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    expect_same_rotation(quaternion_to_matrix(q), R, 1e-9);
    const Eigen::Vector3d e = quaternion_to_expmap(q);
    expect_same_rotation(quaternion_to_matrix(expmap_to_quaternion(e)), R, 1e-9);
    expect_same_rotation(expmap_to_matrix(e), R, 1e-9);
  }
}

TEST(ExpMap, SmallAnglesAreLinear) {
  const Eigen::Vector3d e(1e-10, -2e-10, 3e-10);
  EXPECT_EIGEN_NEAR(matrix_to_expmap(expmap_to_matrix(e)), e, 1e-16);
  EXPECT_EIGEN_NEAR(quaternion_to_expmap(expmap_to_quaternion(e)), e, 1e-16);
}

TEST(ExpMap, MatchesRodriguesAtModerateAngles) {
  const Eigen::Vector3d e(0.3, -1.1, 0.7);
  const Eigen::Matrix3d expected = Eigen::AngleAxisd(e.norm(), e.normalized()).toRotationMatrix();
  EXPECT_EIGEN_NEAR(expmap_to_matrix(e), expected, 1e-12);
  EXPECT_EIGEN_NEAR(matrix_to_expmap(expected), e, 1e-12);
}

class EulerOrderTest : public ::testing::TestWithParam<EulerOrder> {};

TEST_P(EulerOrderTest, MatrixRoundTripForRandomRotations) {
  const EulerOrder order = GetParam();
  for (const auto& R : sample_rotations()) {
    const Eigen::Vector3d angles = matrix_to_euler(R, order);
    EXPECT_LE(std::abs(angles[1]), M_PI / 2 + 1e-12);
    expect_same_rotation(euler_to_matrix(angles, order), R, 1e-9);
  }
}

TEST_P(EulerOrderTest, AnglesRoundTripInsideTheCanonicalRange) {
  const EulerOrder order = GetParam();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> outer(-M_PI + 1e-6, M_PI - 1e-6), middle(-M_PI / 2 + 1e-3, M_PI / 2 - 1e-3);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d angles(outer(rng), middle(rng), outer(rng));
    EXPECT_EIGEN_NEAR(matrix_to_euler(euler_to_matrix(angles, order), order), angles, 1e-9);
  }
}

TEST_P(EulerOrderTest, GimbalLockKeepsTheRotation) {
  const EulerOrder order = GetParam();
  for (double middle : {M_PI / 2, -M_PI / 2, M_PI / 2 - 1e-9, -M_PI / 2 + 1e-9, M_PI / 2 - 1e-6}) {
    for (double a : {-2.0, 0.3, 1.7}) {
      const Eigen::Matrix3d R = euler_to_matrix(Eigen::Vector3d(a, middle, 0.4), order);
      expect_same_rotation(euler_to_matrix(matrix_to_euler(R, order), order), R, 1e-7);
    }
  }
}

TEST_P(EulerOrderTest, OrderNamesTheAxesInMultiplicationOrder) {
  const EulerOrder order = GetParam();
  const Eigen::Vector3d angles(0.1, 0.2, 0.3);
  Eigen::Matrix3d expected = Eigen::Matrix3d::Identity();
  for (int i = 0; i < 3; ++i)
    expected = expected * Eigen::AngleAxisd(angles[i], Eigen::Vector3d::Unit(euler_axis(order, i))).toRotationMatrix();
  EXPECT_EIGEN_NEAR(euler_to_matrix(angles, order), expected, 1e-15);
  EXPECT_EQ(parse_euler_order(to_string(order)), order);
}

INSTANTIATE_TEST_SUITE_P(AllOrders, EulerOrderTest, ::testing::ValuesIn(kAllEulerOrders),
                         [](const auto& info) { return to_string(info.param); });

TEST(EulerOrder, RejectsUnknownNames) {
  EXPECT_FALSE(parse_euler_order("XXY"));
  EXPECT_FALSE(parse_euler_order("XY"));
  EXPECT_EQ(parse_euler_order("zxy"), EulerOrder::kZXY);
}

TEST(Rotmat2EulerMartinez, InvertsTransposedXyzConvention) {
  // The benchmark's formula returns (E1, E2, E3) with R = Rx(-E1) Ry(-E2) Rz(-E3).
  for (const auto& R : sample_rotations()) {
    const Eigen::Vector3d e = rotmat2euler_martinez(R);
    expect_same_rotation(euler_to_matrix(-e, EulerOrder::kXYZ), R, 1e-7);
  }
}

TEST(Rotmat2EulerMartinez, SpecialCaseAtExactlyPlusMinusOne) {
  Eigen::Matrix3d R = euler_to_matrix(Eigen::Vector3d(0.5, -M_PI / 2, 0.0), EulerOrder::kXYZ);
  R(0, 2) = -1.0;  // force the exact branch
  const Eigen::Vector3d e = rotmat2euler_martinez(R);
  EXPECT_DOUBLE_EQ(e[1], M_PI / 2);
  EXPECT_TRUE(e.allFinite());
}

}  // namespace
}  // namespace stylecast::kinematics
