#pragma once
// Poses from ROS tf (stylecast-ros1 --tf-in): a tracked body published as tf frames (OptiTrack,
// Vicon or a body tracker's ROS driver: one frame per joint, each a child of its parent joint's
// frame, the body's root frame a child of the world) read back as a stylecast skeleton and pose
// stream for the node, which retargets it onto its model like any other rig.
//
// The skeleton: the root frame and every frame whose parent chain reaches it, as seen by the end
// of the first tf message that carried the root (breadth-first, so parents come first); each
// joint's offset is its transform's translation in that message (bones are rigid), its name the
// frame id without --tf-prefix. Metres and Z up (ROS's REP 103). A pose: the root's translation
// and, per joint, its transform's rotation as an exponential map: exactly the BVH forward
// kinematics of tf (a child's origin is its parent's plus the parent's world rotation applied to
// the translation; its orientation the parent's times its rotation). Frames that appear later
// are not part of the body; a joint whose transform has not come again keeps its last rotation.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::ros1 {

/// One tf transform: parent (header.frame_id) -> child (child_frame_id).
struct TfTransform {
  std::string parent, child;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
  double stamp_s = 0;  ///< header.stamp
};

class TfBody {
 public:
  /// `root`: the body's root frame id; `prefix`: taken off the frame ids for the joint names.
  TfBody(std::string root, std::string prefix);

  /// The transforms of one tf message. True when the root's was among them: a pose is due
  /// (the first such message also fixes the skeleton). Non-finite transforms are ignored.
  bool add(const std::vector<TfTransform>& message);

  /// Fixed by the first message with the root; nullopt before.
  const std::optional<kinematics::Skeleton>& skeleton() const { return skeleton_; }
  /// The newest pose on skeleton(). @pre skeleton()
  Eigen::VectorXd pose() const;
  /// The stamp of the root's newest transform (s).
  double stamp_s() const { return root_stamp_s_; }
  /// Frame ids of the skeleton's joints (with the prefix).
  const std::vector<std::string>& frame_ids() const { return frame_ids_; }

 private:
  void fix_skeleton();

  std::string root_, prefix_;
  std::map<std::string, TfTransform> latest_;  ///< by child frame id
  std::optional<kinematics::Skeleton> skeleton_;
  std::vector<std::string> frame_ids_;
  double root_stamp_s_ = 0;
};

}  // namespace stylecast::ros1
