#pragma once
// A kinematic tree, independent of any file format.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::kinematics {

/// Joints in topological order (parents[j] < j, the root is joint 0 with parent -1).
/// offsets[j] is the rest position of joint j in its parent's frame, in `length_unit`.
struct Skeleton {
  std::vector<std::string> joint_names;
  std::vector<int> parents;
  std::vector<Eigen::Vector3d> offsets;
  /// End Site offsets (BVH leaves), in the joint's own frame; kept so files round-trip.
  std::vector<std::optional<Eigen::Vector3d>> end_sites;
  /// Euler order each joint's rotation is written in when exported to BVH.
  std::vector<EulerOrder> rotation_orders;
  /// The joint whose local position carries the subject's translation (PoseVector t).
  /// Usually the root; for Bandai-Namco files it is Hips (joint_Root is a fixed origin).
  int translation_joint = 0;
  /// Vertical axis of the world frame: 1 = Y-up (BVH, Bandai-Namco), 2 = Z-up.
  int up_axis = 1;
  std::string length_unit = "cm";

  int joint_count() const { return static_cast<int>(joint_names.size()); }
  /// Index of a joint by name, or -1.
  int find(const std::string& name) const;
  /// Throws std::invalid_argument when the arrays disagree in size or the order is not
  /// topological: a broken skeleton is a bug in whoever built it.
  void validate() const;
  /// A stable 64-bit hash of names, parents and offsets (rounded to 1e-4), used as the
  /// skeleton id that pose messages refer to.
  std::uint64_t stable_id() const;
  /// The joints that move with the body, in order: the translation joint and everything below
  /// it (not a fixed origin above it such as Bandai-Namco's joint_Root). What is scored.
  std::vector<int> moving_joints() const;
};

/// Millimetres per length unit (Skeleton::length_unit): "mm" 1, "cm" 10, "m" 1000, "in" 25.4.
/// @throws std::invalid_argument for anything else.
double millimetres_per_unit(std::string_view length_unit);

}  // namespace stylecast::kinematics
