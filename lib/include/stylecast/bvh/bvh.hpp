#pragma once
// BVH (Biovision Hierarchy) reading and writing.
//
// Accepted: any hierarchy; 3- or 6-channel joints (position channels of a non-root joint
// replace its OFFSET, as in the Bandai-Namco files); any of the six Euler orders; End
// Sites; tabs or spaces; CRLF line ends; "Frame Time". Every malformed input throws
// stylecast::InputError naming the file and line.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::bvh {

enum class Channel : std::uint8_t { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };

std::string_view to_string(Channel channel);

/// Channels of one joint in file order, e.g. {Xposition, Yposition, Zposition, Zrotation,
/// Xrotation, Yrotation}. Rotation channels (always three) define the joint's Euler order.
using ChannelList = std::vector<Channel>;

/// A parsed BVH file. channels(f, c) is the c-th channel value of frame f in file order:
/// joint 0's channels first, then joint 1's, ... (joints in the skeleton's order).
/// Positions in the file's units (skeleton.length_unit, "cm" unless told), angles in degrees.
struct Motion {
  kinematics::Skeleton skeleton;
  std::vector<ChannelList> joint_channels;  // one list per joint
  double frame_time_s = 1.0 / 30.0;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> channels;  // frames x channel_count

  int frame_count() const { return static_cast<int>(channels.rows()); }
  int channel_count() const;
  /// Column of joint j's first channel.
  int first_channel(int joint) const;
};

/// Parses BVH text; `source` names it in error messages (usually the file path).
Motion parse(std::string_view text, const std::string& source);
/// Reads and parses a file; errors name the path.
Motion read_file(const std::filesystem::path& path);

/// Canonical BVH text: tabs, "%.6f"-style shortest round-trippable numbers.
std::string format(const Motion& motion);
void write_file(const std::filesystem::path& path, const Motion& motion);

/// World positions of every joint at one frame, straight from the channels (position
/// channels replace offsets). Same FK as kinematics::forward_kinematics.
kinematics::JointPositions joint_positions(const Motion& motion, int frame);

/// BVH -> canonical pose vectors. The translation joint is the shallowest joint whose
/// position channels move (differ from its OFFSET in some frame); the root otherwise.
/// Lossless for files where only that joint's position channels move.
kinematics::PoseClip to_pose_clip(const Motion& motion);
/// Pose vectors -> BVH with `channel_layout` (one ChannelList per joint; positions for the
/// translation joint and any joint that has them in the layout, which then hold the OFFSET).
Motion from_pose_clip(const kinematics::PoseClip& clip, const std::vector<ChannelList>& channel_layout);
/// Default layout: 6 channels (Xpos Ypos Zpos + rotation in the joint's rotation order) for
/// the root and the translation joint, 3 rotation channels for every other joint.
std::vector<ChannelList> default_channel_layout(const kinematics::Skeleton& skeleton);

}  // namespace stylecast::bvh
