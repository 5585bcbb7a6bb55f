// A tracked body in tf as a stylecast skeleton and poses (ros1/tf_body.hpp).
#include "tf_body.hpp"

#include <deque>

#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::ros1 {

TfBody::TfBody(std::string root, std::string prefix) : root_(std::move(root)), prefix_(std::move(prefix)) {}

bool TfBody::add(const std::vector<TfTransform>& message) {
  bool root_seen = false;
  for (const TfTransform& t : message) {
    if (!t.translation.allFinite() || !t.rotation.coeffs().allFinite() || t.rotation.norm() < 1e-9) continue;
    TfTransform& kept = latest_[t.child];
    kept = t;
    kept.rotation.normalize();
    if (t.child == root_) {
      root_seen = true;
      root_stamp_s_ = t.stamp_s;
    }
  }
  if (root_seen && !skeleton_) fix_skeleton();
  return root_seen;
}

void TfBody::fix_skeleton() {
  std::map<std::string, std::vector<std::string>> children;  // sorted: a stable joint order
  for (const auto& [child, t] : latest_) children[t.parent].push_back(child);
  kinematics::Skeleton s;
  std::deque<std::pair<std::string, int>> queue{{root_, -1}};
  while (!queue.empty()) {
    auto [frame, parent] = queue.front();
    queue.pop_front();
    const int index = static_cast<int>(s.joint_names.size());
    const std::string name = frame.rfind(prefix_, 0) == 0 && frame.size() > prefix_.size() ? frame.substr(prefix_.size()) : frame;
    s.joint_names.push_back(name);
    s.parents.push_back(parent);
    s.offsets.push_back(parent < 0 ? Eigen::Vector3d::Zero() : latest_.at(frame).translation);
    s.end_sites.push_back(std::nullopt);
    s.rotation_orders.push_back(kinematics::EulerOrder::kZXY);
    frame_ids_.push_back(frame);
    for (const std::string& c : children[frame]) queue.emplace_back(c, index);
  }
  s.translation_joint = 0;
  s.length_unit = "m";
  s.up_axis = 2;
  skeleton_ = std::move(s);
}

Eigen::VectorXd TfBody::pose() const {
  const kinematics::Skeleton& s = *skeleton_;
  Eigen::VectorXd pose = Eigen::VectorXd::Zero(kinematics::pose_dim(s.joint_count()));
  for (int j = 0; j < s.joint_count(); ++j) {
    const TfTransform& t = latest_.at(frame_ids_[j]);
    if (j == 0) pose.segment<3>(kinematics::translation_index()) = t.translation;
    pose.segment<3>(kinematics::rotation_index(j)) = kinematics::quaternion_to_expmap(t.rotation);
  }
  return pose;
}

}  // namespace stylecast::ros1
