#pragma once
// Retargeting: poses of one skeleton (a rig's: OptiTrack, Mixamo/CMU, Blender, H3.6M names,
// any unit, Y or Z up, T- or A-pose at rest) carried onto another (the model's), and back.
//
// Joints are matched by what their names mean: match_joints reduces each name to a side (left,
// right, centre) and a body part through the common conventions' words and synonyms, after
// dropping namespaces ("mixamorig:", "Armature|") and separators, so "mixamorig:LeftUpLeg",
// "thigh.L", "LThigh", "UpperLeg_L" and "L_Hip"... are all the left thigh. A map given by the
// user (from a --joint-map file) overrides or completes it.
//
// Poses are carried through world orientations: each mapped target joint takes the source
// joint's world orientation (turned from the source's up axis to the target's), composed with
// the rotation that best turns the target's rest subtree onto the source's (the vectors to the
// mapped joints below it, Kabsch; one vector: the shortest rotation onto it), so a T-pose rig
// drives an A-pose model and a rig that faces another way at rest is turned to face alike. Unmapped target joints keep a fill
// rotation (the model's mean, or rest). The translation joint's path is scaled by the ratio of
// the two skeletons' leg lengths (rest height of the translation joint above the lowest joint
// below it, units included), so the feet keep their steps.
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::kinematics {

/// What a joint name means: a side and a body part ("hips", "spine", "chest", "neck", "head",
/// "shoulder", "upper_arm", "forearm", "hand", "thigh", "shin", "foot", "toe"), or an empty
/// part when the name is none of those.
struct JointMeaning {
  enum class Side { kCentre, kLeft, kRight };
  Side side = Side::kCentre;
  std::string part;
};
JointMeaning joint_meaning(std::string_view name);

/// For each target joint, its source joint (-1: none).
struct JointMap {
  std::vector<int> source_of;
  /// "Hips <- mixamorig:Hips" per mapped joint, then what stayed unmapped, for logs and status.
  std::string describe(const Skeleton& source, const Skeleton& target) const;
  /// Target joints without a source.
  std::vector<std::string> unmapped(const Skeleton& target) const;
};

/// Matches by name: the same name (ignoring case) first, then the same meaning; `overrides`
/// (target joint name -> source joint name, "" for none) first of all.
/// @throws InputError (source "joint map") for an override naming a joint that does not exist.
JointMap match_joints(const Skeleton& source, const Skeleton& target,
                      const std::map<std::string, std::string>& overrides = {});

class Retargeter {
 public:
  /// @param fill  local rotations (exponential maps, 3 J values of the target) of the target's
  ///              unmapped joints; empty: rest (identity).
  /// @throws InputError (source "joint map") when the target's translation joint, or a joint
  ///         between it and a mapped joint, has no source: the body cannot be placed. The
  ///         message names the missing joints.
  Retargeter(const Skeleton& source, const Skeleton& target, JointMap map, Eigen::VectorXd fill = {});

  /// A source pose (pose_dim(source joints)) as a target pose (pose_dim(target joints)).
  Eigen::VectorXd apply_pose(const Eigen::Ref<const Eigen::VectorXd>& source_pose) const;
  PoseSequence apply_poses(const PoseSequence& source_poses) const;

  const JointMap& map() const { return map_; }
  /// The map from the target back to the source (the inverse, for predictions going back).
  JointMap inverse_map() const;
  /// Source lengths -> target lengths for the root path.
  double path_scale() const { return path_scale_; }

 private:
  Skeleton source_, target_;
  JointMap map_;
  Eigen::VectorXd fill_;
  Eigen::Matrix3d up_;                   // source world -> target world
  std::vector<Eigen::Matrix3d> rest_;    // per target joint: its rest-bone alignment
  double path_scale_ = 1.0;
};

/// Between two poses: the root position linearly, every joint rotation by slerp (the short
/// way). t in [0, 1].
Eigen::VectorXd interpolate_pose(const Eigen::VectorXd& from, const Eigen::VectorXd& to, double t);

/// n poses sampled from `poses` (frame i at i * frame_time_s) at the times first_s + k * step_s,
/// each interpolated between the two frames around it (interpolate_pose); a time outside the
/// span takes the nearest end frame. @throws std::invalid_argument for a frame time or step
/// that is not positive, or no frames to sample from.
PoseSequence sample_poses(const PoseSequence& poses, double frame_time_s, double first_s, double step_s, Eigen::Index n);

/// Poses at one frame time resampled to another (any ratio, up or down): frame k of the result
/// is at k * to_frame_time_s (sample_poses). The last frame is the last one inside the
/// source's span. @throws std::invalid_argument for a frame time that is not positive.
PoseSequence resample(const PoseSequence& poses, double from_frame_time_s, double to_frame_time_s);

/// Frame times within 0.1 % of each other: the same rate, nothing to resample.
bool same_frame_rate(double a_s, double b_s);

/// "60 fps resampled to the model's 30 fps": what the node, predict and eval bvh say.
std::string resampling_note(double from_frame_time_s, double model_frame_time_s);

/// A prediction made at a model's frame time, carried to a stream at another: `predicted` holds
/// the model's frames 1, 2, ... after `newest` (its newest observed frame, model_frame_time_s
/// apart), and the stream's newest frame is `offset_s` after `newest`. Returns the stream's next
/// frames (frame_time_s apart, from offset_s + frame_time_s on) that the predicted span covers,
/// at most max_frames of them (-1: all). @throws std::invalid_argument as sample_poses.
PoseSequence continue_at_rate(const Eigen::VectorXd& newest, const PoseSequence& predicted, double model_frame_time_s,
                              double offset_s, double frame_time_s, Eigen::Index max_frames = -1);

/// The same joints, parents and bones, unit and up axis: no retargeting needed. The translation
/// joint's offset (where a take starts, different in every BVH file) is left out.
bool same_body(const Skeleton& a, const Skeleton& b);

/// The rotation that takes a skeleton's world frame with `from_up` up to one with `to_up` up
/// (1: Y, 2: Z): identity, or +-90 degrees about X.
Eigen::Matrix3d up_axis_change(int from_up, int to_up);

}  // namespace stylecast::kinematics
