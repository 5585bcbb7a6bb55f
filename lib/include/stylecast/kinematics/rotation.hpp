#pragma once
// Rotation conversions. All angles in radians; all matrices are proper rotations
// R such that v_parent = R * v_child (column vectors).
//
// Euler convention (the BVH one): an order names the axes in the order the channels are
// listed, and the rotation is the product of the elementary rotations in that order,
// e.g. ZXY -> R = Rz(a[0]) * Rx(a[1]) * Ry(a[2]) (intrinsic rotations).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <string_view>

namespace stylecast::kinematics {

enum class EulerOrder { kXYZ, kXZY, kYXZ, kYZX, kZXY, kZYX };

inline constexpr EulerOrder kAllEulerOrders[] = {EulerOrder::kXYZ, EulerOrder::kXZY, EulerOrder::kYXZ,
                                                  EulerOrder::kYZX, EulerOrder::kZXY, EulerOrder::kZYX};

/// "XYZ", "ZXY", ...
std::string to_string(EulerOrder order);
/// Parses "XYZ" etc. (case-insensitive); nullopt for anything else.
std::optional<EulerOrder> parse_euler_order(std::string_view text);
/// Axis index (0 = X, 1 = Y, 2 = Z) of the i-th rotation of the order.
int euler_axis(EulerOrder order, int i);

/// angles_rad[i] is the angle about the i-th axis of the order.
Eigen::Matrix3d euler_to_matrix(const Eigen::Vector3d& angles_rad, EulerOrder order);
/// Inverse of euler_to_matrix; the middle angle is in [-pi/2, pi/2] and at gimbal lock
/// (middle angle +-pi/2) the third angle is set to 0.
Eigen::Vector3d matrix_to_euler(const Eigen::Matrix3d& R, EulerOrder order);

/// Exponential map (axis * angle, angle in [0, pi]) <-> matrix, robust near 0 and near pi.
Eigen::Matrix3d expmap_to_matrix(const Eigen::Vector3d& expmap);
Eigen::Vector3d matrix_to_expmap(const Eigen::Matrix3d& R);

Eigen::Quaterniond expmap_to_quaternion(const Eigen::Vector3d& expmap);
Eigen::Vector3d quaternion_to_expmap(const Eigen::Quaterniond& q);
/// Normalised; w >= 0.
Eigen::Quaterniond matrix_to_quaternion(const Eigen::Matrix3d& R);
Eigen::Matrix3d quaternion_to_matrix(const Eigen::Quaterniond& q);

/// The rotmat2euler of Martinez et al. 2017, used by the H3.6M Euler-angle benchmark
/// (PROTOCOLS.md §1). Returns (E1, E2, E3) exactly as that code does, including its
/// R(0,2) = +-1 special case. Not an inverse of euler_to_matrix: use only for the metric.
Eigen::Vector3d rotmat2euler_martinez(const Eigen::Matrix3d& R);

}  // namespace stylecast::kinematics
