// Foot planting (model/foot_planting.hpp) on a real walk: a slide added to the walk's root is
// taken out again where the feet are down, and nothing but the legs' rotations changes.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include "stylecast/data/takes.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/foot_contact.hpp"
#include "stylecast/model/foot_planting.hpp"
#include "stylecast/model/parameters.hpp"
#include "test_support.hpp"

namespace stylecast::model {
namespace {
namespace fs = std::filesystem;

struct Walk {
  ModelInfo info;
  PoseSequence poses;
};

Walk real_walk() {
  const fs::path bandai = fs::path(STYLECAST_DATA_DIR) / "bandai2";
  Walk w;
  w.info = read_model_info(fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion");
  for (const auto& t : data::list_takes(bandai))
    if (t.label("content") == "walk" && t.label("style") == "normal") {
      w.poses = data::load_take(t).poses.middleRows(30, 60);
      break;
    }
  return w;
}

/// Horizontal travel (mm) of the feet between frames where the foot is within 3 cm of its
/// lowest height in the clip in both, summed over those steps shorter than `below` mm.
double slow_low_travel(const ModelInfo& info, const PoseSequence& poses, double below) {
  const auto& s = info.skeleton;
  const int up = s.up_axis;
  const double mm = kinematics::millimetres_per_unit(s.length_unit);
  std::vector<kinematics::JointPositions> p;
  for (Eigen::Index f = 0; f < poses.rows(); ++f) p.push_back(kinematics::forward_kinematics(s, poses.row(f).transpose()));
  double travel = 0;
  for (int j : foot_joints(s)) {
    double lowest = 1e300;
    for (const auto& q : p) lowest = std::min(lowest, q(j, up));
    for (std::size_t f = 1; f < p.size(); ++f) {
      if (p[f](j, up) >= lowest + 30 / mm || p[f - 1](j, up) >= lowest + 30 / mm) continue;
      Eigen::RowVector3d d = p[f].row(j) - p[f - 1].row(j);
      d[up] = 0;
      if (d.norm() * mm < below) travel += d.norm() * mm;
    }
  }
  return travel;
}

/// The world positions of one joint over a clip.
Eigen::MatrixXd joint_path(const ModelInfo& info, const PoseSequence& poses, int joint) {
  Eigen::MatrixXd path(poses.rows(), 3);
  for (Eigen::Index f = 0; f < poses.rows(); ++f) path.row(f) = kinematics::forward_kinematics(info.skeleton, poses.row(f).transpose()).row(joint);
  return path;
}

TEST(FootPlanter, HoldsTheStanceFootOfARealWalkByTurningOnlyTheLegs) {
  if (!fs::exists(fs::path(STYLECAST_DATA_DIR) / "bandai2")) GTEST_SKIP() << "Bandai-Namco data not found";
  const Walk w = real_walk();
  ASSERT_EQ(w.poses.rows(), 60);
  ASSERT_EQ(w.info.config.foot_planting_mm, ModelConfig::kDefaultFootPlantingMm) << "the shipped model reads the default";
  const auto& s = w.info.skeleton;
  const int up = s.up_axis, fwd = (up + 1) % 3, t = kinematics::translation_index();
  const double mm = kinematics::millimetres_per_unit(s.length_unit);

  // The walk with its root sliding 4 mm a frame further along one horizontal axis: the
  // stance foot slides with it.
  PoseSequence sliding = w.poses;
  for (Eigen::Index f = 0; f < sliding.rows(); ++f) sliding(f, t + fwd) += 4.0 / mm * static_cast<double>(f);
  PoseSequence planted = sliding;
  FootPlanter planter(w.info);
  ASSERT_TRUE(planter.active());
  planter.plant(planted);

  // The body's path and every joint above the legs are as predicted; the first frame is not
  // touched at all; only hips, knees and ankles turn.
  const std::vector<int> feet = foot_joints(s);
  auto is_foot = [&](int j) { return std::find(feet.begin(), feet.end(), j) != feet.end(); };
  std::vector<bool> leg(s.joint_count(), false);
  for (int f : feet)
    if (!is_foot(s.parents[f])) leg[f] = leg[s.parents[f]] = leg[s.parents[s.parents[f]]] = true;  // ankle, knee, hip
  EXPECT_EQ(planted.row(0), sliding.row(0));
  EXPECT_EQ(planted.leftCols(3), sliding.leftCols(3));
  int turned = 0;
  for (int j = 0; j < s.joint_count(); ++j) {
    const auto r = kinematics::rotation_index(j);
    const bool same = planted.middleCols(r, 3) == sliding.middleCols(r, 3);
    if (!leg[j]) {
      EXPECT_TRUE(same) << s.joint_names[j] << " is not a leg joint";
    }
    turned += !same;
  }
  EXPECT_EQ(turned, 6) << "two hips, two knees and two ankles turn";

  // The feet barely travel while they are down; the toes keep their place under the ankle
  // (the foot keeps its world orientation).
  const double before = slow_low_travel(w.info, sliding, 20), after = slow_low_travel(w.info, planted, 20);
  EXPECT_GT(before, 300.0) << "mm: the sliding walk's feet slide while down";
  EXPECT_LT(after, 0.5 * before);
  for (int toe : feet) {
    const int ankle = s.parents[toe];
    if (!is_foot(ankle)) continue;  // an ankle, not a toe
    const Eigen::MatrixXd a0 = joint_path(w.info, sliding, ankle), a1 = joint_path(w.info, planted, ankle);
    const Eigen::MatrixXd t0 = joint_path(w.info, sliding, toe), t1 = joint_path(w.info, planted, toe);
    EXPECT_LT(((t1 - a1) - (t0 - a0)).cwiseAbs().maxCoeff() * mm, 1e-6) << s.joint_names[toe];
    // The correction is horizontal where the leg reaches its target: the ankle's height moves
    // by far less than its horizontal shift.
    const Eigen::VectorXd shift = (a1 - a0).col(fwd);
    EXPECT_LT((a1 - a0).col(up).cwiseAbs().maxCoeff(), 0.5 * shift.cwiseAbs().maxCoeff() + 1.0 / mm) << s.joint_names[ankle];
  }
}

TEST(FootPlanter, IsOffAtZeroAndForModelsThatHoldTheTranslation) {
  if (!fs::exists(fs::path(STYLECAST_DATA_DIR) / "bandai2")) GTEST_SKIP() << "Bandai-Namco data not found";
  const Walk w = real_walk();
  const int fwd = (w.info.skeleton.up_axis + 1) % 3, t = kinematics::translation_index();
  PoseSequence sliding = w.poses;
  for (Eigen::Index f = 0; f < sliding.rows(); ++f) sliding(f, t + fwd) += 0.4 * static_cast<double>(f);
  ASSERT_TRUE(FootPlanter(w.info).active());
  // Off (foot_planting_mm 0), and for a model that holds the translation: nothing changes.
  ModelInfo off = w.info;
  off.config.foot_planting_mm = 0;
  EXPECT_FALSE(FootPlanter(off).active());
  ModelInfo held = w.info;
  held.normalisation.dims.erase(std::remove(held.normalisation.dims.begin(), held.normalisation.dims.end(), t + fwd),
                                held.normalisation.dims.end());
  EXPECT_FALSE(FootPlanter(held).active());
  PoseSequence untouched = sliding;
  FootPlanter(off).plant(untouched);
  EXPECT_EQ(untouched, sliding);
}

}  // namespace
}  // namespace stylecast::model
