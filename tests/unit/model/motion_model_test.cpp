// MotionModel and its trainer on small synthetic data (no data files needed, seconds).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/train/trainer.hpp"
#include "synthetic_training.hpp"
#include "test_support.hpp"

namespace stylecast::model {
namespace {

namespace fs = std::filesystem;
using kinematics::PoseSequence;

using namespace test;  // synthetic_training.hpp

TEST(MotionModel, ShapesOfPredictGenerateAndBehavior) {
  MotionModel sut(small_info(false));
  const PoseSequence history = synthetic_take(30, 1.0, 0.4, 0.0);
  EXPECT_EQ(sut.encode_behavior(history).size(), 4);
  const PoseSequence p = sut.predict(history, 13);  // not a multiple of the window
  EXPECT_EQ(p.rows(), 13);
  EXPECT_EQ(p.cols(), kinematics::pose_dim(4));
  EXPECT_EQ(sut.generate(history, synthetic_take(20, 0.5, 0.2, 1.0), 7).rows(), 7);
  EXPECT_EQ(sut.predict(history, 0).rows(), 0);
  EXPECT_THROW(sut.predict(PoseSequence::Zero(5, 10), 3), std::invalid_argument);
}

TEST(MotionModel, UntrainedModelIsZeroVelocity) {
  for (bool canonicalise : {false, true}) {
    MotionModel sut(small_info(canonicalise));
    const PoseSequence history = synthetic_take(30, 1.0, 0.4, 0.0);
    const PoseSequence p = sut.predict(history, 9);
    for (int f = 0; f < p.rows(); ++f)
      EXPECT_EIGEN_NEAR(p.row(f), history.row(history.rows() - 1), canonicalise ? 1e-9 : 0.0);
  }
}

TEST(MotionModel, WrongSkeletonAndCorruptFilesNameTheFile) {
  const fs::path dir = fresh_dir("corrupt");
  MotionModel(small_info(false)).save(dir);
  auto sut = MotionModel::load(dir);
  try {
    sut.check_skeleton(chain_skeleton(12.0), "other.bvh");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), "other.bvh");
    EXPECT_NE(e.message().find("skeleton does not match"), std::string::npos) << e.what();
  }
  sut.check_skeleton(chain_skeleton(), "same.bvh");  // no throw

  // Truncated metadata.
  {
    std::ifstream is(dir / "model.json");
    std::string text((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
    std::ofstream(dir / "model.json") << text.substr(0, text.size() / 2);
  }
  try {
    MotionModel::load(dir);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir / "model.json").string()) << e.what();
  }
  // Valid metadata, corrupt weights.
  MotionModel(small_info(false)).save(dir);
  std::ofstream(dir / "weights.pt", std::ios::trunc) << "not a torch archive";
  try {
    MotionModel::load(dir);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir / "weights.pt").string()) << e.what();
  }
  // Weights of another architecture.
  ModelInfo bigger = small_info(false);
  bigger.config.hidden = 20;
  MotionModel(bigger).save(dir / "big");
  MotionModel(small_info(false)).save(dir);
  fs::copy_file(dir / "big" / "weights.pt", dir / "weights.pt", fs::copy_options::overwrite_existing);
  try {
    MotionModel::load(dir);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir / "weights.pt").string());
    EXPECT_NE(e.message().find("shape"), std::string::npos) << e.what();
  }
  EXPECT_THROW(MotionModel::load(dir / "absent"), InputError);
}

