// BVH motion <-> joint positions and canonical pose vectors. Parsing is in parse.cpp,
// writing in format.cpp.
#include "stylecast/bvh/bvh.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "channel_map.hpp"
#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::bvh {
namespace {

using kinematics::EulerOrder;

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRadToDeg = 180.0 / kPi;
// Position channels are written with 6 decimals by most exporters: a difference from the
// OFFSET below this is print noise (Bandai-Namco's Spine carries 5e-6), not motion.
constexpr double kMoveTolerance = 1e-4;
// A rotation the layout cannot carry is an error unless it is this close to nothing.
constexpr double kDroppedAngleTolerance_rad = 1e-6;

EulerOrder order_from_axes(int first, int second) {
  switch (first * 3 + second) {
    case 0 * 3 + 1:
      return EulerOrder::kXYZ;
    case 0 * 3 + 2:
      return EulerOrder::kXZY;
    case 1 * 3 + 0:
      return EulerOrder::kYXZ;
    case 1 * 3 + 2:
      return EulerOrder::kYZX;
    case 2 * 3 + 0:
      return EulerOrder::kZXY;
    default:
      return EulerOrder::kZYX;
  }
}

Channel rotation_channel(int axis) { return static_cast<Channel>(static_cast<int>(Channel::kXrotation) + axis); }

/// Local translation and rotation of every joint at one frame.
void local_transforms(const Motion& motion, const std::vector<detail::JointChannelMap>& maps, int frame,
                      std::vector<Eigen::Vector3d>& translations, std::vector<Eigen::Matrix3d>& rotations) {
  const int joints = motion.skeleton.joint_count();
  translations.resize(static_cast<std::size_t>(joints));
  rotations.resize(static_cast<std::size_t>(joints));
  const double* row = motion.channels.row(frame).data();
  for (int j = 0; j < joints; ++j) {
    const detail::JointChannelMap& map = maps[static_cast<std::size_t>(j)];
    Eigen::Vector3d& t = translations[static_cast<std::size_t>(j)];
    t = motion.skeleton.offsets[static_cast<std::size_t>(j)];
    for (int axis = 0; axis < 3; ++axis)
      if (map.position_column[axis] >= 0) t[axis] = row[map.position_column[axis]];
    if (map.has_rotation) {
      Eigen::Vector3d angles_rad;
      for (int slot = 0; slot < 3; ++slot)
        angles_rad[slot] = map.rotation_column[slot] >= 0 ? row[map.rotation_column[slot]] * kDegToRad : 0.0;
      rotations[static_cast<std::size_t>(j)] = kinematics::euler_to_matrix(angles_rad, map.order);
    } else {
      rotations[static_cast<std::size_t>(j)].setIdentity();
    }
  }
}

void check_shape(const Motion& motion, const char* who) {
  const int joints = motion.skeleton.joint_count();
  if (static_cast<int>(motion.joint_channels.size()) != joints ||
      static_cast<int>(motion.skeleton.offsets.size()) != joints ||
      static_cast<int>(motion.skeleton.parents.size()) != joints)
    throw std::invalid_argument(std::string(who) +
                                ": joint_channels, offsets and parents must have one entry per joint");
  if (motion.channels.cols() != motion.channel_count())
    throw std::invalid_argument(std::string(who) + ": channels has " + std::to_string(motion.channels.cols()) +
                                " columns, the joints declare " + std::to_string(motion.channel_count()));
}

}  // namespace

