// stylecast bvh info|convert|positions: inspect BVH files, convert to and from pose-vector text, print FK.
#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <optional>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/motion_file.hpp"
#include "stylecast/data/pose_text.hpp"
#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

/// Shortest text that reads back as the same double: offsets print as in the file.
std::string number_text(double value) {
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
  return std::string(buffer, result.ptr);
}

/// For times and rates a human reads: 6 significant digits ("30", "2.26667").
std::string rounded_text(double value) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", value);
  return buffer;
}

std::string pad(std::string text, std::size_t width) {
  if (text.size() < width) text.append(width - text.size(), ' ');
  return text;
}

std::string channel_text(const bvh::ChannelList& channels) {
  std::string out;
  for (const bvh::Channel c : channels) {
    if (!out.empty()) out += ' ';
    out += bvh::to_string(c);
  }
  return out;
}

bool has_rotation(const bvh::ChannelList& channels) {
  return std::any_of(channels.begin(), channels.end(), [](bvh::Channel c) { return c >= bvh::Channel::kXrotation; });
}

std::string vector_text(const Eigen::Vector3d& v) {
  return number_text(v[0]) + " " + number_text(v[1]) + " " + number_text(v[2]);
}

const char* axis_name(int axis) { return axis == 0 ? "X" : axis == 1 ? "Y" : "Z"; }

// ---------------------------------------------------------------------------------------
// info

struct InfoOptions {
  std::string file;
  bool json = false;
};

nlohmann::ordered_json info_json(const std::string& file, const bvh::Motion& motion) {
  const kinematics::Skeleton& sk = motion.skeleton;
  nlohmann::ordered_json out;
  out["file"] = file;
  out["joint_count"] = sk.joint_count();
  out["translation_joint"] = sk.joint_names[static_cast<std::size_t>(sk.translation_joint)];
  out["translation_joint_index"] = sk.translation_joint;
  out["frame_count"] = motion.frame_count();
  out["frame_time_s"] = motion.frame_time_s;
  out["fps"] = 1.0 / motion.frame_time_s;
  out["duration_s"] = motion.frame_count() * motion.frame_time_s;
  out["channel_count"] = motion.channel_count();
  out["length_unit"] = sk.length_unit;
  out["up_axis"] = axis_name(sk.up_axis);
  nlohmann::ordered_json joints = nlohmann::ordered_json::array();
  for (int j = 0; j < sk.joint_count(); ++j) {
    const auto u = static_cast<std::size_t>(j);
    nlohmann::ordered_json joint;
    joint["index"] = j;
    joint["name"] = sk.joint_names[u];
    joint["parent"] = sk.parents[u] >= 0
                          ? nlohmann::ordered_json(sk.joint_names[static_cast<std::size_t>(sk.parents[u])])
                          : nlohmann::ordered_json(nullptr);
    joint["channels"] = nlohmann::ordered_json::array();
    for (const bvh::Channel c : motion.joint_channels[u]) joint["channels"].push_back(std::string(bvh::to_string(c)));
    joint["rotation_order"] = has_rotation(motion.joint_channels[u])
                                  ? nlohmann::ordered_json(kinematics::to_string(sk.rotation_orders[u]))
                                  : nlohmann::ordered_json(nullptr);
    joint["offset"] = {sk.offsets[u][0], sk.offsets[u][1], sk.offsets[u][2]};
    if (sk.end_sites[u]) {
      const Eigen::Vector3d& e = *sk.end_sites[u];
      joint["end_site"] = {e[0], e[1], e[2]};
    } else {
      joint["end_site"] = nullptr;
    }
    joints.push_back(std::move(joint));
  }
  out["joints"] = std::move(joints);
  return out;
}

