// The trainer (train/trainer.hpp): deterministic for a seed, resumable, its loss variants, its
// configuration files.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <string>

#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/train/trainer.hpp"
#include "synthetic_training.hpp"
#include "test_support.hpp"

namespace stylecast::train {
namespace {

using model::MotionModel;
using namespace test;

TEST(Trainer, SameSeedSameModelAndResumeContinues) {
  const auto data = synthetic_data();
  const fs::path d1 = fresh_dir("seed1"), d2 = fresh_dir("seed2"), d3 = fresh_dir("resume");
  train(tiny_config(d1, 20, 0.5), data, d1 / "model");
  train(tiny_config(d2, 20, 0.5), data, d2 / "model");
  const PoseSequence history = data.validation[0].poses.topRows(20);
  const auto m1 = MotionModel::load(d1 / "checkpoint" / "model");
  const auto m2 = MotionModel::load(d2 / "checkpoint" / "model");
  EXPECT_EIGEN_NEAR(m1.predict(history, 8), m2.predict(history, 8), 0.0);

  // 10 steps, then resume to 20: the same final weights as 20 in one go.
  train(tiny_config(d3, 10, 0.5), data, d3 / "model");
  TrainOptions resume;
  resume.resume = true;
  const auto r = train(tiny_config(d3, 20, 0.5), data, d3 / "model", resume);
  EXPECT_EQ(r.steps_done, 20);
  EXPECT_EQ(r.steps_this_run, 10);
  const auto m3 = MotionModel::load(d3 / "checkpoint" / "model");
  EXPECT_EIGEN_NEAR(m3.predict(history, 8), m1.predict(history, 8), 1e-6);
}

TEST(Trainer, LambdaZeroIsAValidAblation) {
  const fs::path dir = fresh_dir("lambda0");
  const auto r = train(tiny_config(dir, 10, 0.0), synthetic_data(), dir / "model");
  EXPECT_EQ(r.steps_done, 10);
  for (double v : csv_column(dir / "model" / "train_log.csv", "l_info")) EXPECT_EQ(v, 0.0);
}

TEST(Trainer, ContrastiveInfoLossDecreases) {
  const fs::path dir = fresh_dir("contrastive");
  auto cfg = tiny_config(dir, 40, 0.5);
  cfg.train.info_loss = "contrastive";
  const auto r = train(cfg, synthetic_data(), dir / "model");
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
  const auto r = train(cfg, synthetic_data(), dir / "model");
  EXPECT_EQ(r.steps_done, 40);
  const auto bc = csv_column(dir / "model" / "train_log.csv", "l_bc");
  ASSERT_GE(bc.size(), 4u);
  EXPECT_LT(bc.back(), bc.front());
  std::ifstream model_json(dir / "model" / "model.json");
  const std::string json((std::istreambuf_iterator<char>(model_json)), std::istreambuf_iterator<char>());
  EXPECT_NE(json.find("frame_l2"), std::string::npos);  // the model says how it was trained
  std::ofstream(dir / "bad.yaml") << "data:\n  kind: h36m\n  dir: x\ntrain:\n  bc_loss: l3\n";
  try {
    load_config(dir / "bad.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("bc_loss must be std_l1 or frame_l2"), std::string::npos) << e.what();
  }
}

// Style augmentation changes what the model trains on, never what it is validated on.
/// The run in `other` trained on other samples than the one in `plain` (its first training loss
/// differs, every one finite) but validated on the same (step 0: the same loss).
void expect_other_training_samples_same_validation(const fs::path& plain, const fs::path& other) {
  const auto bc_plain = csv_column(plain / "model" / "train_log.csv", "l_bc");
  const auto bc_other = csv_column(other / "model" / "train_log.csv", "l_bc");
  ASSERT_FALSE(bc_plain.empty());
  ASSERT_EQ(bc_plain.size(), bc_other.size());
  EXPECT_NE(bc_plain.front(), bc_other.front()) << "augmented samples are other samples";
  for (double v : bc_other) EXPECT_TRUE(std::isfinite(v));
  const auto val_plain = csv_column(plain / "model" / "train_log.csv", "val_l_bc");
  const auto val_other = csv_column(other / "model" / "train_log.csv", "val_l_bc");
  ASSERT_FALSE(val_plain.empty());
  ASSERT_FALSE(val_other.empty());
  EXPECT_EQ(val_plain.front(), val_other.front());
}

/// A config whose train section is `train_line` is refused with `message`.
void expect_train_key_refused(const fs::path& dir, const std::string& train_line, const std::string& message) {
  std::ofstream(dir / "bad.yaml") << "data:\n  kind: h36m\n  dir: x\ntrain:\n  " << train_line << "\n";
  try {
    load_config(dir / "bad.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find(message), std::string::npos) << e.what();
  }
}

TEST(Trainer, StyleAugmentationChangesTheTrainingSamplesButNotValidation) {
  const auto data = synthetic_data();
  const fs::path plain = fresh_dir("augment_off"), augmented = fresh_dir("augment_on");
  train(tiny_config(plain, 10, 0.5), data, plain / "model");
  auto cfg = tiny_config(augmented, 10, 0.5);
  cfg.train.augment_time_warp = 0.15;
  cfg.train.augment_amplitude = 0.15;
  cfg.train.augment_posture_rad = 0.05;
  train(cfg, data, augmented / "model");
  expect_other_training_samples_same_validation(plain, augmented);
  expect_train_key_refused(plain, "augment_time_warp: 0.7", "augment_time_warp must be in [0, 0.5)");
}

TEST(Trainer, MirroredSamplesNeedSidedJointsAndLeaveValidationAlone) {
  auto data = synthetic_data();
  const fs::path plain = fresh_dir("mirror_off"), mirror = fresh_dir("mirror_on");
  auto cfg = tiny_config(mirror, 10, 0.5);
  cfg.train.augment_mirror = 0.5;
  try {
    train(cfg, data, mirror / "model");  // the chain's joints have no sides
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("augment_mirror: mirror: no joint name has a side"), std::string::npos) << e.what();
  }
  data.skeleton.joint_names = {"root", "LeftA", "RightA", "c"};
  train(tiny_config(plain, 10, 0.5), data, plain / "model");
  train(cfg, data, mirror / "model");
  expect_other_training_samples_same_validation(plain, mirror);
  expect_train_key_refused(plain, "augment_mirror: 1.5", "augment_mirror is a probability");
}

TEST(Trainer, AMemoryModelLearnsAndItsDirectoryHoldsTheMemory) {
  const auto data = synthetic_data();
  for (const auto& [from_demo, residual] : {std::pair{false, false}, std::pair{true, false}, std::pair{false, true}}) {
    SCOPED_TRACE(std::string(from_demo ? "demonstration memory" : "history memory") + (residual ? ", residual" : ""));
    const fs::path dir = fresh_dir(std::string(from_demo ? "memory-demo" : "memory-history") + (residual ? "-residual" : ""));
    auto cfg = tiny_config(dir, 40, 0.0);
    cfg.model.memory_keys = 8;
    // history 10, window 4: keys at frames 1, 2 and 3 of the history; demonstrations of 6-12
    // frames: 1-7 keys.
    cfg.model.memory_query = from_demo ? 1 : 3;
    cfg.model.memory_from_demo = from_demo;
    cfg.model.memory_residual = residual;
    train(cfg, data, dir / "model");
    const auto bc = csv_column(dir / "model" / "train_log.csv", "l_bc");
    ASSERT_GE(bc.size(), 4u);
    EXPECT_LT(bc.back(), bc.front());
    const auto m = MotionModel::load(dir / "model");
    EXPECT_EQ(m.info().config.memory_keys, 8);
    EXPECT_EQ(m.info().config.memory_query, cfg.model.memory_query);
    EXPECT_EQ(m.info().config.memory_from_demo, from_demo);
    const auto p = model::load_model_parameters(dir / "model");  // weights.bin, as the node reads it
    const long D = static_cast<long>(m.info().normalisation.dims.size());
    for (const char* name : {"policy.memory_query.weight", "policy.memory_key.weight"}) {
      ASSERT_EQ(p.parameters.count(name), 1u) << name;
      EXPECT_EQ(p.parameters.at(name).rows(), 8) << name;
      EXPECT_EQ(p.parameters.at(name).cols(), cfg.model.memory_query * D) << name;
      EXPECT_GT(p.parameters.at(name).cwiseAbs().maxCoeff(), 0.0f) << name;
    }
    EXPECT_EQ(m.info().config.memory_residual, residual);
    ASSERT_EQ(p.parameters.count("policy.memory_gate"), residual ? 1u : 0u);
    if (residual) {  // the gate starts at 0 and learned
      EXPECT_EQ(p.parameters.at("policy.memory_gate").size(), D);
      EXPECT_GT(p.parameters.at("policy.memory_gate").cwiseAbs().maxCoeff(), 0.0f);
    }
    const PoseSequence history = data.validation[0].poses.topRows(10);
    const PoseSequence demo = data.validation[1].poses.topRows(12);
    const Eigen::VectorXf b = m.encode_behavior(demo);
    EXPECT_TRUE(m.predict(history, 8).allFinite());
    // generate() reads the demonstration's memory: another result than b alone over the
    // history's memory, for a demonstration memory only.
    const double apart = (m.generate(history, demo, 8) - m.rollout(history, b, 8)).cwiseAbs().maxCoeff();
    if (from_demo) EXPECT_GT(apart, 1e-6);
    else EXPECT_EQ(apart, 0.0);
  }
}

TEST(TrainerConfig, ShippedConfigsParseAndUnknownKeysAreErrors) {
  for (const char* name : {"h36m.yaml", "h36m-frame-l2.yaml", "bandai-locomotion.yaml", "bandai-locomotion-lambda0.yaml",
                           "bandai-locomotion-unseen.yaml", "bandai-locomotion-unseen-aug.yaml", "h36m-mirror.yaml", "h36m-mirror-warp.yaml", "h36m-memory.yaml", "h36m-memory-residual.yaml", "h36m-mirror-warp-long.yaml", "bandai-locomotion-unseen-memory.yaml", "test-tiny.yaml"}) {
    const auto c = load_config(fs::path(STYLECAST_SOURCE_DIR) / "configs" / name);
    EXPECT_GT(c.train.steps, 0) << name;
  }
  const fs::path dir = fresh_dir("config");
  std::ofstream(dir / "bad.yaml") << "data:\n  kind: h36m\n  dir: x\ntrain:\n  stepz: 3\n";
  try {
    load_config(dir / "bad.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.source(), (dir / "bad.yaml").string());
    EXPECT_EQ(e.line(), 5u);
    EXPECT_NE(e.message().find("train.stepz"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "planting.yaml") << "data:\n  kind: h36m\n  dir: x\nmodel:\n  foot_planting_mm: -1\n";
  try {
    load_config(dir / "planting.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(e.message().find("model.foot_planting_mm"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace stylecast::train