// weights.pt is checked (ZIP structure, every entry's CRC-32) before libtorch reads it: a
// corrupt pickle made libtorch reserve 4 GB (found by fuzz_model_weights). Any one changed
// byte inside an entry, a truncated file and a file that is no archive are InputErrors.
TEST(MotionModel, DamagedWeightsAreRefusedBeforeLibtorchReadsThem) {
  const fs::path dir = fresh_dir("damaged");
  MotionModel(small_info(false)).save(dir);
  std::string good;
  {
    std::ifstream is(dir / "weights.pt", std::ios::binary);
    good.assign((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  }
  ASSERT_GT(good.size(), 1000u);
  auto expect_refused = [&](const std::string& bytes, const std::string& expected, const std::string& what) {
    std::ofstream(dir / "weights.pt", std::ios::binary | std::ios::trunc) << bytes;
    try {
      MotionModel::load(dir);
      ADD_FAILURE() << what << ": loaded";
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), (dir / "weights.pt").string()) << what;
      EXPECT_NE(e.message().find(expected), std::string::npos) << what << ": " << e.what();
    }
  };
  // A byte in the middle of the data.pkl entry (the pickle libtorch's reader trusts).
  const auto pkl = good.find("data.pkl");
  ASSERT_NE(pkl, std::string::npos);
  std::string flipped = good;
  flipped[pkl + 8 + 30 + 10] ^= 0x40;  // past the local header's name, inside the content
  expect_refused(flipped, "", "a flipped byte after data.pkl's name");
  for (std::size_t at : {good.size() / 3, good.size() / 2}) {
    std::string damaged = good;
    damaged[at] ^= 0x01;
    expect_refused(damaged, "corrupt weights", "one bit flipped at " + std::to_string(at));
  }
  expect_refused(good.substr(0, good.size() - 30), "end of central directory", "truncated");
  expect_refused("not a torch archive", "corrupt weights", "text");
  std::ofstream(dir / "weights.pt", std::ios::binary | std::ios::trunc) << good;
  EXPECT_NO_THROW(MotionModel::load(dir));
}

// Integers of model.json out of range or not integers (found by fuzz_model_dir): a double
// beyond int's range was undefined behaviour in the conversion, and a huge size made the
// loader allocate networks of terabytes before reading weights.pt.
TEST(MotionModel, OutOfRangeSizesInTheMetadataAreInputErrorsBeforeAnyAllocation) {
  const fs::path dir = fresh_dir("sizes");
  MotionModel(small_info(false)).save(dir);
  std::string text;
  {
    std::ifstream is(dir / "model.json");
    text.assign((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  }
  const auto metadata = nlohmann::json::parse(text);
  const struct {
    const char* key;
    nlohmann::json value;
    const char* expected;
  } cases[] = {{"hidden", 1e300, "hidden must be an integer"},
               {"hidden", 1000000, "hidden must be an integer in [1, 2048]"},
               {"latent", -3, "latent must be an integer"},
               {"window", "10", "window must be an integer"},
               {"history", 18446744073709551615ull, "history must be an integer"}};
  for (const auto& c : cases) {
    auto edited = metadata;
    edited["config"][c.key] = c.value;
    std::ofstream(dir / "model.json", std::ios::trunc) << edited.dump();
    try {
      MotionModel::load(dir);
      ADD_FAILURE() << "expected InputError for " << c.key << " = " << c.value.dump();
    } catch (const InputError& e) {
      EXPECT_EQ(e.source(), (dir / "model.json").string()) << e.what();
      EXPECT_NE(e.message().find(c.expected), std::string::npos) << e.what();
    }
  }
}

class TrainedModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fresh_dir("trained"));
    data_ = new train::TrainingData(synthetic_data());
    result_ = new train::TrainResult(train::train(tiny_config(*dir_, 60, 1.0), *data_, *dir_ / "model"));
  }
  static void TearDownTestSuite() {
    delete dir_;
    delete data_;
    delete result_;
  }
  static fs::path* dir_;
  static train::TrainingData* data_;
  static train::TrainResult* result_;
};
fs::path* TrainedModel::dir_ = nullptr;
train::TrainingData* TrainedModel::data_ = nullptr;
train::TrainResult* TrainedModel::result_ = nullptr;

TEST_F(TrainedModel, LossTermsDecreaseOnATinyOverfitSet) {
  EXPECT_EQ(result_->steps_done, 60);
  const fs::path csv = *dir_ / "model" / "train_log.csv";
  const auto val = csv_column(csv, "val_l_bc");
  const auto bc = csv_column(csv, "l_bc");
  const auto info = csv_column(csv, "l_info");
  ASSERT_GE(val.size(), 3u);
  ASSERT_GE(bc.size(), 4u);
  EXPECT_LT(result_->best_validation, 0.8 * val.front()) << "validation L1 did not drop below zero-velocity";
  EXPECT_LT(bc.back(), 0.8 * bc.front());
  EXPECT_LT(info.back(), info.front());
}

