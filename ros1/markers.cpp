#include "markers.hpp"

#include <cctype>

#include "stylecast/live/subject_streams.hpp"

namespace stylecast::ros1 {
namespace {

std_msgs::ColorRGBA colour(double r, double g, double b, double a) {
  std_msgs::ColorRGBA c;
  c.r = static_cast<float>(r);
  c.g = static_cast<float>(g);
  c.b = static_cast<float>(b);
  c.a = static_cast<float>(a);
  return c;
}

geometry_msgs::Point point(const kinematics::JointPositions& mm, int joint, int up_axis) {
  const Eigen::Vector3d m = live::to_z_up_metres(mm.row(joint).transpose(), up_axis);
  geometry_msgs::Point p;
  p.x = m.x();
  p.y = m.y();
  p.z = m.z();
  return p;
}

}  // namespace

visualization_msgs::MarkerArray skeleton_markers(const kinematics::Skeleton& skeleton,
                                                 const std::vector<kinematics::JointPositions>& frames_mm,
                                                 const ros::Time& stamp, bool observed, const MarkerOptions& options) {
  visualization_msgs::MarkerArray array;
  const int m = static_cast<int>(frames_mm.size());
  for (int k = 0; k < m; ++k) {
    const double alpha = observed || m == 1 ? 1.0 : 1.0 - 0.7 * k / (m - 1);
    const std_msgs::ColorRGBA c = observed ? colour(0.30, 0.55, 0.85, alpha) : colour(0.95, 0.45, 0.15, alpha);
    visualization_msgs::Marker base;
    base.header.frame_id = options.frame_id;
    base.header.stamp = stamp;
    base.id = k;
    base.action = visualization_msgs::Marker::ADD;
    base.pose.orientation.w = 1.0;
    base.color = c;
    base.lifetime = ros::Duration(options.lifetime_s);

    visualization_msgs::Marker joints = base;
    joints.ns = "joints";
    joints.type = visualization_msgs::Marker::SPHERE_LIST;
    joints.scale.x = joints.scale.y = joints.scale.z = options.joint_diameter;
    for (int j = 0; j < skeleton.joint_count(); ++j) joints.points.push_back(point(frames_mm[k], j, skeleton.up_axis));

    visualization_msgs::Marker bones = base;
    bones.ns = "bones";
    bones.type = visualization_msgs::Marker::LINE_LIST;
    bones.scale.x = options.bone_width;
    for (int j = 0; j < skeleton.joint_count(); ++j) {
      const int p = skeleton.parents[j];
      if (p < 0 || j == skeleton.translation_joint) continue;
      bones.points.push_back(point(frames_mm[k], p, skeleton.up_axis));
      bones.points.push_back(point(frames_mm[k], j, skeleton.up_axis));
    }
    array.markers.push_back(std::move(joints));
    array.markers.push_back(std::move(bones));
  }
  return array;
}

std::string ros_name(const std::string& subject) {
  std::string name;
  for (char c : subject) name += std::isalnum(static_cast<unsigned char>(c)) || c == '_' ? c : '_';
  if (name.empty() || !std::isalpha(static_cast<unsigned char>(name[0]))) name = "s_" + name;
  return name;
}

}  // namespace stylecast::ros1
