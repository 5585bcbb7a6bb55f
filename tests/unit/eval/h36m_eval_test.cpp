#include "stylecast/eval/h36m_eval.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"
#include "test_support.hpp"

namespace stylecast::eval {
namespace {

using kinematics::PoseSequence;

PoseSequence random_poses(int frames, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  PoseSequence p(frames, 99);
  for (Eigen::Index i = 0; i < p.size(); ++i) p.data()[i] = u(gen);
  return p;
}

TEST(EulerError, IdenticalSequencesHaveZeroError) {
  const PoseSequence gt = random_poses(25, 1);
  const Eigen::VectorXd sut = h36m_euler_error(gt, gt);
  ASSERT_EQ(sut.size(), 25);
  EXPECT_EIGEN_NEAR(sut, Eigen::VectorXd::Zero(25), 0.0);
}

TEST(EulerError, GlobalTranslationAndRotationAreNotScored) {
  const PoseSequence gt = random_poses(25, 2);
  PoseSequence pred = gt;
  pred.leftCols(6).setRandom();
  EXPECT_EIGEN_NEAR(h36m_euler_error(pred, gt), Eigen::VectorXd::Zero(25), 0.0);
  const PoseSequence euler = h36m_euler_angles(gt);
  EXPECT_EIGEN_NEAR(euler.leftCols(6), PoseSequence::Zero(25, 6), 0.0);
}

TEST(EulerError, SingleAxisRotationGivesTheAngleDifference) {
  // Joint 1 turns about X by a_f; rotmat2euler of Rx(a) is (-a, 0, 0), so a constant
  // prediction a0 is off by |a_f - a0| in one kept dimension.
  PoseSequence gt = PoseSequence::Zero(25, 99);
  for (int f = 0; f < 25; ++f) gt(f, 6) = 0.1 + 0.02 * f;
  PoseSequence pred = PoseSequence::Zero(25, 99);
  pred.col(6).setConstant(0.1);
  const Eigen::VectorXd sut = h36m_euler_error(pred, gt);
  for (int f = 0; f < 25; ++f) EXPECT_NEAR(sut[f], 0.02 * f, 1e-12) << f;
}

TEST(EulerError, DimensionsThatBarelyMoveInTheGroundTruthAreIgnored) {
  PoseSequence gt = PoseSequence::Zero(25, 99);
  for (int f = 0; f < 25; ++f) gt(f, 9) = 0.3 + 1e-6 * f;  // std ~ 7e-6 < 1e-4
  PoseSequence pred = gt;
  pred.col(9).setConstant(2.0);  // far off, but in an ignored dimension
  EXPECT_EIGEN_NEAR(h36m_euler_error(pred, gt), Eigen::VectorXd::Zero(25), 0.0);
}

TEST(EulerError, ShapeMismatchIsRejected) {
  EXPECT_THROW(h36m_euler_error(random_poses(24, 1), random_poses(25, 1)), std::invalid_argument);
  EXPECT_THROW(h36m_euler_error(PoseSequence::Zero(25, 69), PoseSequence::Zero(25, 69)), std::invalid_argument);
}

TEST(ZeroVelocity, RepeatsTheLastHistoryFrame) {
  const PoseSequence history = random_poses(50, 3);
  const PoseSequence sut = zero_velocity_predictor()(history, 25);
  ASSERT_EQ(sut.rows(), 25);
  ASSERT_EQ(sut.cols(), 99);
  for (int f = 0; f < 25; ++f) EXPECT_TRUE((sut.row(f).array() == history.row(49).array()).all());
}

TEST(Mpjpe, ZeroForEqualPosesAndTheShiftForATranslation) {
  const kinematics::Skeleton skeleton = data::h36m_skeleton();
  Eigen::VectorXd pose = random_poses(1, 4).row(0).transpose() * 0.3;
  EXPECT_NEAR(mpjpe(skeleton, pose, pose), 0.0, 1e-12);
  Eigen::VectorXd shifted = pose;
  shifted[0] += 30.0;  // mm
  shifted[2] -= 40.0;
  EXPECT_NEAR(mpjpe(skeleton, shifted, pose), 50.0, 1e-9);
  kinematics::Skeleton in_cm = skeleton;
  in_cm.length_unit = "cm";
  EXPECT_NEAR(mpjpe(in_cm, shifted, pose), 500.0, 1e-9);
  in_cm.length_unit = "furlong";
  EXPECT_THROW(mpjpe(in_cm, shifted, pose), std::invalid_argument);
}

TEST(Report, MarkdownHasActionRowsReferencesAndMissingLine) {
  H36mEvalTable table;
  table.method = "test";
  H36mActionResult walking;
  walking.action = "walking";
  walking.window_count = 8;
  walking.mean_error = Eigen::VectorXd::LinSpaced(25, 0.0, 2.4);  // frame f: 0.1 f
  table.actions.push_back(walking);
  table.missing_actions = {"discussion"};
  table.missing_files = {"S5/discussion_1", "S5/discussion_2"};
  table.note = "trained on nothing";
  const std::string sut = format_markdown(table);
  EXPECT_NE(sut.find("| action | 80 ms | 160 ms | 320 ms | 400 ms | 1000 ms |"), std::string::npos) << sut;
  EXPECT_NE(sut.find("| walking | 0.10 | 0.30 | 0.70 | 0.90 | 2.40 |"), std::string::npos) << sut;
  EXPECT_NE(sut.find("*ref: zero-velocity* | 0.39 | 0.68 | 0.99 | 1.15 | 1.32 |"), std::string::npos) << sut;
  EXPECT_NE(sut.find("*ref: Residual sup. (Martinez 2017)* | 0.28 | 0.49 | 0.72 | - | - |"), std::string::npos)
      << sut;
  EXPECT_NE(sut.find("Not evaluated, S5 files absent: discussion (missing S5/discussion_1 S5/discussion_2)"),
            std::string::npos)
      << sut;
  EXPECT_NE(sut.find("trained on nothing"), std::string::npos);
  EXPECT_EQ(format_markdown(table, false).find("ref:"), std::string::npos);
  table.window_count = 256;
  EXPECT_EQ(format_markdown(table).find("ref:"), std::string::npos);  // references are 8-window figures
}

TEST(Report, JsonHasHorizonsAndPerFrameErrors) {
  H36mEvalTable table;
  table.method = "test";
  H36mActionResult eating;
  eating.action = "eating";
  eating.window_count = 8;
  eating.mean_error = Eigen::VectorXd::Constant(25, 0.5);
  table.actions.push_back(eating);
  const std::string sut = to_json({table});
  EXPECT_NE(sut.find("\"benchmark\": \"h36m-euler\""), std::string::npos) << sut;
  EXPECT_NE(sut.find("\"eating\""), std::string::npos);
  EXPECT_NE(sut.find("\"1000\": 0.5"), std::string::npos) << sut;
  EXPECT_NE(sut.find("\"per_frame\""), std::string::npos);
  EXPECT_NE(sut.find("\"seed\": 1234567890"), std::string::npos);
}

TEST(ReferenceRows, CoverFourActionsForFiveMethods) {
  EXPECT_EQ(h36m_reference_rows().size(), 20u);
  EXPECT_TRUE(std::isnan(h36m_reference_rows()[3].error[4]));  // zero-velocity discussion 1000 ms
}

TEST(EvaluateH36m, MissingDataIsAnInputErrorNamingThePath) {
  try {
    evaluate_h36m("/nonexistent/data", zero_velocity_predictor());
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "/nonexistent/data");
  }
}

class ZeroVelocityOnH36m : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(test::data_dir() / "h36m/S5"))
      GTEST_SKIP() << "motion data not found at " << test::data_dir() / "h36m";
  }
};

