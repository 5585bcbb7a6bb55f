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
#include "test_support.hpp"

namespace stylecast::model {
namespace {

namespace fs = std::filesystem;
using kinematics::PoseSequence;

/// A 4-joint chain, Y up, the root carrying the translation.
kinematics::Skeleton chain_skeleton(double bone = 10.0) {
  kinematics::Skeleton s;
  s.joint_names = {"root", "a", "b", "c"};
  s.parents = {-1, 0, 1, 2};
  s.offsets = {Eigen::Vector3d::Zero(), {0, bone, 0}, {0, bone, 0}, {0, bone, 0}};
  s.end_sites.assign(4, std::nullopt);
  s.rotation_orders.assign(4, kinematics::EulerOrder::ZXY);
  s.translation_joint = 0;
  s.up_axis = 1;
  return s;
}

/// A "take": joints swinging with a take-specific frequency and amplitude (its style), the
/// root walking forward with a slow turn.
PoseSequence synthetic_take(int frames, double freq, double amp, double phase) {
  PoseSequence p = PoseSequence::Zero(frames, kinematics::pose_dim(4));
  for (int f = 0; f < frames; ++f) {
    const double t = f / 25.0;
    const double heading = 0.2 * t;
    p(f, 0) = 30.0 * t * std::sin(heading);
    p(f, 1) = 90.0 + 2.0 * std::sin(2 * M_PI * freq * t + phase);
    p(f, 2) = 30.0 * t * std::cos(heading);
    p(f, 4) = heading;  // root yaw about Y
    for (int j = 1; j < 4; ++j) {
      p(f, 3 + 3 * j) = amp * std::sin(2 * M_PI * freq * t + phase + j);
      p(f, 5 + 3 * j) = 0.5 * amp * std::cos(2 * M_PI * freq * t + phase - j);
    }
  }
  return p;
}

ModelInfo small_info(bool canonicalise) {
  ModelInfo info;
  info.skeleton = chain_skeleton();
  info.frame_time_s = 1.0 / 25.0;
  info.config.hidden = 16;
  info.config.behavior_hidden = 8;
  info.config.latent = 4;
  info.config.history = 10;
  info.config.window = 4;
  info.config.horizon = 8;
  info.config.demo_length = 12;
  info.config.demo_min = 6;
  info.config.canonicalise = canonicalise;
  info.config.local_motion = canonicalise;
  const int P = info.model_dim();
  for (int i = 0; i < P; ++i) info.normalisation.dims.push_back(i);
  info.normalisation.mean = Eigen::VectorXf::Zero(P);
  info.normalisation.std = Eigen::VectorXf::Constant(P, 0.5f);
  info.normalisation.velocity_std = Eigen::VectorXf::Constant(P, 0.05f);
  return info;
}

train::TrainingData synthetic_data() {
  train::TrainingData d;
  d.skeleton = chain_skeleton();
  d.frame_time_s = 1.0 / 25.0;
  const double freqs[] = {0.5, 0.8, 1.2, 1.6};
  const double amps[] = {0.6, 0.3, 0.5, 0.2};
  for (int i = 0; i < 4; ++i) {
    d.train.push_back({"take" + std::to_string(i), synthetic_take(120, freqs[i], amps[i], 0.3 * i)});
    d.validation.push_back({"val" + std::to_string(i), synthetic_take(60, freqs[i], amps[i], 1.0 + i)});
  }
  d.summary = "synthetic";
  return d;
}

train::TrainerConfig tiny_config(const fs::path& dir, int steps, double lambda_info) {
  train::TrainerConfig c;
  c.data.kind = "h36m";
  c.model = small_info(false).config;
  c.train.steps = steps;
  c.train.batch = 8;
  c.train.lr = 3e-3;
  c.train.lr_decay = "none";
  c.train.lambda_info = lambda_info;
  c.train.validate_every = 10;
  c.train.validation_samples = 16;
  c.train.log_every = 5;
  c.train.checkpoint_every = 20;
  c.train.threads = 1;
  c.train.checkpoint_dir = dir / "checkpoint";
  c.source = "synthetic.yaml";
  return c;
}

fs::path fresh_dir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("stylecast_model_test_" + std::to_string(::getpid())) / name;
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

/// Columns of train_log.csv rows with a value in `column`.
std::vector<double> csv_column(const fs::path& csv, const std::string& column) {
  std::ifstream is(csv);
  std::string line;
  std::getline(is, line);
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    for (std::string cell; std::getline(ss, cell, ',');) header.push_back(cell);
  }
  const auto idx = std::find(header.begin(), header.end(), column) - header.begin();
  std::vector<double> out;
  while (std::getline(is, line)) {
    std::stringstream ss(line);
    std::string cell;
    for (long i = 0; std::getline(ss, cell, ','); ++i)
      if (i == idx && !cell.empty()) out.push_back(std::stod(cell));
  }
  return out;
}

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

TEST(Trainer, SameSeedSameModelAndResumeContinues) {
  const auto data = synthetic_data();
  const fs::path d1 = fresh_dir("seed1"), d2 = fresh_dir("seed2"), d3 = fresh_dir("resume");
  train::train(tiny_config(d1, 20, 0.5), data, d1 / "model");
  train::train(tiny_config(d2, 20, 0.5), data, d2 / "model");
  const PoseSequence history = data.validation[0].poses.topRows(20);
  const auto m1 = MotionModel::load(d1 / "checkpoint" / "model");
  const auto m2 = MotionModel::load(d2 / "checkpoint" / "model");
  EXPECT_EIGEN_NEAR(m1.predict(history, 8), m2.predict(history, 8), 0.0);

  // 10 steps, then resume to 20: the same final weights as 20 in one go.
  train::train(tiny_config(d3, 10, 0.5), data, d3 / "model");
  train::TrainOptions resume;
  resume.resume = true;
  const auto r = train::train(tiny_config(d3, 20, 0.5), data, d3 / "model", resume);
  EXPECT_EQ(r.steps_done, 20);
  EXPECT_EQ(r.steps_this_run, 10);
  const auto m3 = MotionModel::load(d3 / "checkpoint" / "model");
  EXPECT_EIGEN_NEAR(m3.predict(history, 8), m1.predict(history, 8), 1e-6);
}

TEST(Trainer, LambdaZeroIsAValidAblation) {
  const fs::path dir = fresh_dir("lambda0");
  const auto r = train::train(tiny_config(dir, 10, 0.0), synthetic_data(), dir / "model");
  EXPECT_EQ(r.steps_done, 10);
  for (double v : csv_column(dir / "model" / "train_log.csv", "l_info")) EXPECT_EQ(v, 0.0);
}

TEST(Trainer, ContrastiveInfoLossDecreases) {
  const fs::path dir = fresh_dir("contrastive");
  auto cfg = tiny_config(dir, 40, 0.5);
  cfg.train.info_loss = "contrastive";
  const auto r = train::train(cfg, synthetic_data(), dir / "model");
  EXPECT_EQ(r.steps_done, 40);
  const auto info = csv_column(dir / "model" / "train_log.csv", "l_info");
  ASSERT_GE(info.size(), 4u);
  EXPECT_GT(info.front(), 0.0);
  EXPECT_LT(info.back(), info.front());
}

TEST(Trainer, FrameL2BehaviourCloningIsTheMeanFrameNormAndDecreases) {
  const fs::path dir = fresh_dir("frame_l2");
  auto cfg = tiny_config(dir, 40, 0.0);
  cfg.train.bc_loss = "frame_l2";
  const auto r = train::train(cfg, synthetic_data(), dir / "model");
  EXPECT_EQ(r.steps_done, 40);
  const auto bc = csv_column(dir / "model" / "train_log.csv", "l_bc");
  ASSERT_GE(bc.size(), 4u);
  EXPECT_LT(bc.back(), bc.front());
  std::ifstream model_json(dir / "model" / "model.json");
  const std::string json((std::istreambuf_iterator<char>(model_json)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("frame_l2"), std::string::npos);  // the model says how it was trained
  std::ofstream(dir / "bad.yaml") << "data:\n  kind: h36m\n  dir: x\ntrain:\n  bc_loss: l3\n";
  try {
    train::load_config(dir / "bad.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("bc_loss must be std_l1 or frame_l2"), std::string::npos) << e.what();
  }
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

TEST(TrainerConfig, ShippedConfigsParseAndUnknownKeysAreErrors) {
  for (const char* name : {"h36m.yaml", "h36m-frame-l2.yaml", "bandai-locomotion.yaml", "bandai-locomotion-lambda0.yaml",
                           "bandai-locomotion-unseen.yaml", "test-tiny.yaml"}) {
    const auto c = train::load_config(fs::path(STYLECAST_SOURCE_DIR) / "configs" / name);
    EXPECT_GT(c.train.steps, 0) << name;
  }
  const fs::path dir = fresh_dir("config");
  std::ofstream(dir / "bad.yaml") << "data:\n  kind: h36m\n  dir: x\ntrain:\n  stepz: 3\n";
  try {
    train::load_config(dir / "bad.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir / "bad.yaml").string());
    EXPECT_EQ(e.line(), 5u);
    EXPECT_NE(e.message().find("train.stepz"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stylecast::model
