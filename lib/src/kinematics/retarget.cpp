#include "stylecast/kinematics/retarget.hpp"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cctype>
#include <optional>
#include <utility>

#include "stylecast/common/error.hpp"
#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::kinematics {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(), [](unsigned char c) { return std::tolower(c); });
  return out;
}

bool ends_with(const std::string& s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}
bool starts_with(const std::string& s, std::string_view prefix) { return s.rfind(prefix, 0) == 0; }

// The words of the conventions, sides and separators removed, and what they mean.
// Sided-only words ("hip" of a side is a thigh; "hip" alone is the hips) come first.
const char* part_of(const std::string& word, bool sided) {
  struct Entry {
    const char* word;
    const char* part;
  };
  static const Entry sided_words[] = {{"hip", "thigh"}, {"hipjoint", ""}};
  static const Entry words[] = {
      {"hips", "hips"},          {"hip", "hips"},           {"pelvis", "hips"},       {"spine", "spine"},
      {"ab", "spine"},           {"abdomen", "spine"},      {"lowerback", "spine"},   {"spine1", "chest"},
      {"chest", "chest"},        {"upperchest", "chest"},   {"thorax", "chest"},      {"spine2", "chest"},
      {"neck", "neck"},          {"neck1", "neck"},         {"head", "head"},         {"shoulder", "shoulder"},
      {"clavicle", "shoulder"},  {"collar", "shoulder"},    {"arm", "upper_arm"},     {"upperarm", "upper_arm"},
      {"uparm", "upper_arm"},    {"uarm", "upper_arm"},     {"humerus", "upper_arm"}, {"forearm", "forearm"},
      {"lowerarm", "forearm"},   {"farm", "forearm"},       {"elbow", "forearm"},     {"hand", "hand"},
      {"wrist", "hand"},         {"upleg", "thigh"},        {"upperleg", "thigh"},    {"thigh", "thigh"},
      {"femur", "thigh"},        {"leg", "shin"},           {"lowerleg", "shin"},     {"shin", "shin"},
      {"knee", "shin"},          {"calf", "shin"},          {"foot", "foot"},         {"ankle", "foot"},
      {"toe", "toe"},            {"toes", "toe"},           {"toebase", "toe"},       {"ball", "toe"}};
  if (sided)
    for (const Entry& e : sided_words)
      if (word == e.word) return e.part;
  for (const Entry& e : words)
    if (word == e.word) return e.part;
  return "";
}

}  // namespace

JointMeaning joint_meaning(std::string_view raw) {
  // Namespaces: "mixamorig:LeftArm", "Armature|Hips".
  std::string name(raw);
  if (const auto cut = name.find_last_of(":|"); cut != std::string::npos) name = name.substr(cut + 1);
  JointMeaning m;
  std::string l = lower(name);
  auto take_side = [&](JointMeaning::Side side, std::size_t at, std::size_t length) {
    m.side = side;
    l.erase(at, length);
  };
  if (const auto at = l.find("left"); at != std::string::npos) {
    take_side(JointMeaning::Side::kLeft, at, 4);
  } else if (const auto at2 = l.find("right"); at2 != std::string::npos) {
    take_side(JointMeaning::Side::kRight, at2, 5);
  } else {
    for (const char* sep : {".", "_", "-", " "}) {
      if (ends_with(l, std::string(sep) + "l")) take_side(JointMeaning::Side::kLeft, l.size() - 2, 2);
      else if (ends_with(l, std::string(sep) + "r")) take_side(JointMeaning::Side::kRight, l.size() - 2, 2);
      else if (starts_with(l, std::string("l") + sep)) take_side(JointMeaning::Side::kLeft, 0, 2);
      else if (starts_with(l, std::string("r") + sep)) take_side(JointMeaning::Side::kRight, 0, 2);
      if (m.side != JointMeaning::Side::kCentre) break;
    }
    // OptiTrack/Motive: "LThigh", "RShin", "LFArm": a capital L or R before a capital, when the
    // rest is a part's word.
    if (m.side == JointMeaning::Side::kCentre && name.size() > 2 && (name[0] == 'L' || name[0] == 'R') &&
        std::isupper(static_cast<unsigned char>(name[1])) && *part_of(lower(name.substr(1)), true) != '\0') {
      take_side(name[0] == 'L' ? JointMeaning::Side::kLeft : JointMeaning::Side::kRight, 0, 1);
    }
  }
  std::string word;
  for (char c : l)
    if (c != '.' && c != '_' && c != '-' && c != ' ') word += c;
  m.part = part_of(word, m.side != JointMeaning::Side::kCentre);
  return m;
}

