#include "stylecast/transport/convert.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "internal.hpp"
#include "stylecast/kinematics/retarget.hpp"
#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::transport {
namespace {

msgs::RotationOrder to_msg(kinematics::EulerOrder order) {
  switch (order) {
    case kinematics::EulerOrder::kXYZ: return msgs::ROTATION_ORDER_XYZ;
    case kinematics::EulerOrder::kXZY: return msgs::ROTATION_ORDER_XZY;
    case kinematics::EulerOrder::kYXZ: return msgs::ROTATION_ORDER_YXZ;
    case kinematics::EulerOrder::kYZX: return msgs::ROTATION_ORDER_YZX;
    case kinematics::EulerOrder::kZXY: return msgs::ROTATION_ORDER_ZXY;
    case kinematics::EulerOrder::kZYX: return msgs::ROTATION_ORDER_ZYX;
  }
  throw std::invalid_argument("skeleton_to_msg: invalid EulerOrder");
}

// Unchecked callers only want the hash, which does not depend on the order: XYZ stands in.
kinematics::EulerOrder from_msg(msgs::RotationOrder order) {
  switch (order) {
    case msgs::ROTATION_ORDER_XZY: return kinematics::EulerOrder::kXZY;
    case msgs::ROTATION_ORDER_YXZ: return kinematics::EulerOrder::kYXZ;
    case msgs::ROTATION_ORDER_YZX: return kinematics::EulerOrder::kYZX;
    case msgs::ROTATION_ORDER_ZXY: return kinematics::EulerOrder::kZXY;
    case msgs::ROTATION_ORDER_ZYX: return kinematics::EulerOrder::kZYX;
    default: return kinematics::EulerOrder::kXYZ;
  }
}

msgs::LengthUnit length_unit_to_msg(const std::string& unit) {
  if (unit == "m") return msgs::LENGTH_UNIT_METER;
  if (unit == "cm") return msgs::LENGTH_UNIT_CENTIMETER;
  if (unit == "mm") return msgs::LENGTH_UNIT_MILLIMETER;
  if (unit == "in") return msgs::LENGTH_UNIT_INCH;
  throw std::invalid_argument("skeleton_to_msg: unknown length unit '" + unit + "' (use m, cm, mm or in)");
}

std::string length_unit_from_msg(msgs::LengthUnit unit) {
  switch (unit) {
    case msgs::LENGTH_UNIT_METER: return "m";
    case msgs::LENGTH_UNIT_CENTIMETER: return "cm";
    case msgs::LENGTH_UNIT_MILLIMETER: return "mm";
    case msgs::LENGTH_UNIT_INCH: return "in";
    default: return "";
  }
}

// kinematics::Skeleton::up_axis is the axis index (0 = X, 1 = Y, 2 = Z).
msgs::UpAxis up_axis_to_msg(int axis) {
  switch (axis) {
    case 0: return msgs::UP_AXIS_X;
    case 1: return msgs::UP_AXIS_Y;
    case 2: return msgs::UP_AXIS_Z;
    default: throw std::invalid_argument("skeleton_to_msg: up_axis " + std::to_string(axis) + " is not 0, 1 or 2");
  }
}

int up_axis_from_msg(msgs::UpAxis axis) {
  switch (axis) {
    case msgs::UP_AXIS_X: return 0;
    case msgs::UP_AXIS_Z: return 2;
    default: return 1;
  }
}

void set_vector3(msgs::Vector3* out, const Eigen::Vector3d& v) {
  out->set_x(v.x());
  out->set_y(v.y());
  out->set_z(v.z());
}

Eigen::Vector3d vector3(const msgs::Vector3& v) { return {v.x(), v.y(), v.z()}; }

void check_layout_argument(const PoseLayout& layout, const char* function) {
  if (layout.joint_count <= 0 || layout.skeleton_id == 0)
    throw std::invalid_argument(std::string(function) + ": PoseLayout has no skeleton (use PoseLayout::of)");
}

void check_poses_argument(const PoseLayout& layout, const kinematics::PoseSequence& poses, double frame_time_s,
                          const char* function) {
  check_layout_argument(layout, function);
  const int dim = kinematics::pose_dim(layout.joint_count);
  if (poses.rows() < 1 || poses.cols() != dim)
    throw std::invalid_argument(std::string(function) + ": poses are " + std::to_string(poses.rows()) + " x " +
                                std::to_string(poses.cols()) + ", expected n x " + std::to_string(dim) +
                                " (3 + 3 * " + std::to_string(layout.joint_count) + " joints), n >= 1");
  if (!poses.allFinite()) throw std::invalid_argument(std::string(function) + ": poses contain NaN or infinity");
  if (!(frame_time_s > 0.0) || !std::isfinite(frame_time_s))
    throw std::invalid_argument(std::string(function) + ": frame_time_s must be > 0");
}

// Appends joint j's rotation, exponential map -> quaternion (w, x, y, z).
template <typename Row>
void append_rotations(const Row& pose, int joint_count, google::protobuf::RepeatedField<double>* out) {
  for (int j = 0; j < joint_count; ++j) {
    const int i = kinematics::rotation_index(j);
    const Eigen::Vector3d expmap(pose(i), pose(i + 1), pose(i + 2));
    const Eigen::Quaterniond q = kinematics::expmap_to_quaternion(expmap);
    out->Add(q.w());
    out->Add(q.x());
    out->Add(q.y());
    out->Add(q.z());
  }
}

// Reads joint_count quaternions starting at value `first` into the rotation part of a pose.
template <typename Row>
void read_rotations(const google::protobuf::RepeatedField<double>& wxyz, int first, int joint_count, Row&& pose) {
  for (int j = 0; j < joint_count; ++j) {
    const int i = first + 4 * j;
    // Within kQuaternionNormTolerance of unit norm (checked); normalised so the map is exact.
    const Eigen::Quaterniond q = Eigen::Quaterniond(wxyz[i], wxyz[i + 1], wxyz[i + 2], wxyz[i + 3]).normalized();
    const Eigen::Vector3d expmap = kinematics::quaternion_to_expmap(q);
    for (int a = 0; a < 3; ++a) pose(kinematics::rotation_index(j) + a) = expmap[a];
  }
}

DecodeFailure mismatch(DecodeError error, std::string message) { return DecodeFailure{error, {}, std::move(message)}; }

std::optional<DecodeFailure> check_against(const PoseLayout& layout, std::uint64_t skeleton_id,
                                           std::uint32_t joint_count, const std::string& field) {
  if (skeleton_id != layout.skeleton_id)
    return mismatch(DecodeError::kInconsistent, field + "skeleton_id " + std::to_string(skeleton_id) +
                                                    " is not the stream's skeleton " +
                                                    std::to_string(layout.skeleton_id));
  if (static_cast<int>(joint_count) != layout.joint_count)
    return mismatch(DecodeError::kSizeMismatch, field + "joint_count " + std::to_string(joint_count) +
                                                    ", the skeleton has " + std::to_string(layout.joint_count) +
                                                    " joints");
  return std::nullopt;
}

kinematics::PoseSequence clip_poses(const msgs::PoseClip& msg) {
  const int joints = static_cast<int>(msg.joint_count());
  const int frames = static_cast<int>(msg.frame_count());
  kinematics::PoseSequence poses(frames, kinematics::pose_dim(joints));
  for (int f = 0; f < frames; ++f) {
    for (int a = 0; a < 3; ++a) poses(f, kinematics::translation_index() + a) = msg.root_positions(3 * f + a);
    read_rotations(msg.rotations_wxyz(), 4 * joints * f, joints, poses.row(f));
  }
  return poses;
}

}  // namespace