void print_info_text(const std::string& file, const bvh::Motion& motion) {
  const kinematics::Skeleton& sk = motion.skeleton;
  std::cout << file << "\n"
            << "  frames            " << motion.frame_count() << " at " << rounded_text(motion.frame_time_s) << " s ("
            << rounded_text(1.0 / motion.frame_time_s) << " fps), "
            << rounded_text(motion.frame_count() * motion.frame_time_s) << " s\n"
            << "  channels          " << motion.channel_count() << "\n"
            << "  joints            " << sk.joint_count() << "\n"
            << "  translation joint " << sk.joint_names[static_cast<std::size_t>(sk.translation_joint)] << " ("
            << sk.translation_joint << ")\n"
            << "  units             " << sk.length_unit << ", " << axis_name(sk.up_axis)
            << " up, angles in degrees\n\n";

  std::size_t name_width = 5;
  std::size_t offset_width = 6;
  for (int j = 0; j < sk.joint_count(); ++j) {
    name_width = std::max(name_width, sk.joint_names[static_cast<std::size_t>(j)].size());
    offset_width = std::max(offset_width, vector_text(sk.offsets[static_cast<std::size_t>(j)]).size());
  }
  name_width += 2;
  offset_width += 2;
  std::cout << "  " << pad("#", 4) << pad("joint", name_width) << pad("parent", name_width) << pad("order", 7)
            << pad("offset", offset_width) << "channels\n";
  for (int j = 0; j < sk.joint_count(); ++j) {
    const auto u = static_cast<std::size_t>(j);
    const std::string parent = sk.parents[u] >= 0 ? sk.joint_names[static_cast<std::size_t>(sk.parents[u])] : "-";
    const std::string order =
        has_rotation(motion.joint_channels[u]) ? kinematics::to_string(sk.rotation_orders[u]) : "-";
    const std::string channels = motion.joint_channels[u].empty() ? "(none)"
                                                                  : std::to_string(motion.joint_channels[u].size()) +
                                                                        ": " + channel_text(motion.joint_channels[u]);
    std::cout << "  " << pad(std::to_string(j), 4) << pad(sk.joint_names[u], name_width) << pad(parent, name_width)
              << pad(order, 7) << pad(vector_text(sk.offsets[u]), offset_width) << channels << "\n";
    if (sk.end_sites[u])
      std::cout << "  " << pad("", 4) << pad("  End Site", name_width * 2 + 7) << vector_text(*sk.end_sites[u]) << "\n";
  }
}

void run_info(const InfoOptions& opt) {
  const bvh::Motion motion = bvh::read_file(opt.file);
  if (opt.json)
    std::cout << info_json(opt.file, motion).dump(2) << "\n";
  else
    print_info_text(opt.file, motion);
}

// ---------------------------------------------------------------------------------------
// convert

struct ConvertOptions {
  std::string in;
  std::string out;
  std::string skeleton;
  double fps = 0.0;  // 0: from the template, or 25 for the built-in H3.6M skeleton
};

data::MotionFormat format_of(const std::string& path, const char* role) {
  if (const auto format = data::motion_format_of(path)) return *format;
  std::cerr << "stylecast: bvh convert: " << role << " " << path
            << ": unknown extension (expected .bvh or .txt pose vectors)\n";
  throw ExitRequest{2};
}

void run_convert(const ConvertOptions& opt) {
  const data::MotionFormat in_format = format_of(opt.in, "input");
  const data::MotionFormat out_format = format_of(opt.out, "output");
  if (in_format == data::MotionFormat::kBvh && (!opt.skeleton.empty() || opt.fps > 0.0)) {
    std::cerr << "stylecast: bvh convert: --skeleton and --fps apply to .txt input only\n";
    throw ExitRequest{2};
  }
  std::error_code ec;
  if (fs::equivalent(opt.in, opt.out, ec)) {
    std::cerr << "stylecast: bvh convert: input and output are the same file\n";
    throw ExitRequest{2};
  }

  int frames = 0;
  if (in_format == data::MotionFormat::kBvh) {
    const bvh::Motion motion = bvh::read_file(opt.in);
    frames = motion.frame_count();
    if (out_format == data::MotionFormat::kBvh)
      bvh::write_file(opt.out, motion);
    else
      data::write_pose_text(opt.out, bvh::to_pose_clip(motion).poses);
  } else if (out_format == data::MotionFormat::kPoseText) {
    // Text to text is a rewrite of the values as they are, in no convention.
    const kinematics::PoseSequence poses = data::read_pose_text(opt.in);
    frames = static_cast<int>(poses.rows());
    data::write_pose_text(opt.out, poses);
  } else {
    data::MotionReadOptions read;
    if (!opt.skeleton.empty()) read.text_layout = data::pose_text_layout_of(opt.skeleton);
    read.text_fps = opt.fps;
    read.text_layout_hint = "--skeleton FILE.bvh";
    data::MotionFile motion = data::read_motion(opt.in, read);
    frames = motion.clip.frame_count();
    // Written as BVH, so in our convention (write_motion would give text back in the file's).
    motion.format = data::MotionFormat::kBvh;
    if (!opt.skeleton.empty()) motion.path = opt.skeleton;  // a layout that cannot hold the poses is the template's
    data::write_motion(opt.out, motion, motion.clip.poses);
  }
  std::cout << "wrote " << opt.out << " (" << frames << " frames)\n";
}

