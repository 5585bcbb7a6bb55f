// The foot-contact term of adaptation (model/foot_contact.hpp) on a real walk: its linearised
// step errors are zero where the generation is the target, and follow forward kinematics when
// the generation moves off it.
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "stylecast/data/takes.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/foot_contact.hpp"
#include "stylecast/model/parameters.hpp"
#include "test_support.hpp"

namespace stylecast::model {
namespace {
namespace fs = std::filesystem;

/// The true horizontal slide (mm) of joint `j` from model row a to model row b.
Eigen::Vector2d true_slide(const ModelInfo& info, const Eigen::RowVectorXd& a, const Eigen::RowVectorXd& b, int j) {
  auto pos = [&](const Eigen::RowVectorXd& r) {
    const PoseSequence w = world_rows(info, PoseSequence(r), kinematics::CanonicalFrame{}, nullptr);
    return kinematics::forward_kinematics(info.skeleton, w.row(0).transpose());
  };
  const int up = info.skeleton.up_axis;
  const auto pa = pos(a), pb = pos(b);
  const double mm = kinematics::millimetres_per_unit(info.skeleton.length_unit);
  return mm * Eigen::Vector2d(pb(j, (up + 1) % 3) - pa(j, (up + 1) % 3), pb(j, (up + 2) % 3) - pa(j, (up + 2) % 3));
}

TEST(FootContactTerm, LinearisesTheFeetOfARealWalkAroundTheDemonstration) {
  const fs::path bandai = fs::path(STYLECAST_DATA_DIR) / "bandai2";
  const fs::path model_dir = fs::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  if (!fs::exists(bandai)) GTEST_SKIP() << bandai << " not found (Bandai-Namco data)";
  const ModelInfo info = read_model_info(model_dir);
  data::Take take;
  for (const auto& t : data::list_takes(bandai))
    if (t.label("content") == "walk" && t.label("style") == "normal") take = t;
  ASSERT_FALSE(take.path.empty());
  const PoseSequence demo = data::load_take(take).poses.topRows(60);
  const int H = 20, F = 30;
  std::vector<PoseSequence> rows;
  for (int s = 0; s + H + F <= demo.rows(); s += 5) rows.push_back(model_rows(info, demo.middleRows(s, H + F), H - 1, nullptr));

  EXPECT_TRUE(foot_contact_term(info, demo, rows, H, F, 0.0).empty()) << "weight 0: no term";
  const FootContactTerm term = foot_contact_term(info, demo, rows, H, F, 1.0);
  ASSERT_FALSE(term.empty()) << "a real walk plants its feet";
  const auto& dims = info.normalisation.dims;
  const int D = static_cast<int>(dims.size());
  auto modelled = [&](const Eigen::RowVectorXd& r) {
    Eigen::VectorXf v(D);
    for (int i = 0; i < D; ++i) v[i] = static_cast<float>(r[dims[i]]);
    return v;
  };
  // Which foot each term is (they are in skeleton order, but the test asks forward kinematics):
  // the one whose true step error the linearisation matches best.
  const std::vector<int> feet = foot_joints(info.skeleton);
  ASSERT_EQ(feet.size(), 4u) << "the Bandai skeleton's feet and toes";
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 1.0);
  double worst_exact = 0, worst_linear = 0, moved = 0;
  for (const PlantedFoot& pf : term.planted) {
    const PoseSequence& w = rows[static_cast<std::size_t>(pf.episode)];
    const Eigen::RowVectorXd y = w.row(H + pf.frame), y_prev = w.row(H + pf.frame - 1);
    auto linear = [&](const Eigen::RowVectorXd& g, const Eigen::RowVectorXd& g_prev) -> Eigen::Vector2d {
      Eigen::Vector2f s = pf.base + pf.now * modelled(g);
      if (pf.frame > 0) s -= pf.before * modelled(g_prev);
      return s.cast<double>();
    };
    worst_exact = std::max(worst_exact, linear(y, y_prev).norm());
    // Off the target by a small step of every modelled dim (the previous frame moves too,
    // unless it is the history's, which is not generated).
    Eigen::RowVectorXd g = y, g_prev = y_prev;
    for (int i = 0; i < D; ++i) {
      g[dims[i]] += 0.3 * info.normalisation.velocity_std[i] * noise(rng);
      if (pf.frame > 0) g_prev[dims[i]] += 0.3 * info.normalisation.velocity_std[i] * noise(rng);
    }
    double best = 1e9, truth_norm = 0;
    for (int j : feet) {
      const Eigen::Vector2d truth = true_slide(info, g_prev, g, j) - true_slide(info, y_prev, y, j);
      const double e = (linear(g, g_prev) - truth).norm();
      if (e < best) best = e, truth_norm = truth.norm();
    }
    worst_linear = std::max(worst_linear, best);
    moved = std::max(moved, truth_norm);
  }
  EXPECT_LT(worst_exact, 1e-2) << "mm: at the target the generated feet step as the demonstration's";
  EXPECT_GT(moved, 1.0) << "mm: the step moves the feet";
  EXPECT_LT(worst_linear, 0.1 * moved) << "mm: to first order, forward kinematics";
}

}  // namespace
}  // namespace stylecast::model