kinematics::Skeleton internal::skeleton_from_msg_unchecked(const msgs::Skeleton& msg) {
  kinematics::Skeleton s;
  const int n = msg.joints_size();
  s.joint_names.reserve(n);
  for (const msgs::Joint& joint : msg.joints()) {
    s.joint_names.push_back(joint.name());
    s.parents.push_back(joint.parent());
    s.offsets.push_back(vector3(joint.offset()));
    s.end_sites.push_back(joint.has_end_site() ? std::optional<Eigen::Vector3d>(vector3(joint.end_site()))
                                               : std::nullopt);
    s.rotation_orders.push_back(from_msg(joint.rotation_order()));
  }
  s.translation_joint = msg.translation_joint();
  s.up_axis = up_axis_from_msg(msg.up_axis());
  s.length_unit = length_unit_from_msg(msg.length_unit());
  return s;
}

PoseLayout PoseLayout::of(const kinematics::Skeleton& skeleton) {
  return PoseLayout{skeleton.stable_id(), skeleton.joint_count(), skeleton.length_unit, skeleton.up_axis};
}

msgs::Skeleton skeleton_to_msg(const kinematics::Skeleton& skeleton, double frame_time_s) {
  skeleton.validate();
  if (!(frame_time_s > 0.0) || !std::isfinite(frame_time_s))
    throw std::invalid_argument("skeleton_to_msg: frame_time_s must be > 0");
  msgs::Skeleton msg;
  msg.set_stable_id(skeleton.stable_id());
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    msgs::Joint* joint = msg.add_joints();
    joint->set_name(skeleton.joint_names[j]);
    joint->set_parent(skeleton.parents[j]);
    set_vector3(joint->mutable_offset(), skeleton.offsets[j]);
    joint->set_rotation_order(to_msg(skeleton.rotation_orders[j]));
    if (skeleton.end_sites[j]) set_vector3(joint->mutable_end_site(), *skeleton.end_sites[j]);
  }
  msg.set_length_unit(length_unit_to_msg(skeleton.length_unit));
  msg.set_translation_joint(skeleton.translation_joint);
  msg.set_up_axis(up_axis_to_msg(skeleton.up_axis));
  msg.set_frame_time_s(frame_time_s);
  return msg;
}