namespace detail {

std::optional<EulerOrder> rotation_order_of(const ChannelList& channels) {
  int axes[3] = {-1, -1, -1};
  bool listed[3] = {false, false, false};
  int count = 0;
  for (const Channel c : channels) {
    if (!is_rotation(c) || listed[channel_axis(c)]) continue;
    listed[channel_axis(c)] = true;
    axes[count++] = channel_axis(c);
  }
  if (count == 0) return std::nullopt;
  for (int axis = 0; axis < 3 && count < 2; ++axis)
    if (!listed[axis]) axes[count++] = axis;
  return order_from_axes(axes[0], axes[1]);
}

std::vector<JointChannelMap> map_channels(const std::vector<ChannelList>& joint_channels) {
  std::vector<JointChannelMap> maps(joint_channels.size());
  int column = 0;
  for (std::size_t j = 0; j < joint_channels.size(); ++j) {
    JointChannelMap& map = maps[j];
    int rotation_slot = 0;
    bool seen[6] = {};
    for (const Channel c : joint_channels[j]) {
      if (seen[static_cast<int>(c)])
        throw std::invalid_argument("joint " + std::to_string(j) + " lists channel " + std::string(to_string(c)) +
                                    " twice");
      seen[static_cast<int>(c)] = true;
      if (is_rotation(c)) {
        map.rotation_column[rotation_slot++] = column;
        map.has_rotation = true;
      } else {
        map.position_column[channel_axis(c)] = column;
        map.has_position = true;
      }
      ++column;
    }
    if (const auto order = rotation_order_of(joint_channels[j])) map.order = *order;
  }
  return maps;
}

int detect_translation_joint(const Motion& motion) {
  const kinematics::Skeleton& skeleton = motion.skeleton;
  const int joints = skeleton.joint_count();
  std::vector<int> depth(static_cast<std::size_t>(joints), 0);
  for (int j = 1; j < joints; ++j) {
    const int parent = skeleton.parents[static_cast<std::size_t>(j)];
    depth[static_cast<std::size_t>(j)] = parent >= 0 ? depth[static_cast<std::size_t>(parent)] + 1 : 0;
  }
  std::vector<int> by_depth(static_cast<std::size_t>(joints));
  for (int j = 0; j < joints; ++j) by_depth[static_cast<std::size_t>(j)] = j;
  std::stable_sort(by_depth.begin(), by_depth.end(), [&](int a, int b) {
    return depth[static_cast<std::size_t>(a)] < depth[static_cast<std::size_t>(b)];
  });

  // Nothing moves without frames; and col() of an empty matrix offsets a null pointer (UBSan).
  if (motion.frame_count() == 0) return 0;
  const auto maps = map_channels(motion.joint_channels);
  for (const int j : by_depth) {
    const JointChannelMap& map = maps[static_cast<std::size_t>(j)];
    if (!map.has_position) continue;
    const Eigen::Vector3d& offset = skeleton.offsets[static_cast<std::size_t>(j)];
    for (int axis = 0; axis < 3; ++axis) {
      if (map.position_column[axis] < 0) continue;
      const auto column = motion.channels.col(map.position_column[axis]);
      if (column.size() > 0 && (column.array() - offset[axis]).abs().maxCoeff() > kMoveTolerance) return j;
    }
  }
  return 0;
}

}  // namespace detail

std::string_view to_string(Channel channel) {
  switch (channel) {
    case Channel::kXposition:
      return "Xposition";
    case Channel::kYposition:
      return "Yposition";
    case Channel::kZposition:
      return "Zposition";
    case Channel::kXrotation:
      return "Xrotation";
    case Channel::kYrotation:
      return "Yrotation";
    case Channel::kZrotation:
      return "Zrotation";
  }
  return "?";
}

int Motion::channel_count() const {
  int count = 0;
  for (const ChannelList& list : joint_channels) count += static_cast<int>(list.size());
  return count;
}

int Motion::first_channel(int joint) const {
  int column = 0;
  for (int j = 0; j < joint; ++j) column += static_cast<int>(joint_channels[static_cast<std::size_t>(j)].size());
  return column;
}

kinematics::JointPositions joint_positions(const Motion& motion, int frame) {
  check_shape(motion, "bvh::joint_positions");
  if (frame < 0 || frame >= motion.frame_count())
    throw std::out_of_range("bvh::joint_positions: frame " + std::to_string(frame) + " of " +
                            std::to_string(motion.frame_count()));
  std::vector<Eigen::Vector3d> translations;
  std::vector<Eigen::Matrix3d> rotations;
  local_transforms(motion, detail::map_channels(motion.joint_channels), frame, translations, rotations);
  return kinematics::forward_kinematics(motion.skeleton, translations, rotations);
}

kinematics::PoseClip to_pose_clip(const Motion& motion) {
  check_shape(motion, "bvh::to_pose_clip");
  // The parser set translation_joint by the rule of bvh.hpp; a Motion built by
  // from_pose_clip keeps its clip's choice, so clip -> BVH -> clip keeps the layout.
  kinematics::PoseClip clip;
  clip.skeleton = motion.skeleton;
  clip.frame_time_s = motion.frame_time_s;
  const int joints = motion.skeleton.joint_count();
  const int translation_joint = motion.skeleton.translation_joint;
  if (translation_joint < 0 || translation_joint >= joints)
    throw std::invalid_argument("bvh::to_pose_clip: translation_joint out of range");
  clip.poses.resize(motion.frame_count(), kinematics::pose_dim(joints));

  const auto maps = detail::map_channels(motion.joint_channels);
  std::vector<Eigen::Vector3d> translations;
  std::vector<Eigen::Matrix3d> rotations;
  for (int f = 0; f < motion.frame_count(); ++f) {
    local_transforms(motion, maps, f, translations, rotations);
    auto pose = clip.poses.row(f);
    pose.segment<3>(kinematics::translation_index()) = translations[static_cast<std::size_t>(translation_joint)];
    for (int j = 0; j < joints; ++j)
      pose.segment<3>(kinematics::rotation_index(j)) =
          kinematics::matrix_to_expmap(rotations[static_cast<std::size_t>(j)]);
  }
  return clip;
}

