// eval/take_eval.hpp on a synthetic take: a chain that walks along x at a constant speed while
// one joint turns, so every figure is known in closed form.
#include "stylecast/eval/take_eval.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "stylecast/common/error.hpp"

namespace stylecast::eval {
namespace {

using kinematics::PoseSequence;

// Y-up, cm: a fixed origin, hips (translation joint), a 50-cm spine.
kinematics::Skeleton chain() {
  kinematics::Skeleton s;
  s.joint_names = {"Root", "Hips", "Spine"};
  s.parents = {-1, 0, 1};
  s.offsets = {Eigen::Vector3d::Zero(), Eigen::Vector3d(0, 100, 0), Eigen::Vector3d(0, 50, 0)};
  s.end_sites.assign(3, std::nullopt);
  s.rotation_orders.assign(3, kinematics::EulerOrder::kZXY);
  s.translation_joint = 1;
  s.length_unit = "cm";
  return s;
}

constexpr double kFrameTime = 0.1;  // 10 fps: horizons of 100 / 200 / 500 ms are 1 / 2 / 5 frames

// n frames walking +1 cm a frame along x.
PoseSequence walk(int n) {
  PoseSequence poses = PoseSequence::Zero(n, kinematics::pose_dim(3));
  for (int f = 0; f < n; ++f) poses.row(f).head<3>() << f, 100, 0;
  return poses;
}

TakeEvalOptions options() {
  TakeEvalOptions o;
  o.horizons_ms = {100, 200, 500};
  o.history = 4;
  o.windows = 16;
  return o;
}

TEST(TakeEval, ZeroVelocityLagsByTheDistanceWalkedAndAPerfectPredictorScoresZero) {
  const std::vector<PoseSequence> takes = {walk(40)};
  // The truth, from the take itself: the window starts right after the history it is given.
  const Predictor perfect = [&](const PoseSequence& history, int frames) {
    const int start = static_cast<int>(std::lround(history(history.rows() - 1, 0))) + 1;
    return PoseSequence(takes[0].middleRows(start, frames));
  };
  const TakeEvalTable t =
      evaluate_takes(takes, chain(), kFrameTime, {{"perfect", perfect}, {"zero", zero_velocity_predictor()}}, options());
  ASSERT_EQ(t.methods.size(), 2u);
  EXPECT_EQ(t.windows, 16u);
  EXPECT_EQ(t.takes, 1u);
  for (const HorizonErrors& e : t.methods[0].horizons) {
    EXPECT_NEAR(e.mpjpe_mm, 0.0, 1e-9);
    EXPECT_NEAR(e.euler_rad, 0.0, 1e-9);
  }
  // Hips and spine (the fixed origin is left out) are both k cm behind after k frames.
  const auto& zero = t.methods[1].horizons;
  EXPECT_EQ(zero[0].frames, 1);
  EXPECT_EQ(zero[2].frames, 5);
  EXPECT_NEAR(zero[0].mpjpe_mm, 10.0, 1e-9);
  EXPECT_NEAR(zero[1].mpjpe_mm, 20.0, 1e-9);
  EXPECT_NEAR(zero[2].mpjpe_mm, 50.0, 1e-9);
  EXPECT_NEAR(zero[2].root_relative_mpjpe_mm, 0.0, 1e-9);  // the posture does not change
  EXPECT_NEAR(zero[2].euler_rad, 0.0, 1e-9);
}

TEST(TakeEval, EulerErrorIsTheAngleOfTheJointsRotationWrappedNotAFullTurn) {
  // The spine's joint (hips rotation is global orientation, not scored): a rotation about Z of
  // 179 degrees in the truth, -179 in the prediction: 2 degrees apart, not 358.
  PoseSequence take = walk(20);
  take.col(3 + 3 * 2 + 2).setConstant(179.0 * M_PI / 180.0);
  const Predictor turned = [](const PoseSequence& history, int frames) {
    PoseSequence p = history.bottomRows(1).replicate(frames, 1);
    p.col(3 + 3 * 2 + 2).setConstant(-179.0 * M_PI / 180.0);
    return p;
  };
  TakeEvalOptions o = options();
  o.windows = 0;  // every start
  o.all_stride = 1;
  const TakeEvalTable t = evaluate_takes({take}, chain(), kFrameTime, {{"turned", turned}}, o);
  EXPECT_EQ(t.windows, static_cast<std::size_t>(20 - 4 - 5 + 1));
  EXPECT_NEAR(t.methods[0].horizons[0].euler_rad, 2.0 * M_PI / 180.0, 1e-9);
}

TEST(TakeEval, TheDrawIsReproducibleAndTakesTooShortAreCountedOrRefused) {
  const std::vector<PoseSequence> takes = {walk(40), walk(6), walk(30)};
  const auto a = evaluate_takes(takes, chain(), kFrameTime, {{"zero", zero_velocity_predictor()}}, options());
  const auto b = evaluate_takes(takes, chain(), kFrameTime, {{"zero", zero_velocity_predictor()}}, options());
  EXPECT_EQ(a.skipped, 1u);
  EXPECT_EQ(a.takes, 2u);
  EXPECT_EQ(a.methods[0].horizons[2].mpjpe_mm, b.methods[0].horizons[2].mpjpe_mm);
  EXPECT_NE(to_json(a).find("\"mpjpe_mm\""), std::string::npos);
  EXPECT_NE(format_markdown(a).find("| zero | 10.0 20.0 50.0 |"), std::string::npos) << format_markdown(a);
  EXPECT_THROW(evaluate_takes({walk(6)}, chain(), kFrameTime, {{"zero", zero_velocity_predictor()}}, options()),
               InputError);
}

}  // namespace
}  // namespace stylecast::eval