JointMap match_joints(const Skeleton& source, const Skeleton& target, const std::map<std::string, std::string>& overrides) {
  JointMap map;
  map.source_of.assign(target.joint_count(), -1);
  std::vector<bool> used(source.joint_count(), false);
  std::vector<bool> decided(target.joint_count(), false);
  for (const auto& [target_name, source_name] : overrides) {
    const int t = target.find(target_name);
    if (t < 0) throw InputError("joint map", "'" + target_name + "' is not a joint of the target skeleton");
    decided[t] = true;
    if (source_name.empty()) continue;
    const int s = source.find(source_name);
    if (s < 0) throw InputError("joint map", "'" + source_name + "' is not a joint of the source skeleton");
    map.source_of[t] = s;
    used[s] = true;
  }
  // The same name, ignoring case.
  for (int t = 0; t < target.joint_count(); ++t) {
    if (decided[t]) continue;
    for (int s = 0; s < source.joint_count(); ++s)
      if (!used[s] && lower(source.joint_names[s]) == lower(target.joint_names[t])) {
        map.source_of[t] = s;
        used[s] = decided[t] = true;
        break;
      }
  }
  // The same meaning; the first source joint of it (in the tree's order) when several have it.
  std::vector<JointMeaning> source_meaning;
  for (const std::string& n : source.joint_names) source_meaning.push_back(joint_meaning(n));
  for (int t = 0; t < target.joint_count(); ++t) {
    if (decided[t]) continue;
    const JointMeaning want = joint_meaning(target.joint_names[t]);
    if (want.part.empty()) continue;
    for (int s = 0; s < source.joint_count(); ++s)
      if (!used[s] && source_meaning[s].part == want.part && source_meaning[s].side == want.side) {
        map.source_of[t] = s;
        used[s] = true;
        break;
      }
  }
  return map;
}

std::string JointMap::describe(const Skeleton& source, const Skeleton& target) const {
  std::string out;
  for (int t = 0; t < target.joint_count(); ++t)
    if (source_of[t] >= 0) out += (out.empty() ? "" : ", ") + target.joint_names[t] + " <- " + source.joint_names[source_of[t]];
  const std::vector<std::string> missing = unmapped(target);
  if (!missing.empty()) {
    out += "; unmapped (rest or the model's mean):";
    for (const std::string& n : missing) out += " " + n;
  }
  return out;
}

std::vector<std::string> JointMap::unmapped(const Skeleton& target) const {
  std::vector<std::string> out;
  for (int t = 0; t < target.joint_count(); ++t)
    if (source_of[t] < 0) out.push_back(target.joint_names[t]);
  return out;
}

Eigen::VectorXd interpolate_pose(const Eigen::VectorXd& from, const Eigen::VectorXd& to, double t) {
  Eigen::VectorXd out(from.size());
  out.head<3>() = (1 - t) * from.head<3>() + t * to.head<3>();
  for (Eigen::Index i = 3; i + 3 <= from.size(); i += 3) {
    const Eigen::Quaterniond a = expmap_to_quaternion(from.segment<3>(i));
    const Eigen::Quaterniond b = expmap_to_quaternion(to.segment<3>(i));
    out.segment<3>(i) = quaternion_to_expmap(a.slerp(t, b));  // Eigen's slerp: the short way
  }
  return out;
}

