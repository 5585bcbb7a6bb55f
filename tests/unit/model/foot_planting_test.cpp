// Foot planting (model/foot_planting.hpp) on a real walk: a slide added to the walk's root is
// taken out again where the feet are down, and nothing but the horizontal translation moves.
#include <gtest/gtest.h>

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

TEST(FootPlanter, TakesASlideOutOfARealWalkAndMovesNothingButTheRoot) {
  if (!fs::exists(fs::path(STYLECAST_DATA_DIR) / "bandai2")) GTEST_SKIP() << "Bandai-Namco data not found";
  const Walk w = real_walk();
  ASSERT_EQ(w.poses.rows(), 60);
  ASSERT_EQ(w.info.config.foot_planting_mm, ModelConfig::kDefaultFootPlantingMm) << "the shipped model reads the default";
  const auto& s = w.info.skeleton;
  const int up = s.up_axis, fwd = (up + 1) % 3, t = kinematics::translation_index();
  const double mm = kinematics::millimetres_per_unit(s.length_unit);

  // The walk with its root sliding 4 mm a frame further along one horizontal axis.
  PoseSequence sliding = w.poses;
  for (Eigen::Index f = 0; f < sliding.rows(); ++f) sliding(f, t + fwd) += 4.0 / mm * static_cast<double>(f);
  PoseSequence planted = sliding, planted_real = w.poses;
  FootPlanter planter(w.info);
  ASSERT_TRUE(planter.active());
  planter.plant(planted);
  planter.plant(planted_real);

  // Nothing but the horizontal translation changes, and the first frame not at all.
  EXPECT_EQ(planted.row(0), sliding.row(0));
  EXPECT_EQ(planted.col(t + up), sliding.col(t + up));
  EXPECT_EQ(planted.rightCols(planted.cols() - 3), sliding.rightCols(sliding.cols() - 3));

  // The slide is gone: the planted walk's root ends where the planted real walk's does, not
  // 4 x 59 mm ahead of it, and the feet barely travel while they are down.
  const double slide_mm = 4.0 * 59;
  const double apart_mm = (planted.row(59).segment<3>(t) - planted_real.row(59).segment<3>(t)).norm() * mm;
  EXPECT_LT(apart_mm, 0.2 * slide_mm) << "mm (frames where no foot is down and slow keep the slide)";
  const double before = slow_low_travel(w.info, sliding, 20), after = slow_low_travel(w.info, planted, 20);
  EXPECT_GT(before, 300.0) << "mm: the sliding walk's feet slide while down";
  EXPECT_LT(after, 0.5 * before);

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