Result<kinematics::Skeleton, DecodeFailure> skeleton_from_msg(const msgs::Skeleton& msg) {
  if (auto p = internal::check_skeleton_body(msg)) return Failure{std::move(*p)};
  kinematics::Skeleton skeleton = internal::skeleton_from_msg_unchecked(msg);
  try {
    skeleton.validate();  // the checks above cover it; a throw here means the two disagree
  } catch (const std::invalid_argument& e) {
    return Failure{mismatch(DecodeError::kInconsistent, e.what())};
  }
  return skeleton;
}

msgs::PoseFrame pose_to_msg(const PoseLayout& layout, const Eigen::Ref<const Eigen::VectorXd>& pose,
                            std::uint64_t frame_index) {
  check_layout_argument(layout, "pose_to_msg");
  const int dim = kinematics::pose_dim(layout.joint_count);
  if (pose.size() != dim)
    throw std::invalid_argument("pose_to_msg: pose has " + std::to_string(pose.size()) + " values, expected " +
                                std::to_string(dim) + " (3 + 3 * " + std::to_string(layout.joint_count) + " joints)");
  if (!pose.allFinite()) throw std::invalid_argument("pose_to_msg: pose contains NaN or infinity");
  msgs::PoseFrame msg;
  msg.set_skeleton_id(layout.skeleton_id);
  msg.set_frame_index(frame_index);
  msg.set_joint_count(static_cast<std::uint32_t>(layout.joint_count));
  set_vector3(msg.mutable_root_position(), pose.segment<3>(kinematics::translation_index()));
  msg.mutable_rotations_wxyz()->Reserve(4 * layout.joint_count);
  append_rotations(pose, layout.joint_count, msg.mutable_rotations_wxyz());
  return msg;
}

Result<Eigen::VectorXd, DecodeFailure> pose_from_msg(const PoseLayout& layout, const msgs::PoseFrame& msg) {
  if (auto p = internal::check_pose_frame_body(msg)) return Failure{std::move(*p)};
  if (auto p = check_against(layout, msg.skeleton_id(), msg.joint_count(), "")) return Failure{std::move(*p)};
  Eigen::VectorXd pose(kinematics::pose_dim(layout.joint_count));
  pose.segment<3>(kinematics::translation_index()) = vector3(msg.root_position());
  read_rotations(msg.rotations_wxyz(), 0, layout.joint_count, pose);
  return pose;
}

msgs::PoseClip clip_to_msg(const PoseLayout& layout, const kinematics::PoseSequence& poses, double frame_time_s) {
  check_poses_argument(layout, poses, frame_time_s, "clip_to_msg");
  msgs::PoseClip msg;
  msg.set_skeleton_id(layout.skeleton_id);
  msg.set_frame_time_s(frame_time_s);
  msg.set_joint_count(static_cast<std::uint32_t>(layout.joint_count));
  msg.set_frame_count(static_cast<std::uint32_t>(poses.rows()));
  msg.mutable_root_positions()->Reserve(static_cast<int>(3 * poses.rows()));
  msg.mutable_rotations_wxyz()->Reserve(static_cast<int>(4 * layout.joint_count * poses.rows()));
  for (Eigen::Index f = 0; f < poses.rows(); ++f) {
    for (int a = 0; a < 3; ++a) msg.add_root_positions(poses(f, kinematics::translation_index() + a));
    append_rotations(poses.row(f), layout.joint_count, msg.mutable_rotations_wxyz());
  }
  return msg;
}

Result<kinematics::PoseSequence, DecodeFailure> clip_from_msg(const PoseLayout& layout, const msgs::PoseClip& msg) {
  if (auto p = validate(msg, "clip")) return Failure{std::move(*p)};
  if (auto p = check_against(layout, msg.skeleton_id(), msg.joint_count(), "clip.")) return Failure{std::move(*p)};
  return clip_poses(msg);
}

