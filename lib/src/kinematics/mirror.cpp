#include "stylecast/kinematics/mirror.hpp"

#include <cctype>
#include <limits>
#include <stdexcept>
#include <utility>

namespace stylecast::kinematics {
namespace {

bool starts_with(const std::string& s, const std::string& p) { return s.compare(0, p.size(), p) == 0; }
bool ends_with(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}

}  // namespace

std::string counterpart_name(const std::string& name) {
  // Whole words first: "Left"/"Right" anywhere in the name, in any of the usual cases.
  for (const auto& [a, b] : {std::pair<std::string, std::string>{"Left", "Right"}, {"left", "right"}, {"LEFT", "RIGHT"}}) {
    for (const auto& [from, to] : {std::pair{a, b}, std::pair{b, a}}) {
      const auto at = name.find(from);
      if (at != std::string::npos) return name.substr(0, at) + to + name.substr(at + from.size());
    }
  }
  // Affixes: L_x / x_L / x.L (and lower case), then OptiTrack's LThigh (a side letter before a capital).
  for (const auto& [a, b] : {std::pair<std::string, std::string>{"L", "R"}, {"l", "r"}}) {
    for (const auto& [from, to] : {std::pair{a, b}, std::pair{b, a}}) {
      if (starts_with(name, from + "_")) return to + name.substr(from.size());
      for (const char* sep : {"_", "."})
        if (ends_with(name, sep + from)) return name.substr(0, name.size() - from.size()) + to;
    }
  }
  if (name.size() >= 2 && (name[0] == 'L' || name[0] == 'R') && std::isupper(static_cast<unsigned char>(name[1])) &&
      name.size() > 2 && std::islower(static_cast<unsigned char>(name[2])))
    return std::string(1, name[0] == 'L' ? 'R' : 'L') + name.substr(1);
  return "";
}

MirrorMap mirror_map(const Skeleton& skeleton) {
  MirrorMap map;
  const int J = skeleton.joint_count();
  map.counterpart.resize(static_cast<std::size_t>(J));
  int sided = 0;
  for (int j = 0; j < J; ++j) {
    const std::string other = counterpart_name(skeleton.joint_names[j]);
    if (other.empty()) {
      map.counterpart[j] = j;
      continue;
    }
    const int c = skeleton.find(other);
    if (c < 0)
      throw std::invalid_argument("mirror: joint " + skeleton.joint_names[j] + " has a side but no " + other +
                                  " to mirror it onto");
    map.counterpart[j] = c;
    ++sided;
  }
  if (sided == 0) throw std::invalid_argument("mirror: no joint name has a side (Left/Right, _L/_R, ...)");
  double best = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    if (axis == skeleton.up_axis) continue;
    double mismatch = 0;
    for (int j = 0; j < J; ++j) {
      Eigen::Vector3d reflected = skeleton.offsets[map.counterpart[j]];
      reflected[axis] = -reflected[axis];
      mismatch += (skeleton.offsets[j] - reflected).norm();
    }
    if (mismatch < best) {
      best = mismatch;
      map.lateral_axis = axis;
    }
  }
  return map;
}

PoseSequence mirrored(const MirrorMap& map, const PoseSequence& poses) {
  const int J = static_cast<int>(map.counterpart.size());
  if (poses.cols() != pose_dim(J))
    throw std::invalid_argument("mirror: poses have " + std::to_string(poses.cols()) + " values, the skeleton " +
                                std::to_string(pose_dim(J)));
  PoseSequence out(poses.rows(), poses.cols());
  const int lat = map.lateral_axis;
  for (Eigen::Index f = 0; f < poses.rows(); ++f) {
    for (int a = 0; a < 3; ++a) out(f, translation_index() + a) = a == lat ? -poses(f, a) : poses(f, a);
    for (int j = 0; j < J; ++j) {
      const int from = rotation_index(map.counterpart[j]), to = rotation_index(j);
      for (int a = 0; a < 3; ++a) out(f, to + a) = a == lat ? poses(f, from + a) : -poses(f, from + a);
    }
  }
  return out;
}

}  // namespace stylecast::kinematics