TEST_F(ZeroVelocityOnH36m, ReproducesThePublishedRowToTwoDecimals) {
  const H36mEvalTable sut = evaluate_h36m(test::data_dir(), zero_velocity_predictor(), {}, 8, "zero-velocity");
  EXPECT_EQ(sut.seed, data::kSrnnSeed);
  for (const H36mReferenceRow& ref : h36m_reference_rows()) {
    if (ref.method != "zero-velocity") continue;
    const H36mActionResult* got = sut.find(ref.action);
    if (ref.action == "discussion") {
      EXPECT_EQ(got, nullptr);  // absent from this copy of the data
      continue;
    }
    ASSERT_NE(got, nullptr) << ref.action;
    EXPECT_EQ(got->window_count, 8);
    const auto e = got->at_report_frames();
    for (int i = 0; i < 5; ++i) {
      char printed[16], expected[16];
      std::snprintf(printed, sizeof printed, "%.2f", e[i]);
      std::snprintf(expected, sizeof expected, "%.2f", ref.error[i]);
      EXPECT_STREQ(printed, expected) << ref.action << " at " << kH36mReportMs[i] << " ms: " << e[i];
    }
  }
  EXPECT_EQ(sut.missing_actions, (std::vector<std::string>{"discussion", "directions", "sittingdown", "waiting"}));
  EXPECT_EQ(sut.actions.size(), 11u);
}

TEST_F(ZeroVelocityOnH36m, TwoHundredFiftySixWindowsOnChosenActions) {
  int calls = 0;
  const H36mEvalTable sut = evaluate_h36m(test::data_dir() / "h36m", zero_velocity_predictor(),
                                          {"walking", "waiting"}, 256, "zero-velocity",
                                          [&](const std::string&, int, int) { ++calls; });
  EXPECT_EQ(sut.seed, data::kSrnn256Seed);
  ASSERT_EQ(sut.actions.size(), 1u);
  EXPECT_EQ(sut.actions[0].window_count, 256);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(sut.missing_actions, (std::vector<std::string>{"waiting"}));
  EXPECT_EQ(sut.missing_files, (std::vector<std::string>{"S5/waiting_1", "S5/waiting_2"}));
  const auto e = sut.actions[0].at_report_frames();
  for (int i = 1; i < 5; ++i) EXPECT_GT(e[i], e[i - 1] * 0.8);  // error grows (roughly) with the horizon
  EXPECT_GT(e[0], 0.1);
  EXPECT_LT(e[4], 3.0);
}

TEST_F(ZeroVelocityOnH36m, WrongPredictionShapeIsReported) {
  const Predictor short_by_one = [](const PoseSequence& h, int frames) {
    return PoseSequence(h.bottomRows(1).replicate(frames - 1, 1));
  };
  try {
    evaluate_h36m(test::data_dir(), short_by_one, {"walking"}, 8, "short");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("predictor returned 24 x 99"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stylecast::eval