PoseSequence sample_poses(const PoseSequence& poses, double frame_time_s, double first_s, double step_s, Eigen::Index n) {
  if (!(frame_time_s > 0) || !(step_s > 0)) throw std::invalid_argument("sample_poses: frame times must be positive");
  if (poses.rows() == 0) throw std::invalid_argument("sample_poses: no frames to sample from");
  PoseSequence out(std::max<Eigen::Index>(n, 0), poses.cols());
  const Eigen::Index last = poses.rows() - 1;
  for (Eigen::Index k = 0; k < out.rows(); ++k) {
    const double u = std::clamp((first_s + static_cast<double>(k) * step_s) / frame_time_s, 0.0, static_cast<double>(last));
    const auto i = std::min<Eigen::Index>(static_cast<Eigen::Index>(std::floor(u + 1e-9)), last);
    const Eigen::Index j = std::min<Eigen::Index>(i + 1, last);
    const double a = std::clamp(u - static_cast<double>(i), 0.0, 1.0);
    if (a == 0.0 || i == j)
      out.row(k) = poses.row(i);
    else
      out.row(k) = interpolate_pose(poses.row(i).transpose(), poses.row(j).transpose(), a).transpose();
  }
  return out;
}

PoseSequence resample(const PoseSequence& poses, double from_frame_time_s, double to_frame_time_s) {
  if (!(from_frame_time_s > 0) || !(to_frame_time_s > 0)) throw std::invalid_argument("resample: frame times must be positive");
  if (poses.rows() == 0) return poses;
  const double span = static_cast<double>(poses.rows() - 1) * from_frame_time_s;
  const auto n = static_cast<Eigen::Index>(std::floor(span / to_frame_time_s + 1e-9)) + 1;
  return sample_poses(poses, from_frame_time_s, 0.0, to_frame_time_s, n);
}

bool same_frame_rate(double a_s, double b_s) { return std::abs(a_s - b_s) <= 1e-3 * std::max(std::abs(a_s), std::abs(b_s)); }

std::string resampling_note(double from_frame_time_s, double model_frame_time_s) {
  char text[96];
  std::snprintf(text, sizeof text, "%.4g fps resampled to the model's %.4g fps", 1.0 / from_frame_time_s,
                1.0 / model_frame_time_s);
  return text;
}

PoseSequence continue_at_rate(const Eigen::VectorXd& newest, const PoseSequence& predicted, double model_frame_time_s,
                              double offset_s, double frame_time_s, Eigen::Index max_frames) {
  if (!(frame_time_s > 0)) throw std::invalid_argument("continue_at_rate: frame times must be positive");
  PoseSequence from_newest(predicted.rows() + 1, newest.size());
  from_newest.row(0) = newest.transpose();
  from_newest.bottomRows(predicted.rows()) = predicted;
  const double span = static_cast<double>(predicted.rows()) * model_frame_time_s - offset_s;
  auto n = static_cast<Eigen::Index>(std::floor(span / frame_time_s + 1e-6));
  if (max_frames >= 0) n = std::min(n, max_frames);
  return sample_poses(from_newest, model_frame_time_s, offset_s + frame_time_s, frame_time_s, n);
}

bool same_body(const Skeleton& a, const Skeleton& b) {
  if (a.joint_names != b.joint_names || a.parents != b.parents || a.translation_joint != b.translation_joint ||
      a.up_axis != b.up_axis || a.length_unit != b.length_unit)
    return false;
  for (int j = 0; j < a.joint_count(); ++j)
    if (j != a.translation_joint && (a.offsets[j] - b.offsets[j]).norm() > 1e-4 * (1.0 + a.offsets[j].norm())) return false;
  return true;
}