namespace {

/// p_out = scale * R * p: the skeleton's positions in another unit and up axis.
struct PositionChange {
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double scale = 1.0;
};

PositionChange position_change(const std::string& from_unit, int from_up, const std::string& to_unit, int to_up) {
  PositionChange c;
  if (!to_unit.empty() && to_unit != from_unit)
    c.scale = kinematics::millimetres_per_unit(from_unit) / kinematics::millimetres_per_unit(to_unit);
  if (to_up != 0) c.rotation = kinematics::up_axis_change(from_up, to_up);
  return c;
}

}  // namespace

msgs::PredictedWindow window_to_msg(const kinematics::Skeleton& skeleton, const kinematics::PoseSequence& predicted,
                                    std::uint64_t first_frame_index, double frame_time_s, const PositionFrame& positions,
                                    const Eigen::MatrixXd& spread, std::uint64_t skeleton_id) {
  const PoseLayout layout = skeleton_id != 0 ? PoseLayout{skeleton_id, skeleton.joint_count(), skeleton.length_unit,
                                                          skeleton.up_axis}
                                             : PoseLayout::of(skeleton);
  const PositionChange change = position_change(skeleton.length_unit, skeleton.up_axis, positions.unit, positions.up_axis);
  const Eigen::Matrix3d M = change.scale * change.rotation;
  msgs::PredictedWindow msg;
  msg.set_first_frame_index(first_frame_index);
  *msg.mutable_frames() = clip_to_msg(layout, predicted, frame_time_s);
  msg.set_position_unit(positions.unit);
  msg.set_position_up_axis(static_cast<std::uint32_t>(positions.up_axis));
  auto* joints = msg.mutable_joint_positions();
  auto* root = msg.mutable_root_trajectory();
  joints->Reserve(static_cast<int>(3 * layout.joint_count * predicted.rows()));
  root->Reserve(static_cast<int>(3 * predicted.rows()));
  for (Eigen::Index f = 0; f < predicted.rows(); ++f) {
    const kinematics::JointPositions p_W = kinematics::forward_kinematics(skeleton, predicted.row(f).transpose());
    for (Eigen::Index j = 0; j < p_W.rows(); ++j) {
      const Eigen::Vector3d p = M * p_W.row(j).transpose();
      for (int a = 0; a < 3; ++a) joints->Add(p[a]);
      if (j == skeleton.translation_joint)
        for (int a = 0; a < 3; ++a) root->Add(p[a]);
    }
  }
  if (spread.size() > 0) {
    if (spread.rows() != predicted.rows() || spread.cols() != layout.joint_count)
      throw std::invalid_argument("window_to_msg: the spread is not frames x joints");
    auto* sigma = msg.mutable_joint_spread();
    sigma->Reserve(static_cast<int>(spread.size()));
    for (Eigen::Index f = 0; f < spread.rows(); ++f)
      for (Eigen::Index j = 0; j < spread.cols(); ++j) sigma->Add(change.scale * spread(f, j));
  }
  return msg;
}

Result<WindowPoses, DecodeFailure> window_from_msg(const PoseLayout& layout, const msgs::PredictedWindow& msg) {
  if (auto p = internal::check_window_poses(msg)) return Failure{std::move(*p)};
  if (auto p = check_against(layout, msg.frames().skeleton_id(), msg.frames().joint_count(), "frames."))
    return Failure{std::move(*p)};
  WindowPoses out;
  out.poses = clip_poses(msg.frames());
  const int joints = layout.joint_count;
  const int frames = static_cast<int>(msg.frames().frame_count());
  // Positions in another unit or up axis (a node's --units, --up): back into the skeleton's.
  const PositionChange change = position_change(layout.length_unit, layout.up_axis, msg.position_unit(),
                                                static_cast<int>(msg.position_up_axis()));
  const Eigen::Matrix3d back = change.rotation.transpose() / change.scale;
  const bool as_is = msg.position_unit().empty() && msg.position_up_axis() == 0;
  out.joint_positions.reserve(frames);
  for (int f = 0; f < frames; ++f) {
    kinematics::JointPositions p_W(joints, 3);
    for (int j = 0; j < joints; ++j)
      for (int a = 0; a < 3; ++a) p_W(j, a) = msg.joint_positions(3 * (f * joints + j) + a);
    if (!as_is) p_W = (p_W * back.transpose()).eval();
    out.joint_positions.push_back(std::move(p_W));
  }
  if (msg.joint_spread_size() > 0) {
    out.joint_spread.resize(frames, joints);
    for (int f = 0; f < frames; ++f)
      for (int j = 0; j < joints; ++j) out.joint_spread(f, j) = msg.joint_spread(f * joints + j) / change.scale;
  }
  return out;
}

}  // namespace stylecast::transport
