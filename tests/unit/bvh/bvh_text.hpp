#pragma once
// Builds BVH text for the tests independently of bvh::format, so the parser is never only
// checked against its own writer.
#include <Eigen/Core>
#include <cstdio>
#include <optional>
#include <random>
#include <string>
#include <vector>

namespace stylecast::test {

struct JointSpec {
  std::string name;
  int parent = -1;  // joints listed depth-first, parents before children
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();
  std::vector<std::string> channels;  // e.g. {"Xposition", "Zrotation"}
  std::optional<Eigen::Vector3d> end_site;
};

struct TextStyle {
  std::string indent = "\t";
  std::string newline = "\n";
  std::string separator = " ";
};

inline std::string fixed6(double v) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.6f", v);
  return buffer;
}

inline std::string make_bvh(const std::vector<JointSpec>& joints, const std::vector<std::vector<double>>& frames,
                            double frame_time = 1.0 / 30.0, const TextStyle& style = {}) {
  std::string out = "HIERARCHY" + style.newline;
  const std::string& nl = style.newline;
  auto indent = [&](int depth) {
    std::string s;
    for (int i = 0; i < depth; ++i) s += style.indent;
    return s;
  };
  auto vec = [&](const Eigen::Vector3d& v) {
    return fixed6(v[0]) + style.separator + fixed6(v[1]) + style.separator + fixed6(v[2]);
  };
  std::vector<int> depth(joints.size(), 0);
  for (std::size_t j = 0; j < joints.size(); ++j) {
    if (joints[j].parent >= 0) depth[j] = depth[static_cast<std::size_t>(joints[j].parent)] + 1;
    // Close the joints that are not ancestors of j.
    if (j > 0) {
      int open = static_cast<int>(j) - 1;
      while (open != joints[j].parent) {
        const auto o = static_cast<std::size_t>(open);
        if (joints[o].end_site) {
          out += indent(depth[o] + 1) + "End Site" + nl + indent(depth[o] + 1) + "{" + nl + indent(depth[o] + 2) +
                 "OFFSET" + style.separator + vec(*joints[o].end_site) + nl + indent(depth[o] + 1) + "}" + nl;
        }
        out += indent(depth[o]) + "}" + nl;
        open = joints[o].parent;
      }
    }
    const int d = depth[j];
    out += indent(d) + (joints[j].parent < 0 ? "ROOT " : "JOINT ") + joints[j].name + nl;
    out += indent(d) + "{" + nl;
    out += indent(d + 1) + "OFFSET" + style.separator + vec(joints[j].offset) + nl;
    out += indent(d + 1) + "CHANNELS" + style.separator + std::to_string(joints[j].channels.size());
    for (const auto& c : joints[j].channels) out += style.separator + c;
    out += nl;
  }
  for (int open = static_cast<int>(joints.size()) - 1; open >= 0;
       open = joints[static_cast<std::size_t>(open)].parent) {
    const auto o = static_cast<std::size_t>(open);
    if (joints[o].end_site) {
      out += indent(depth[o] + 1) + "End Site" + nl + indent(depth[o] + 1) + "{" + nl + indent(depth[o] + 2) +
             "OFFSET" + style.separator + vec(*joints[o].end_site) + nl + indent(depth[o] + 1) + "}" + nl;
    }
    out += indent(depth[o]) + "}" + nl;
  }
  out += "MOTION" + nl + "Frames:" + style.separator + std::to_string(frames.size()) + nl;
  out += "Frame Time:" + style.separator + fixed6(frame_time) + nl;
  for (const auto& frame : frames) {
    for (std::size_t c = 0; c < frame.size(); ++c) out += (c ? style.separator : "") + fixed6(frame[c]);
    out += nl;
  }
  return out;
}

/// Channel values with at most 6 decimals (exact in the text), angles within +-170 degrees.
inline std::vector<std::vector<double>> random_frames(const std::vector<JointSpec>& joints, int count,
                                                      unsigned seed = 7) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> angle(-170000, 170000);
  std::uniform_int_distribution<int> position(-200000, 200000);
  std::vector<std::vector<double>> frames(static_cast<std::size_t>(count));
  for (auto& frame : frames)
    for (const auto& joint : joints)
      for (const auto& c : joint.channels)
        frame.push_back((c.find("rotation") != std::string::npos ? angle(rng) : position(rng)) / 1000.0);
  return frames;
}

inline std::vector<std::string> six_channels(const std::string& rotation_order) {
  std::vector<std::string> c = {"Xposition", "Yposition", "Zposition"};
  for (const char axis : rotation_order) c.push_back(std::string(1, axis) + "rotation");
  return c;
}

inline std::vector<std::string> three_channels(const std::string& rotation_order) {
  std::vector<std::string> c;
  for (const char axis : rotation_order) c.push_back(std::string(1, axis) + "rotation");
  return c;
}

/// A small humanoid: root, spine chain with a head End Site, two 3-joint legs.
inline std::vector<JointSpec> small_humanoid(const std::string& order = "ZXY") {
  return {
      {"Hips", -1, {0, 90, 0}, six_channels(order), std::nullopt},
      {"Spine", 0, {0, 10, 0}, three_channels(order), std::nullopt},
      {"Head", 1, {0, 50, 2}, three_channels(order), Eigen::Vector3d(0, 15, 0)},
      {"LeftUpLeg", 0, {9, -5, 0}, three_channels(order), std::nullopt},
      {"LeftLeg", 3, {0, -42, 0}, three_channels(order), std::nullopt},
      {"LeftFoot", 4, {0, -40, 0}, three_channels(order), Eigen::Vector3d(0, -3, 12)},
      {"RightUpLeg", 0, {-9, -5, 0}, three_channels(order), std::nullopt},
      {"RightLeg", 6, {0, -42, 0}, three_channels(order), std::nullopt},
      {"RightFoot", 7, {0, -40, 0}, three_channels(order), Eigen::Vector3d(0, -3, 12)},
  };
}

}  // namespace stylecast::test