Motion from_pose_clip(const kinematics::PoseClip& clip, const std::vector<ChannelList>& channel_layout) {
  const kinematics::Skeleton& skeleton = clip.skeleton;
  const int joints = skeleton.joint_count();
  if (static_cast<int>(channel_layout.size()) != joints)
    throw std::invalid_argument("bvh::from_pose_clip: the channel layout has " + std::to_string(channel_layout.size()) +
                                " joints, the skeleton " + std::to_string(joints));
  if (clip.poses.cols() != kinematics::pose_dim(joints))
    throw std::invalid_argument("bvh::from_pose_clip: poses have " + std::to_string(clip.poses.cols()) +
                                " values, the skeleton needs " + std::to_string(kinematics::pose_dim(joints)));
  const int translation_joint = skeleton.translation_joint;
  if (translation_joint < 0 || translation_joint >= joints)
    throw std::invalid_argument("bvh::from_pose_clip: translation_joint out of range");

  const auto maps = detail::map_channels(channel_layout);
  const detail::JointChannelMap& translation_map = maps[static_cast<std::size_t>(translation_joint)];
  for (int axis = 0; axis < 3; ++axis)
    if (translation_map.position_column[axis] < 0)
      throw std::invalid_argument("bvh::from_pose_clip: the layout lacks position channels for the translation joint " +
                                  skeleton.joint_names[static_cast<std::size_t>(translation_joint)]);

  Motion motion;
  motion.skeleton = skeleton;
  motion.skeleton.rotation_orders.resize(static_cast<std::size_t>(joints), EulerOrder::kZXY);
  for (int j = 0; j < joints; ++j)
    if (maps[static_cast<std::size_t>(j)].has_rotation)
      motion.skeleton.rotation_orders[static_cast<std::size_t>(j)] = maps[static_cast<std::size_t>(j)].order;
  motion.joint_channels = channel_layout;
  motion.frame_time_s = clip.frame_time_s;
  motion.channels.resize(clip.frame_count(), motion.channel_count());

  for (int f = 0; f < clip.frame_count(); ++f) {
    const auto pose = clip.poses.row(f);
    double* row = motion.channels.row(f).data();
    for (int j = 0; j < joints; ++j) {
      const detail::JointChannelMap& map = maps[static_cast<std::size_t>(j)];
      const Eigen::Vector3d& offset = skeleton.offsets[static_cast<std::size_t>(j)];
      for (int axis = 0; axis < 3; ++axis)
        if (map.position_column[axis] >= 0)
          row[map.position_column[axis]] =
              j == translation_joint ? pose[kinematics::translation_index() + axis] : offset[axis];

      const Eigen::Matrix3d R =
          kinematics::expmap_to_matrix(pose.segment<3>(kinematics::rotation_index(j)).transpose());
      Eigen::Vector3d angles_rad = Eigen::Vector3d::Zero();
      if (map.has_rotation) angles_rad = kinematics::matrix_to_euler(R, map.order);
      const bool lost =
          map.has_rotation ? false : (R - Eigen::Matrix3d::Identity()).norm() > kDroppedAngleTolerance_rad;
      for (int slot = 0; slot < 3; ++slot) {
        if (map.rotation_column[slot] >= 0)
          row[map.rotation_column[slot]] = angles_rad[slot] * kRadToDeg;
        else if (map.has_rotation && std::fabs(angles_rad[slot]) > kDroppedAngleTolerance_rad)
          throw std::invalid_argument(
              "bvh::from_pose_clip: joint " + skeleton.joint_names[static_cast<std::size_t>(j)] +
              " rotates about an axis its channel layout lacks (frame " + std::to_string(f) + ")");
      }
      if (lost)
        throw std::invalid_argument("bvh::from_pose_clip: joint " + skeleton.joint_names[static_cast<std::size_t>(j)] +
                                    " rotates but its channel layout has no rotation channels (frame " +
                                    std::to_string(f) + ")");
    }
  }
  return motion;
}

std::vector<ChannelList> default_channel_layout(const kinematics::Skeleton& skeleton) {
  const int joints = skeleton.joint_count();
  std::vector<ChannelList> layout(static_cast<std::size_t>(joints));
  for (int j = 0; j < joints; ++j) {
    const EulerOrder order = static_cast<int>(skeleton.rotation_orders.size()) == joints
                                 ? skeleton.rotation_orders[static_cast<std::size_t>(j)]
                                 : EulerOrder::kZXY;
    ChannelList& list = layout[static_cast<std::size_t>(j)];
    if (j == 0 || j == skeleton.translation_joint) list = {Channel::kXposition, Channel::kYposition, Channel::kZposition};
    for (int i = 0; i < 3; ++i) list.push_back(rotation_channel(kinematics::euler_axis(order, i)));
  }
  return layout;
}

}  // namespace stylecast::bvh
