#pragma once
// Shared between the transport's source files; not installed.
#include <optional>

#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/transport/codec.hpp"

namespace stylecast::transport::internal {

/// The kinematic skeleton a message describes, without any checks: for the hash, or after
/// check_skeleton_body.
kinematics::Skeleton skeleton_from_msg_unchecked(const msgs::Skeleton& msg);

/// The content checks of validate() without the header, for converters, whose input is
/// often built in code and not stamped yet.
std::optional<DecodeFailure> check_pose_frame_body(const msgs::PoseFrame& msg);
std::optional<DecodeFailure> check_skeleton_body(const msgs::Skeleton& msg);
/// frames and joint_positions of a window (not header, model_id, style).
std::optional<DecodeFailure> check_window_poses(const msgs::PredictedWindow& msg);

}  // namespace stylecast::transport::internal