Eigen::Matrix3d up_axis_change(int from_up, int to_up) {
  Eigen::Matrix3d x90;  // Y up -> Z up: (x, y, z) -> (x, -z, y)
  x90 << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  if (from_up == to_up) return Eigen::Matrix3d::Identity();
  if (from_up == 1 && to_up == 2) return x90;
  if (from_up == 2 && to_up == 1) return x90.transpose();
  throw std::invalid_argument("up axes other than Y (1) and Z (2) are not supported");
}

namespace {

// World positions at rest: no rotation, the translation joint at its parent's origin (its
// offset is where a take starts, not a bone).
JointPositions rest_positions(const Skeleton& s) {
  return forward_kinematics(s, Eigen::VectorXd::Zero(pose_dim(s.joint_count())));
}

bool below(const Skeleton& s, int j, int ancestor) {
  while (j > ancestor) j = s.parents[j];
  return j == ancestor;
}

// Height of the translation joint above the lowest joint that moves with it, at rest, along
// the up axis: the leg's length, whatever the take's start.
double rest_hip_height(const Skeleton& s) {
  const JointPositions p = rest_positions(s);
  const int up = s.up_axis == 2 ? 2 : 1;
  double lowest = p(s.translation_joint, up);
  for (int j = 0; j < s.joint_count(); ++j)
    if (below(s, j, s.translation_joint)) lowest = std::min(lowest, p(j, up));
  return p(s.translation_joint, up) - lowest;
}

}  // namespace

Retargeter::Retargeter(const Skeleton& source, const Skeleton& target, JointMap map, Eigen::VectorXd fill)
    : source_(source), target_(target), map_(std::move(map)), fill_(std::move(fill)) {
  source_.validate();
  target_.validate();
  if (static_cast<int>(map_.source_of.size()) != target_.joint_count())
    throw std::invalid_argument("Retargeter: the joint map is not of the target skeleton");
  if (fill_.size() == 0) fill_ = Eigen::VectorXd::Zero(3 * target_.joint_count());
  if (fill_.size() != 3 * target_.joint_count()) throw std::invalid_argument("Retargeter: fill of the wrong size");
  const std::vector<std::string> missing = map_.unmapped(target_);
  int mapped = target_.joint_count() - static_cast<int>(missing.size());
  if (map_.source_of[target_.translation_joint] < 0 || 2 * mapped < target_.joint_count()) {
    std::string names;
    for (const std::string& n : missing) names += " " + n;
    throw InputError("joint map", "the source skeleton cannot drive the target: " +
                                      std::string(map_.source_of[target_.translation_joint] < 0
                                                      ? "its translation joint '" + target_.joint_names[target_.translation_joint] + "' has no source; "
                                                      : "") +
                                      "unmapped:" + names + " (give them in a joint map: target name: source name)");
  }
  up_ = up_axis_change(source_.up_axis, target_.up_axis);
  const double hs = rest_hip_height(source_), ht = rest_hip_height(target_);
  path_scale_ = hs > 0 && ht > 0 ? ht / hs : 1.0;

  // Rest-bone alignment: for each mapped joint, the rotation that turns its rest subtree (the
  // vectors to every mapped joint below it) onto the source's rest subtree between the same
  // joints, in the least-squares sense (Kabsch): one bone fixes a direction, the others fix
  // the turn about it (which way a knee bends, where the hips face). One vector alone: the
  // shortest rotation onto it.
  // The fixed joints above the translation joint, and its own offset, are no bones: left alone.
  const JointPositions pt = rest_positions(target_), ps = rest_positions(source_);
  rest_.assign(target_.joint_count(), Eigen::Matrix3d::Identity());
  for (int t = 0; t < target_.joint_count(); ++t) {
    if (map_.source_of[t] < 0 || !below(target_, t, target_.translation_joint)) continue;
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    std::optional<std::pair<Eigen::Vector3d, Eigen::Vector3d>> first;
    int vectors = 0;
    for (int c = t + 1; c < target_.joint_count(); ++c) {
      if (!below(target_, c, t) || map_.source_of[c] < 0) continue;
      const Eigen::Vector3d dt = (pt.row(c) - pt.row(t)).transpose();
      const Eigen::Vector3d ds = up_ * (ps.row(map_.source_of[c]) - ps.row(map_.source_of[t])).transpose();
      if (dt.norm() < 1e-9 || ds.norm() < 1e-9) continue;
      if (!first) first.emplace(dt, ds);
      h += dt.normalized() * ds.normalized().transpose();
      ++vectors;
    }
    if (!first) continue;
    Eigen::Matrix3d r = Eigen::Quaterniond::FromTwoVectors(first->first, first->second).toRotationMatrix();
    if (vectors >= 2) {
      const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
      Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
      d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
      // Collinear vectors (a straight chain) leave the turn about them free: keep the shortest.
      if (svd.singularValues()(1) > 1e-6 * svd.singularValues()(0)) r = svd.matrixV() * d * svd.matrixU().transpose();
    }
    rest_[t] = r;
  }
}

