// The per-joint spread (runtime/spread.hpp) and its calibration file (spread.json).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "process_files.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/parameters.hpp"
#include "stylecast/runtime/eigen_policy.hpp"
#include "stylecast/runtime/spread.hpp"

namespace stylecast::runtime {
namespace {

kinematics::JointPositions positions(std::initializer_list<double> xyz) {
  kinematics::JointPositions p(static_cast<Eigen::Index>(xyz.size() / 3), 3);
  auto it = xyz.begin();
  for (Eigen::Index j = 0; j < p.rows(); ++j)
    for (int a = 0; a < 3; ++a) p(j, a) = *it++;
  return p;
}

TEST(SampleSpread, IsTheRmsDistanceOfTheSamplesPerAxis) {
  // Frame 0: joint 0 exact, joint 1 off by 3 in one sample and 4 in the other; frame 1: 1 each.
  const std::vector<kinematics::JointPositions> published = {positions({0, 0, 0, 1, 1, 1}), positions({0, 0, 0, 0, 0, 0})};
  const std::vector<std::vector<kinematics::JointPositions>> samples = {
      {positions({0, 0, 0, 4, 1, 1}), positions({1, 0, 0, 0, 0, 1})},
      {positions({0, 0, 0, 1, 5, 1}), positions({0, -1, 0, 0, 1, 0})}};
  const Eigen::MatrixXd s = sample_spread(published, samples);
  ASSERT_EQ(s.rows(), 2);
  ASSERT_EQ(s.cols(), 2);
  EXPECT_DOUBLE_EQ(s(0, 0), 0.0);
  EXPECT_NEAR(s(0, 1), std::sqrt((9.0 + 16.0) / 2 / 3), 1e-12);
  EXPECT_NEAR(s(1, 0), std::sqrt(1.0 / 3), 1e-12);
  EXPECT_NEAR(s(1, 1), std::sqrt(1.0 / 3), 1e-12);
  EXPECT_THROW(sample_spread(published, {}), std::invalid_argument);
  EXPECT_THROW(sample_spread(published, {{published[0]}}), std::invalid_argument);
}

TEST(SpreadScale, IsTheCoverageQuantileAndAppliesPerLead) {
  std::vector<double> ratios;
  for (int i = 1; i <= 100; ++i) ratios.push_back(i / 100.0);
  EXPECT_DOUBLE_EQ(coverage_quantile(ratios, 0.95), 0.95);  // 95 of 100 at or below it
  EXPECT_DOUBLE_EQ(coverage_quantile(ratios, 0.951), 0.96);
  EXPECT_DOUBLE_EQ(coverage_quantile({}, 0.95), 0.0);
  model::SpreadCalibration c;
  c.frame_time_s = 0.1;
  c.scale = {1.0, 2.0, 4.0};
  EXPECT_DOUBLE_EQ(c.scale_at(0.1), 1.0);
  EXPECT_DOUBLE_EQ(c.scale_at(0.2), 2.0);
  EXPECT_DOUBLE_EQ(c.scale_at(0.26), 4.0);  // nearest calibrated frame
  EXPECT_DOUBLE_EQ(c.scale_at(5.0), 4.0);   // beyond the calibrated horizon: the last
  Eigen::MatrixXd s = Eigen::MatrixXd::Ones(4, 2);
  apply_spread_scale(s, c, 0.05);  // a stream at twice the rate: frames lead by 0.05, 0.1, ...
  EXPECT_DOUBLE_EQ(s(0, 0), 1.0);  // 0.05 s rounds to the first calibrated frame
  EXPECT_DOUBLE_EQ(s(1, 1), 1.0);
  EXPECT_DOUBLE_EQ(s(3, 0), 2.0);
}

TEST(SpreadCalibrationFile, RoundTripsAndRefusesWhatItCannotUse) {
  test::TempDir dir;
  EXPECT_THROW(
      {
        try {
          model::read_spread_calibration(dir.path(), 2);
        } catch (const InputError& e) {
          EXPECT_NE(std::string(e.what()).find("stylecast eval spread"), std::string::npos) << e.what();
          throw;
        }
      },
      InputError);
  model::SpreadCalibration c;
  c.latent_offsets = {Eigen::Vector2f(0.5f, -1.0f), Eigen::Vector2f(0.25f, 2.0f)};
  c.scale = {1.5, 2.5};
  c.frame_time_s = 1.0 / 30;
  c.fitted_on = "two takes";
  model::write_spread_calibration(dir.path(), c);
  const auto back = model::read_spread_calibration(dir.path(), 2);
  EXPECT_EQ(back.samples(), 2);
  EXPECT_EQ(back.latent_offsets[1], c.latent_offsets[1]);
  EXPECT_EQ(back.scale, c.scale);
  EXPECT_DOUBLE_EQ(back.frame_time_s, c.frame_time_s);
  EXPECT_EQ(back.fitted_on, "two takes");
  EXPECT_THROW(model::read_spread_calibration(dir.path(), 3), InputError);  // another latent size
  c.scale = {1.0, -1.0};
  model::write_spread_calibration(dir.path(), c);
  EXPECT_THROW(model::read_spread_calibration(dir.path(), 2), InputError);
  std::ofstream(dir / "spread.json") << "{\"format\": \"stylecast-spread\"";
  EXPECT_THROW(model::read_spread_calibration(dir.path(), 2), InputError);
}

TEST(EigenPosterior, ItsMeanIsTheLatentAndSamplesOfOneStateBatchAsAlone) {
  const auto dir = std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / "bandai-locomotion";
  if (!std::filesystem::exists(dir / "weights.bin")) GTEST_SKIP() << dir << " not found";
  const auto model = model::load_model_parameters(dir);
  const auto p = make_eigen_predictor(model, "m");
  const auto& info = model.info;
  kinematics::PoseSequence motion = kinematics::PoseSequence::Zero(70, info.pose_dim());
  const auto& n = info.normalisation;
  for (int f = 0; f < motion.rows(); ++f)
    for (std::size_t i = 0; i < n.dims.size(); ++i)
      if (n.dims[i] < info.pose_dim()) motion(f, n.dims[i]) = n.mean[i] + 0.5 * std::sin(0.2 * f + i) * n.std[i];
  const StylePosterior q = p->encode_posterior(motion);
  EXPECT_EQ(q.mean, p->encode_behavior(motion));
  ASSERT_EQ(q.stddev.size(), info.config.latent);
  EXPECT_TRUE(q.stddev.allFinite());
  EXPECT_GT(q.stddev.minCoeff(), 0.0f);
  // The node rolls a subject out under its b and its samples' in one batch, the state repeated.
  auto state = p->new_state();
  for (int f = 0; f < motion.rows(); ++f) p->observe(*state, motion.row(f).transpose());
  const Eigen::VectorXf b2 = q.mean + 3 * q.stddev;
  std::vector<PoseSequence> batch;
  p->rollout_batch({state.get(), state.get()}, {&q.mean, &b2}, 12, batch);
  ASSERT_EQ(batch.size(), 2u);
  // To float rounding: a batch of two goes through BLAS's sgemm, one column through sgemv,
  // which sum in another order (1e-5 of a root position in cm after 12 frames).
  EXPECT_LE((batch[0] - p->rollout(*state, q.mean, 12)).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LE((batch[1] - p->rollout(*state, b2, 12)).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_GT((batch[1] - batch[0]).cwiseAbs().maxCoeff(), 1e-4) << "another b moves the window";
}

}  // namespace
}  // namespace stylecast::runtime
