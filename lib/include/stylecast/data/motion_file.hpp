#pragma once
// Motion files as every tool reads and writes them: BVH (.bvh) or pose-vector text (.txt,
// data/pose_text.hpp), told apart by the lower-cased extension.
//
// BVH carries its skeleton, channel layout and frame time. Pose text carries none of them: they
// come from a layout (a BVH template, a model's skeleton), or, without one, a file of 99 values
// a line is an H3.6M file: the H3.6M skeleton, 25 fps, and the files' rotation convention
// mapped to ours (data/h36m.hpp). Any other value count without a layout is refused.
//
// The one place that knows these rules: sim replay, predict, render and bvh convert all read
// through read_motion, so a file means the same to each of them.
#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::data {

enum class MotionFormat { kBvh, kPoseText };

/// The format of `path` by its lower-cased extension; none for any other extension.
std::optional<MotionFormat> motion_format_of(const std::filesystem::path& path);
/// The same for a file to read.
/// @throws InputError naming the path for any other extension ("no such file" when it is missing).
MotionFormat motion_format(const std::filesystem::path& path);

/// What pose text's values belong to: a skeleton, its BVH channel layout and a frame time.
struct PoseTextLayout {
  kinematics::Skeleton skeleton;
  std::vector<bvh::ChannelList> joint_channels;  // empty: bvh::default_channel_layout(skeleton)
  double frame_time_s = 1.0 / 30.0;
  std::string source;             // names the layout in errors ("the skeleton of FILE")
  bool h36m_convention = false;   // the values are in the H3.6M files' rotation convention
};

/// The layout of a BVH template: its skeleton, channels and frame time, named by its path.
/// @throws InputError for an unreadable or malformed template.
PoseTextLayout pose_text_layout_of(const std::filesystem::path& bvh_template);

struct MotionReadOptions {
  /// Read as this format whatever the extension (a tool's --txt FILE); absent: by the extension.
  std::optional<MotionFormat> format;
  /// Pose text: what its values belong to. Absent: 99 values a line are an H3.6M file.
  std::optional<PoseTextLayout> text_layout;
  /// Pose text: frames per second (> 0 overrides the layout's, or H3.6M's 25).
  double text_fps = 0.0;
  /// H3.6M text without a layout: keep the even frames only (the 50-fps files at 25 fps, as the
  /// benchmarks read them); false keeps every frame.
  bool h36m_even_frames = false;
  /// How the user gives pose text its skeleton (e.g. "--skeleton FILE.bvh"), named in the error
  /// for a file that needs one.
  std::string text_layout_hint = "its skeleton";
};

/// A motion file as read, with what writing a result in its format needs.
struct MotionFile {
  std::filesystem::path path;
  MotionFormat format = MotionFormat::kBvh;
  kinematics::PoseClip clip;                     // our convention (kinematics/pose_vector.hpp)
  std::vector<bvh::ChannelList> joint_channels;  // BVH: the file's; pose text: the layout's
  bool h36m_convention = false;                  // pose text written in the H3.6M convention
};

/// Reads a motion file. Errors name the file (and the line, for malformed content): unknown
/// extension, malformed content, a value count that does not fit the layout, no frames, a
/// non-finite value.
/// @throws InputError
MotionFile read_motion(const std::filesystem::path& path, const MotionReadOptions& options = {});

/// Writes `poses` (our convention) to `path` in the format of `like`: BVH with its skeleton,
/// channel layout and frame time; pose text in the convention it was read in.
/// @throws InputError naming `path` when it cannot be written.
void write_motion(const std::filesystem::path& path, const MotionFile& like, const kinematics::PoseSequence& poses);

/// "a:b:step" frame ranges of the command-line tools: frames a, a+step, ... below b; "a:b" and
/// "a:" (to the end) also; "a" alone is that one frame. A negative b counts from the end.
struct FrameRange {
  int first = 0;
  std::optional<int> end;  // exclusive; absent: to the end
  int step = 1;

  /// @throws InputError naming `option` (e.g. "--frames") when `text` is not a range.
  static FrameRange parse(const std::string& text, const std::string& option);
  /// The exclusive end for a motion of `frame_count` frames (absent: frame_count; negative:
  /// counted from the end). May lie beyond the motion: the caller decides if that is an error.
  int end_for(int frame_count) const;
  /// The frames of a motion of `frame_count` frames; those beyond it are left out.
  std::vector<int> frames_of(int frame_count) const;
};

}  // namespace stylecast::data
