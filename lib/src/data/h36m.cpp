// H3.6M vocabulary, skeleton and loading. SRNN windows: h36m_srnn.cpp; duplicates:
// h36m_duplicates.cpp.
#include <algorithm>
#include <array>
#include <optional>
#include <set>
#include <sstream>
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/data/pose_text.hpp"

namespace stylecast::data {
namespace {

std::string join_names(const std::vector<H36mTake>& takes) {
  std::string out;
  for (const H36mTake& t : takes) out += (out.empty() ? "" : " ") + t.name();
  return out;
}

void check_actions(const std::vector<std::string>& actions) {
  std::string unknown;
  for (const std::string& a : actions)
    if (!is_h36m_action(a)) unknown += (unknown.empty() ? "" : ", ") + a;
  if (unknown.empty()) return;
  std::string known;
  for (const std::string& a : h36m_actions()) known += (known.empty() ? "" : " ") + a;
  throw InputError("h36m", "unknown action(s): " + unknown + " (known: " + known + ")");
}

}  // namespace

const std::vector<std::string>& h36m_actions() {
  static const std::vector<std::string> actions = {
      "walking",   "eating",  "smoking",     "discussion",  "directions", "greeting",   "phoning",        "posing",
      "purchases", "sitting", "sittingdown", "takingphoto", "waiting",    "walkingdog", "walkingtogether"};
  return actions;
}

const std::vector<int>& h36m_train_subjects() {
  static const std::vector<int> subjects = {1, 6, 7, 8, 9, 11};
  return subjects;
}

const std::vector<int>& h36m_all_subjects() {
  static const std::vector<int> subjects = {1, 5, 6, 7, 8, 9, 11};
  return subjects;
}

bool is_h36m_action(const std::string& action) {
  const auto& all = h36m_actions();
  return std::find(all.begin(), all.end(), action) != all.end();
}

kinematics::Skeleton h36m_skeleton() {
  struct JointSpec {
    const char* name;
    int parent;
    double x, y, z;  // mm, parent frame
  };
  // Parents and offsets: the figures of the forward-kinematics code of Martinez et al.
  // 2017 (in turn from the SRNN release). Names: H3.6M's, with its repeated "Site" leaves
  // made unique.
  static constexpr std::array<JointSpec, kH36mJointCount> kJoints = {{
      {"Hips", -1, 0.0, 0.0, 0.0},
      {"RightUpLeg", 0, -132.948591, 0.0, 0.0},
      {"RightLeg", 1, 0.0, -442.894612, 0.0},
      {"RightFoot", 2, 0.0, -454.206447, 0.0},
      {"RightToeBase", 3, 0.0, 0.0, 162.767078},
      {"RightToeBase_Site", 4, 0.0, 0.0, 74.999437},
      {"LeftUpLeg", 0, 132.948826, 0.0, 0.0},
      {"LeftLeg", 6, 0.0, -442.894413, 0.0},
      {"LeftFoot", 7, 0.0, -454.206590, 0.0},
      {"LeftToeBase", 8, 0.0, 0.0, 162.767426},
      {"LeftToeBase_Site", 9, 0.0, 0.0, 74.999948},
      {"Spine", 0, 0.0, 0.1, 0.0},
      {"Spine1", 11, 0.0, 233.383263, 0.0},
      {"Neck", 12, 0.0, 257.077681, 0.0},
      {"Head", 13, 0.0, 121.134938, 0.0},
      {"Head_Site", 14, 0.0, 115.002227, 0.0},
      {"LeftShoulder", 12, 0.0, 257.077681, 0.0},
      {"LeftArm", 16, 0.0, 151.034226, 0.0},
      {"LeftForeArm", 17, 0.0, 278.882773, 0.0},
      {"LeftHand", 18, 0.0, 251.733451, 0.0},
      {"LeftHandThumb", 19, 0.0, 0.0, 0.0},
      {"LeftHandThumb_Site", 20, 0.0, 0.0, 99.999627},
      {"L_Wrist_End", 19, 0.0, 100.000188, 0.0},
      {"L_Wrist_End_Site", 22, 0.0, 0.0, 0.0},
      {"RightShoulder", 12, 0.0, 257.077681, 0.0},
      {"RightArm", 24, 0.0, 151.031437, 0.0},
      {"RightForeArm", 25, 0.0, 278.892924, 0.0},
      {"RightHand", 26, 0.0, 251.728680, 0.0},
      {"RightHandThumb", 27, 0.0, 0.0, 0.0},
      {"RightHandThumb_Site", 28, 0.0, 0.0, 99.999888},
      {"R_Wrist_End", 27, 0.0, 137.499922, 0.0},
      {"R_Wrist_End_Site", 30, 0.0, 0.0, 0.0},
  }};
  kinematics::Skeleton skeleton;
  for (const JointSpec& j : kJoints) {
    skeleton.joint_names.emplace_back(j.name);
    skeleton.parents.push_back(j.parent);
    skeleton.offsets.emplace_back(j.x, j.y, j.z);
  }
  skeleton.end_sites.assign(kH36mJointCount, std::nullopt);
  skeleton.rotation_orders.assign(kH36mJointCount, kinematics::EulerOrder::kZXY);
  skeleton.translation_joint = 0;
  skeleton.up_axis = 1;
  skeleton.length_unit = "mm";
  return skeleton;
}

kinematics::PoseSequence h36m_to_canonical(const kinematics::PoseSequence& h36m_poses) {
  if (h36m_poses.cols() != kH36mPoseDim)
    throw std::invalid_argument("h36m_to_canonical: poses have " + std::to_string(h36m_poses.cols()) +
                                " columns, expected 99");
  kinematics::PoseSequence out = h36m_poses;
  out.rightCols(kH36mPoseDim - 3) *= -1.0;  // expmap(-r) = expmap(r)^T
  return out;
}

kinematics::PoseSequence h36m_from_canonical(const kinematics::PoseSequence& canonical_poses) {
  return h36m_to_canonical(canonical_poses);
}

std::string H36mTake::name() const {
  return "S" + std::to_string(subject) + "/" + action + "_" + std::to_string(subaction);
}

std::filesystem::path resolve_h36m_dir(const std::filesystem::path& dir) {
  auto has_subjects = [](const std::filesystem::path& d) {
    std::error_code ec;
    for (int s : h36m_all_subjects())
      if (std::filesystem::is_directory(d / ("S" + std::to_string(s)), ec)) return true;
    return false;
  };
  if (has_subjects(dir)) return dir;
  if (has_subjects(dir / "h36m")) return dir / "h36m";
  throw InputError(dir.string(), "no Human3.6M data here (expected S1, S5, ... folders in it or in its h36m/)");
}

std::filesystem::path h36m_file(const std::filesystem::path& h36m_dir, const H36mTake& take) {
  return h36m_dir / ("S" + std::to_string(take.subject)) / (take.action + "_" + std::to_string(take.subaction) + ".txt");
}

kinematics::PoseSequence keep_even_frames(const kinematics::PoseSequence& poses) {
  const Eigen::Index n = (poses.rows() + 1) / 2;
  kinematics::PoseSequence even(n, poses.cols());
  for (Eigen::Index i = 0; i < n; ++i) even.row(i) = poses.row(2 * i);
  return even;
}

H36mSequence load_h36m_take(const std::filesystem::path& h36m_dir, const H36mTake& take, bool even_frames) {
  const std::filesystem::path path = h36m_file(h36m_dir, take);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path.string(), "no such file");
  H36mSequence sequence;
  sequence.take = take;
  sequence.poses = read_pose_text(path, kH36mPoseDim);
  if (even_frames) {
    sequence.poses = keep_even_frames(sequence.poses);
    sequence.frame_time_s = kH36mFrameTimeS;
  } else {
    sequence.frame_time_s = kH36mFileFrameTimeS;
  }
  return sequence;
}