TEST_F(TrainedModel, SaveLoadGivesIdenticalOutputs) {
  const auto a = MotionModel::load(*dir_ / "model");
  a.save(*dir_ / "copy");
  const auto b = MotionModel::load(*dir_ / "copy");
  const PoseSequence history = data_->validation[0].poses.topRows(20);
  const PoseSequence pa = a.predict(history, 12);
  EXPECT_EIGEN_NEAR(pa, b.predict(history, 12), 0.0);
  EXPECT_GT((pa.row(11) - history.row(19)).norm(), 1e-3) << "the trained model should not be zero-velocity";
  const PoseSequence demo = data_->train[2].poses.topRows(12);
  EXPECT_EIGEN_NEAR(a.generate(history, demo, 9), b.generate(history, demo, 9), 0.0);
  EXPECT_EQ(a.info().normalisation.dims, b.info().normalisation.dims);
  EXPECT_EQ(a.info().training_json, b.info().training_json);
}

TEST_F(TrainedModel, PredictIsDeterministic) {
  const auto m = MotionModel::load(*dir_ / "model");
  const PoseSequence history = data_->validation[1].poses.topRows(20);
  const PoseSequence first = m.predict(history, 10);
  for (int i = 0; i < 3; ++i) EXPECT_EIGEN_NEAR(m.predict(history, 10), first, 0.0);
}

TEST_F(TrainedModel, IncrementalStateMatchesBatchRollout) {
  const auto m = MotionModel::load(*dir_ / "model");
  const PoseSequence frames = data_->validation[2].poses.topRows(10);  // == history: equal by contract
  const Eigen::VectorXf b = m.encode_behavior(frames);
  PolicyState state = m.new_state();
  for (int f = 0; f < frames.rows(); ++f) m.observe(state, frames.row(f).transpose());
  EXPECT_EQ(state.frames_observed(), 10);
  EXPECT_EIGEN_NEAR(m.rollout(state, b, 8), m.rollout(frames, b, 8), 1e-5);
  PolicyState copy = state;
  m.observe(copy, frames.row(9).transpose());
  EXPECT_EQ(state.frames_observed(), 10);  // copies are independent
  EXPECT_EQ(copy.recent_frames().rows(), 10);
}

TEST(MotionModel, CanonicalisingModelIsInvariantToWorldPlacement) {
  // A canonicalising model predicts in the frame of the last observed pose: moving and turning
  // the input in the world moves and turns the prediction the same way.
  const fs::path dir = fresh_dir("canonical");
  auto data = synthetic_data();
  auto cfg = tiny_config(dir, 15, 0.5);
  cfg.model.canonicalise = true;
  cfg.model.local_motion = true;
  train::train(cfg, data, dir / "model");
  const auto m = MotionModel::load(dir / "model");
  const auto& skel = m.info().skeleton;
  const PoseSequence history = data.validation[0].poses.topRows(20);
  kinematics::CanonicalFrame shift;
  shift.origin = Eigen::Vector3d(100.0, 0.0, -50.0);
  shift.heading_rad = 0.7;
  const PoseSequence moved = kinematics::decanonicalise(skel, history, shift);
  const PoseSequence expected = kinematics::decanonicalise(skel, m.predict(history, 8), shift);
  EXPECT_EIGEN_NEAR(m.predict(moved, 8), expected, 1e-3);
}

/// A trained local-motion model (the node's incremental Bandai-Namco kind), L_style on.
class LocalMotionModel : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fresh_dir("local"));
    data_ = new train::TrainingData(synthetic_data());
    auto cfg = tiny_config(*dir_, 15, 0.5);
    cfg.model.canonicalise = true;
    cfg.model.local_motion = true;
    cfg.train.info_loss = "contrastive";
    cfg.train.lambda_style = 0.5;
    cfg.train.history_max = 14;
    train::train(cfg, *data_, *dir_ / "model");
    model_ = new MotionModel(MotionModel::load(*dir_ / "model"));
  }
  static void TearDownTestSuite() {
    delete model_;
    delete data_;
    delete dir_;
  }
  static fs::path* dir_;
  static train::TrainingData* data_;
  static MotionModel* model_;
};
fs::path* LocalMotionModel::dir_ = nullptr;
train::TrainingData* LocalMotionModel::data_ = nullptr;
MotionModel* LocalMotionModel::model_ = nullptr;

