#pragma once
// Internal to the BVH code: where each joint's position and rotation values sit among the
// channels of a frame, resolved once so per-frame work is plain indexing.
#include <array>
#include <optional>
#include <vector>

#include "stylecast/bvh/bvh.hpp"

namespace stylecast::bvh::detail {

inline bool is_rotation(Channel c) { return c >= Channel::kXrotation; }
/// 0 = X, 1 = Y, 2 = Z.
inline int channel_axis(Channel c) { return static_cast<int>(c) % 3; }

/// The Euler order of a joint's rotation channels: the listed axes in file order, then any
/// missing ones (their angle is always zero) in X, Y, Z order. No rotation channels: nullopt.
std::optional<kinematics::EulerOrder> rotation_order_of(const ChannelList& channels);

struct JointChannelMap {
  std::array<int, 3> position_column{-1, -1, -1};  // per axis X, Y, Z; -1: keep the OFFSET's
  std::array<int, 3> rotation_column{-1, -1, -1};  // per slot of `order`; -1: angle zero
  kinematics::EulerOrder order = kinematics::EulerOrder::kZXY;
  bool has_rotation = false;
  bool has_position = false;
};

/// One map per joint; columns are absolute (include the joint's first channel).
std::vector<JointChannelMap> map_channels(const std::vector<ChannelList>& joint_channels);

/// The rule of bvh.hpp: the shallowest joint whose position channels differ from its OFFSET
/// in some frame (ties: lowest index); the root when none does. Uses motion.skeleton's
/// parents and offsets, not its translation_joint.
int detect_translation_joint(const Motion& motion);

}  // namespace stylecast::bvh::detail
