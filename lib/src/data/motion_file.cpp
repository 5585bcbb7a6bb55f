#include "stylecast/data/motion_file.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <stdexcept>
#include <system_error>

#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/data/pose_text.hpp"

namespace stylecast::data {
namespace fs = std::filesystem;

namespace {

std::string lower_extension(const fs::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return extension;
}

}  // namespace

std::optional<MotionFormat> motion_format_of(const fs::path& path) {
  const std::string extension = lower_extension(path);
  if (extension == ".bvh") return MotionFormat::kBvh;
  if (extension == ".txt") return MotionFormat::kPoseText;
  return std::nullopt;
}

MotionFormat motion_format(const fs::path& path) {
  if (const auto format = motion_format_of(path)) return *format;
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path.string(), "no such file");
  throw InputError(path.string(), "unknown take format '" + lower_extension(path) +
                                      "': expected a .bvh file or a pose-vector .txt file (H3.6M exponential maps)");
}

PoseTextLayout pose_text_layout_of(const fs::path& bvh_template) {
  bvh::Motion motion = bvh::read_file(bvh_template);
  PoseTextLayout layout;
  layout.skeleton = std::move(motion.skeleton);
  layout.joint_channels = std::move(motion.joint_channels);
  layout.frame_time_s = motion.frame_time_s;
  layout.source = bvh_template.string();
  return layout;
}

namespace {

MotionFile read_pose_text_motion(const fs::path& path, const MotionReadOptions& options) {
  MotionFile file;
  file.path = path;
  file.format = MotionFormat::kPoseText;
  kinematics::PoseSequence poses = read_pose_text(path);
  if (options.text_layout) {
    const PoseTextLayout& layout = *options.text_layout;
    const int needed = kinematics::pose_dim(layout.skeleton.joint_count());
    if (poses.cols() != needed)
      throw InputError(path.string(), 1,
                       "has " + std::to_string(poses.cols()) + " values a line, the skeleton of " + layout.source +
                           " (" + std::to_string(layout.skeleton.joint_count()) + " joints) needs " +
                           std::to_string(needed));
    file.clip.skeleton = layout.skeleton;
    file.clip.frame_time_s = layout.frame_time_s;
    file.joint_channels =
        layout.joint_channels.empty() ? bvh::default_channel_layout(layout.skeleton) : layout.joint_channels;
    file.h36m_convention = layout.h36m_convention;
  } else if (poses.cols() == kH36mPoseDim) {
    file.clip.skeleton = h36m_skeleton();
    file.clip.frame_time_s = kH36mFrameTimeS;
    file.joint_channels = bvh::default_channel_layout(file.clip.skeleton);
    file.h36m_convention = true;
    if (options.h36m_even_frames) poses = keep_even_frames(poses);
  } else {
    throw InputError(path.string(), 1,
                     "has " + std::to_string(poses.cols()) +
                         " values a line: give " + options.text_layout_hint +
                         " (only 99-value H3.6M poses have a built-in skeleton)");
  }
  // The rest of stylecast speaks our rotation convention (pose_vector.hpp), not the H3.6M files'
  // transposed one (with raw values the knees bend backwards).
  file.clip.poses = file.h36m_convention ? h36m_to_canonical(poses) : std::move(poses);
  if (options.text_fps > 0.0) file.clip.frame_time_s = 1.0 / options.text_fps;
  return file;
}

}  // namespace

MotionFile read_motion(const fs::path& path, const MotionReadOptions& options) {
  MotionFile file;
  if (options.format.value_or(motion_format(path)) == MotionFormat::kBvh) {
    bvh::Motion motion = bvh::read_file(path);
    file.path = path;
    file.format = MotionFormat::kBvh;
    file.clip = bvh::to_pose_clip(motion);
    file.joint_channels = std::move(motion.joint_channels);
  } else {
    file = read_pose_text_motion(path, options);
  }
  if (file.clip.frame_count() == 0) throw InputError(path.string(), "has no frames");
  // Nothing downstream accepts NaN (the wire refuses it): find it here, where the file can be named.
  for (int f = 0; f < file.clip.frame_count(); ++f)
    if (!file.clip.poses.row(f).allFinite())
      throw InputError(path.string(), "frame " + std::to_string(f) + " has a non-finite value");
  return file;
}

void write_motion(const fs::path& path, const MotionFile& like, const kinematics::PoseSequence& poses) {
  if (like.format == MotionFormat::kBvh) {
    const kinematics::PoseClip clip{like.clip.skeleton, like.clip.frame_time_s, poses};
    bvh::Motion motion;
    try {
      motion = bvh::from_pose_clip(clip, like.joint_channels);
    } catch (const std::invalid_argument& e) {
      // The layout cannot hold these poses (e.g. a joint without rotation channels).
      throw InputError(like.path.string(), e.what());
    }
    bvh::write_file(path, motion);
  } else {
    write_pose_text(path, like.h36m_convention ? h36m_from_canonical(poses) : poses);
  }
}

FrameRange FrameRange::parse(const std::string& text, const std::string& option) {
  const auto bad = [&] { return InputError(option, "'" + text + "' is not a:b:step (b exclusive, e.g. 0:90:10)"); };
  std::vector<std::string> parts;
  std::size_t start = 0;
  for (std::size_t i = 0; i <= text.size(); ++i)
    if (i == text.size() || text[i] == ':') {
      parts.push_back(text.substr(start, i - start));
      start = i + 1;
    }
  if (parts.size() > 3) throw bad();
  const auto number = [&](const std::string& part) -> std::optional<int> {
    if (part.empty()) return std::nullopt;
    int v = 0;
    const auto r = std::from_chars(part.data(), part.data() + part.size(), v);
    if (r.ec != std::errc() || r.ptr != part.data() + part.size()) throw bad();
    return v;
  };
  FrameRange range;
  range.first = number(parts[0]).value_or(0);
  if (parts.size() == 1) range.end = range.first + 1;  // "a": that frame alone
  if (parts.size() > 1) range.end = number(parts[1]);
  if (parts.size() > 2) range.step = number(parts[2]).value_or(1);
  if (range.first < 0) throw InputError(option, "'" + text + "': the first frame must not be negative");
  if (range.step <= 0) throw InputError(option, "'" + text + "': the step must be positive");
  return range;
}

int FrameRange::end_for(int frame_count) const {
  const int e = end.value_or(frame_count);
  return e < 0 ? e + frame_count : e;
}

std::vector<int> FrameRange::frames_of(int frame_count) const {
  std::vector<int> frames;
  for (int f = first; f < std::min(end_for(frame_count), frame_count); f += step) frames.push_back(f);
  return frames;
}

}  // namespace stylecast::data