Eigen::VectorXd Retargeter::apply_pose(const Eigen::Ref<const Eigen::VectorXd>& source_pose) const {
  const int js = source_.joint_count(), jt = target_.joint_count();
  if (source_pose.size() != pose_dim(js)) throw std::invalid_argument("Retargeter::apply: a pose of another skeleton");
  // The source's world orientations and positions.
  std::vector<Eigen::Matrix3d> gs(js);
  for (int j = 0; j < js; ++j) {
    const Eigen::Matrix3d local = expmap_to_matrix(source_pose.segment<3>(3 + 3 * j));
    gs[j] = source_.parents[j] < 0 ? local : Eigen::Matrix3d(gs[source_.parents[j]] * local);
  }
  const JointPositions ps = forward_kinematics(source_, source_pose);

  Eigen::VectorXd out = Eigen::VectorXd::Zero(pose_dim(jt));
  std::vector<Eigen::Matrix3d> gt(jt);
  std::vector<Eigen::Vector3d> pt(jt);
  for (int j = 0; j < jt; ++j) {
    const int p = target_.parents[j];
    const Eigen::Matrix3d parent_g = p < 0 ? Eigen::Matrix3d::Identity() : gt[p];
    const Eigen::Vector3d parent_p = p < 0 ? Eigen::Vector3d::Zero() : pt[p];
    const int s = map_.source_of[j];
    Eigen::Matrix3d local;
    if (s >= 0) {
      gt[j] = up_ * gs[s] * up_.transpose() * rest_[j];
      local = parent_g.transpose() * gt[j];
    } else {
      local = expmap_to_matrix(fill_.segment<3>(3 * j));
      gt[j] = parent_g * local;
    }
    out.segment<3>(3 + 3 * j) = matrix_to_expmap(local);
    if (j == target_.translation_joint) {
      pt[j] = path_scale_ * (up_ * ps.row(s).transpose());
      out.head<3>() = parent_g.transpose() * (pt[j] - parent_p);
    } else {
      pt[j] = parent_p + parent_g * target_.offsets[j];
    }
  }
  return out;
}

PoseSequence Retargeter::apply_poses(const PoseSequence& source_poses) const {
  PoseSequence out(source_poses.rows(), pose_dim(target_.joint_count()));
  for (Eigen::Index f = 0; f < source_poses.rows(); ++f)
    out.row(f) = apply_pose(source_poses.row(f).transpose()).transpose();
  return out;
}

JointMap Retargeter::inverse_map() const {
  JointMap inverse;
  inverse.source_of.assign(source_.joint_count(), -1);
  for (int t = 0; t < target_.joint_count(); ++t)
    if (map_.source_of[t] >= 0) inverse.source_of[map_.source_of[t]] = t;
  return inverse;
}

}  // namespace stylecast::kinematics