std::string H36mLoadReport::summary() const {
  std::ostringstream os;
  os << "loaded " << sequences.size() << (sequences.size() == 1 ? " take" : " takes");
  if (!missing.empty()) os << "; missing (skipped): " << join_names(missing);
  if (!dropped_duplicates.empty()) {
    os << "; dropped as identical to held-out files:";
    for (const H36mDroppedDuplicate& d : dropped_duplicates)
      os << " " << d.dropped.name() << " (= " << d.identical.name() << ")";
  }
  return os.str();
}

H36mLoadReport load_h36m(const std::filesystem::path& h36m_dir, const H36mSelection& selection,
                         const H36mLoadOptions& options) {
  check_actions(selection.actions);
  const std::filesystem::path dir = resolve_h36m_dir(h36m_dir);
  const std::vector<std::string>& actions = selection.actions.empty() ? h36m_actions() : selection.actions;

  H36mLoadReport report;
  std::vector<H36mTake> present;
  for (int subject : selection.subjects)
    for (const std::string& action : actions)
      for (int subaction : selection.subactions) {
        H36mTake take{subject, action, subaction};
        std::error_code ec;
        if (std::filesystem::is_regular_file(h36m_file(dir, take), ec))
          present.push_back(std::move(take));
        else
          report.missing.push_back(std::move(take));
      }
  if (!options.skip_missing && !report.missing.empty())
    throw InputError(dir.string(), "missing " + std::to_string(report.missing.size()) +
                                       " file(s): " + join_names(report.missing));

  if (!options.drop_duplicates_of_subjects.empty()) {
    // Compare the selection with the held-out subjects' files only: duplicates inside the
    // selection itself are not a leak.
    std::set<int> held_out(options.drop_duplicates_of_subjects.begin(), options.drop_duplicates_of_subjects.end());
    for (int s : selection.subjects) held_out.erase(s);
    std::vector<int> subjects(selection.subjects);
    subjects.insert(subjects.end(), held_out.begin(), held_out.end());
    const auto groups = find_h36m_duplicates(dir, subjects);
    std::vector<H36mTake> kept;
    for (const H36mTake& take : present) {
      std::optional<H36mTake> twin;
      for (const auto& group : groups) {
        if (std::find(group.begin(), group.end(), take) == group.end()) continue;
        for (const H36mTake& other : group)
          if (held_out.count(other.subject)) {
            twin = other;
            break;
          }
      }
      if (twin)
        report.dropped_duplicates.push_back({take, *twin});
      else
        kept.push_back(take);
    }
    present = std::move(kept);
  }

  report.sequences.reserve(present.size());
  for (const H36mTake& take : present) report.sequences.push_back(load_h36m_take(dir, take, options.even_frames));
  return report;
}

H36mLoadReport load_h36m_train(const std::filesystem::path& h36m_dir, const std::vector<std::string>& actions,
                               bool leak_free) {
  H36mSelection selection;
  selection.subjects = h36m_train_subjects();
  selection.actions = actions;
  H36mLoadOptions options;
  if (leak_free) options.drop_duplicates_of_subjects = {kH36mTestSubject};
  return load_h36m(h36m_dir, selection, options);
}

H36mLoadReport load_h36m_test(const std::filesystem::path& h36m_dir, const std::vector<std::string>& actions) {
  H36mSelection selection;
  selection.subjects = {kH36mTestSubject};
  selection.actions = actions;
  return load_h36m(h36m_dir, selection);
}

}  // namespace stylecast::data