TEST_F(LocalMotionModel, StoresItsLayoutAndRotationReferences) {
  const auto& info = model_->info();
  EXPECT_TRUE(info.config.local_motion);
  EXPECT_EQ(info.model_dim(), kinematics::local_dim(4));
  EXPECT_EQ(info.normalisation.rotation_references.size(), 4u);
  for (const char* column : {"l_style", "l_info"}) {
    const auto v = csv_column(*dir_ / "model" / "train_log.csv", column);
    ASSERT_FALSE(v.empty()) << column;
    EXPECT_GT(v.front(), 0.0) << column;
  }
}

TEST_F(LocalMotionModel, IncrementalStateEqualsRerunningTheHistoryWhileItLasts) {
  // The point of local motion: one GRU step per observed frame gives the same windows as
  // re-encoding the whole history (while it is no longer than the model's history).
  const PoseSequence motion = data_->validation[1].poses.topRows(model_->info().config.history);
  const Eigen::VectorXf b = model_->encode_behavior(motion);
  PolicyState state = model_->new_state();
  for (Eigen::Index f = 0; f < motion.rows(); ++f) {
    model_->observe(state, motion.row(f).transpose());
    const PoseSequence seen = motion.topRows(f + 1);
    EXPECT_EIGEN_NEAR(model_->rollout(state, b, 9), model_->rollout(seen, b, 9), 1e-4) << "after " << f + 1 << " frames";
  }
  // And it is not the zero-velocity output of an untrained model.
  const PoseSequence w = model_->rollout(state, b, 9);
  EXPECT_GT((w.rowwise() - motion.row(motion.rows() - 1)).cwiseAbs().maxCoeff(), 1e-4);
}

TEST_F(LocalMotionModel, MovingAndTurningTheInputMovesAndTurnsThePrediction) {
  const auto& skel = model_->info().skeleton;
  const PoseSequence history = data_->validation[0].poses.topRows(20);
  kinematics::CanonicalFrame shift;
  shift.origin = Eigen::Vector3d(-300.0, 0.0, 80.0);
  shift.heading_rad = -2.4;
  const PoseSequence moved = kinematics::decanonicalise(skel, history, shift);
  EXPECT_EIGEN_NEAR(model_->predict(moved, 8), kinematics::decanonicalise(skel, model_->predict(history, 8), shift), 1e-3);
}

TEST(MotionModel, UntrainedLocalMotionModelIsZeroVelocity) {
  ModelInfo info = small_info(true);  // dims include the heading
  info.normalisation.rotation_references.assign(4, Eigen::Vector3d(0.3, -2.9, 0.2));  // near pi: the wrap case
  MotionModel sut(info);
  const PoseSequence history = synthetic_take(30, 1.0, 0.4, 0.0);
  const PoseSequence p = sut.predict(history, 9);
  for (int f = 0; f < p.rows(); ++f) EXPECT_EIGEN_NEAR(p.row(f), history.row(history.rows() - 1), 1e-9);
  // A model whose trajectory dims are not modelled cannot be local.
  info.normalisation.dims.pop_back();
  info.normalisation.mean.conservativeResize(info.pose_dim());
  info.normalisation.std.conservativeResize(info.pose_dim());
  info.normalisation.velocity_std.conservativeResize(info.pose_dim());
  EXPECT_THROW(MotionModel{info}, std::invalid_argument);
  // Nor can the first locomotion models' representation (canonicalised, re-encoding) be read.
  ModelInfo old = small_info(true);
  old.config.local_motion = false;
  EXPECT_THROW(MotionModel{old}, std::invalid_argument);
}

}  // namespace
}  // namespace stylecast::model
