#pragma once
// Conversions between messages and the canonical pose layout
// (stylecast/kinematics/pose_vector.hpp): pose = [t | r_0 .. r_{J-1}], exponential maps in
// memory, unit quaternions (w, x, y, z) on the wire.
//
// *_to_msg take our own data: a wrong size or a NaN is a bug of the caller and throws
// std::invalid_argument. *_from_msg take what came off the wire (or anywhere): they never
// throw on content and report problems as a DecodeFailure, including a message that does
// not belong to the expected skeleton (kInconsistent) or joint count (kSizeMismatch).
// Headers are left to the caller (Publisher::stamp, subject_id, capture_time).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "stylecast/common/result.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/transport/codec.hpp"

namespace stylecast::transport {

/// What pose data of one stream must agree with: its skeleton's id and joint count.
struct PoseLayout {
  std::uint64_t skeleton_id = 0;
  int joint_count = 0;
  std::string length_unit = "cm";  ///< the skeleton's (positions in windows are converted back to it)
  int up_axis = 1;

  /// Computes the id (Skeleton::stable_id, a hash over all joints): do it once per stream.
  static PoseLayout of(const kinematics::Skeleton& skeleton);
};

/// Skeleton -> message, stable_id included. Length units "m", "cm", "mm", "in".
/// Throws std::invalid_argument for an invalid skeleton (Skeleton::validate), an unknown
/// length unit or frame_time_s <= 0.
msgs::Skeleton skeleton_to_msg(const kinematics::Skeleton& skeleton, double frame_time_s);

/// Message -> skeleton, after validate(msg) (so the stable_id matches the content).
/// The frame time is msg.frame_time_s().
Result<kinematics::Skeleton, DecodeFailure> skeleton_from_msg(const msgs::Skeleton& msg);

/// One pose (3 + 3 J values) -> PoseFrame body (skeleton_id, frame_index, joint_count,
/// root_position, rotations_wxyz). @pre pose.size() == pose_dim(layout.joint_count)
msgs::PoseFrame pose_to_msg(const PoseLayout& layout, const Eigen::Ref<const Eigen::VectorXd>& pose,
                            std::uint64_t frame_index);

/// PoseFrame -> one pose (3 + 3 J). Fails when the frame is invalid or not of `layout`.
Result<Eigen::VectorXd, DecodeFailure> pose_from_msg(const PoseLayout& layout, const msgs::PoseFrame& msg);

/// Poses (frames x (3 + 3 J)) -> PoseClip. @pre poses.cols() == pose_dim(layout.joint_count),
/// poses.rows() >= 1, frame_time_s > 0.
msgs::PoseClip clip_to_msg(const PoseLayout& layout, const kinematics::PoseSequence& poses, double frame_time_s);

/// PoseClip -> poses (frame_count x (3 + 3 J)); the frame time is msg.frame_time_s().
Result<kinematics::PoseSequence, DecodeFailure> clip_from_msg(const PoseLayout& layout, const msgs::PoseClip& msg);

/// Predicted poses -> PredictedWindow body: first_frame_index, frames (the clip),
/// joint_positions (forward kinematics of each frame) and root_trajectory, in `positions`
/// (std::invalid_argument for an unknown unit or axis). The caller sets header,
/// first_frame_time, model_id, style and compute_latency.
/// @pre as clip_to_msg, with the layout of `skeleton`.
/// Where a window's joint_positions and root_trajectory are expressed (PredictedWindow
/// position_unit, position_up_axis): empty and 0 are the skeleton's own.
struct PositionFrame {
  std::string unit;  ///< "mm", "cm", "m", "in"
  int up_axis = 0;   ///< 1: Y, 2: Z
};

/// `spread` (frames x joints, the skeleton's length unit; empty: none) becomes joint_spread.
/// `skeleton_id`: the skeleton's stable_id when the caller keeps it (a node writes hundreds of
/// windows a tick for a few skeletons); 0: hashed here.
msgs::PredictedWindow window_to_msg(const kinematics::Skeleton& skeleton, const kinematics::PoseSequence& predicted,
                                    std::uint64_t first_frame_index, double frame_time_s, const PositionFrame& positions = {},
                                    const Eigen::MatrixXd& spread = Eigen::MatrixXd(), std::uint64_t skeleton_id = 0);

/// A PredictedWindow's frames in the canonical layout.
struct WindowPoses {
  kinematics::PoseSequence poses;                        ///< m x (3 + 3 J)
  std::vector<kinematics::JointPositions> joint_positions;  ///< m of J x 3, the skeleton's units and axes
  Eigen::MatrixXd joint_spread;  ///< m x J, the skeleton's units; empty when the window has none
};

/// PredictedWindow -> poses and joint positions. Fails when invalid or not of `layout`.
Result<WindowPoses, DecodeFailure> window_from_msg(const PoseLayout& layout, const msgs::PredictedWindow& msg);

}  // namespace stylecast::transport
