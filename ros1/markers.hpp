#pragma once
// What stylecast-ros1 publishes, as ROS 1 messages: a subject's observed pose and predicted
// window as visualization_msgs/MarkerArray (ghost skeletons RViz draws). Metres, Z up (ROS's
// REP 103), from the positions live::SubjectStreams computed; stamped with the capture time of
// the (last observed) frame. Kept apart from the sockets so the conversion is tested alone.
//
// A window of m frames is 2 m markers: namespace "joints", id k: a SPHERE_LIST of frame k's
// joint positions (in the skeleton's joint order); namespace "bones", id k: a LINE_LIST of its
// bones (joint to parent, not the translation joint's link to a fixed origin). Colour orange,
// fading with the horizon. An observed pose is the same with one frame (id 0), blue.
#include <string>
#include <vector>

#include <ros/time.h>
#include <visualization_msgs/MarkerArray.h>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::ros1 {

struct MarkerOptions {
  std::string frame_id = "stylecast";
  double joint_diameter = 0.05;  ///< m
  double bone_width = 0.02;      ///< m
  double lifetime_s = 1.0;       ///< RViz removes markers not renewed for this long
};

/// Frames of joint positions in mm (the skeleton's world frame) -> markers.
/// `observed`: the colours of an observed pose rather than a prediction.
visualization_msgs::MarkerArray skeleton_markers(const kinematics::Skeleton& skeleton,
                                                 const std::vector<kinematics::JointPositions>& frames_mm,
                                                 const ros::Time& stamp, bool observed, const MarkerOptions& options);

/// A ROS graph name for a subject: its characters other than [A-Za-z0-9_] become '_', and a
/// name that does not start with a letter gets "s_" in front ("walker-2" -> "walker_2",
/// "7" -> "s_7").
std::string ros_name(const std::string& subject);

}  // namespace stylecast::ros1