// ---------------------------------------------------------------------------------------
// positions

struct PositionsOptions {
  std::string file;
  std::string frames;  // "a:b:step", empty = all
  bool json = false;
};

void run_positions(const PositionsOptions& opt) {
  const bvh::Motion motion = bvh::read_file(opt.file);
  const auto& names = motion.skeleton.joint_names;
  nlohmann::ordered_json out;
  out["file"] = opt.file;
  out["unit"] = motion.skeleton.length_unit;
  out["joints"] = names;
  out["frames"] = nlohmann::ordered_json::array();
  const data::FrameRange range = opt.frames.empty() ? data::FrameRange{0, std::nullopt, 1}
                                                    : data::FrameRange::parse(opt.frames, "--frames");
  for (int f : range.frames_of(motion.frame_count())) {
    const kinematics::JointPositions p = bvh::joint_positions(motion, f);
    if (opt.json) {
      nlohmann::ordered_json positions = nlohmann::ordered_json::array();
      for (int j = 0; j < p.rows(); ++j) positions.push_back({p(j, 0), p(j, 1), p(j, 2)});
      out["frames"].push_back({{"index", f}, {"positions", positions}});
    } else {
      std::cout << "frame " << f << "\n";
      for (int j = 0; j < p.rows(); ++j)
        std::cout << "  " << pad(names[j], 16) << vector_text(p.row(j).transpose()) << "\n";
    }
  }
  if (opt.json) std::cout << out.dump() << "\n";
}

}  // namespace

void add_bvh_commands(CLI::App& app) {
  CLI::App* bvh = app.add_subcommand("bvh", "Inspect and convert BVH motion files");
  bvh->require_subcommand(1);

  auto info_opt = std::make_shared<InfoOptions>();
  CLI::App* info = bvh->add_subcommand(
      "info",
      "Print a BVH file's skeleton (index, name, parent, channels, Euler order, offset of every joint), "
      "translation joint, frame count, frame time, fps and duration");
  info->add_option("FILE", info_opt->file, "BVH file")->required();
  info->add_flag("--json", info_opt->json, "Print the same information as one JSON object");
  info->callback([info_opt] { run_info(*info_opt); });

  auto convert_opt = std::make_shared<ConvertOptions>();
  CLI::App* convert = bvh->add_subcommand(
      "convert",
      "Convert between BVH (.bvh) and pose-vector text (.txt: the canonical pose vector of "
      "kinematics/pose_vector.hpp, comma-separated, one frame a line), the direction taken from the extensions.\n"
      "  .bvh -> .bvh  rewritten canonically (tabs, every channel value kept)\n"
      "  .bvh -> .txt  translation of the translation joint + one exponential map per joint\n"
      "  .txt -> .bvh  skeleton, channel layout and frame time from --skeleton; without it, 99-value\n"
      "                poses get the H3.6M skeleton (mm) at 25 fps (raw H3.6M files are 50 fps: --fps 50)\n"
      "  .txt -> .txt  rewritten");
  convert->add_option("IN", convert_opt->in, "Input file (.bvh or .txt)")->required();
  convert->add_option("OUT", convert_opt->out, "Output file (.bvh or .txt)")->required();
  convert->add_option("--skeleton", convert_opt->skeleton,
                      "BVH file whose skeleton, channel layout and frame time a .txt input takes");
  convert->add_option("--fps", convert_opt->fps, "Frame rate of a .txt input (overrides the template's)")
      ->check(stylecast::cli::positive());
  convert->callback([convert_opt] { run_convert(*convert_opt); });

  auto positions_opt = std::make_shared<PositionsOptions>();
  CLI::App* positions = bvh->add_subcommand(
      "positions", "Print the world position of every joint (forward kinematics, the file's units) per frame");
  positions->add_option("FILE", positions_opt->file, "BVH file")->required();
  positions->add_option("--frames", positions_opt->frames, "Frames a:b:step (b exclusive, default all)");
  positions->add_flag("--json", positions_opt->json,
                      "One JSON object: {file, unit, joints, frames: [{index, positions: [[x,y,z], ...]}]}");
  positions->callback([positions_opt] { run_positions(*positions_opt); });
}

}  // namespace stylecast::tools
