// The Eigen implementation of the network against libtorch (MotionModel), on the shipped
// models: the same style latents and the same predicted windows, every step to 1e-5 (relative
// to its magnitude where it exceeds 1, e.g. root positions in cm).
#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "stylecast/model/motion_model.hpp"
#include "stylecast/runtime/eigen_policy.hpp"
#include "stylecast/runtime/torch_predictor.hpp"

namespace stylecast::runtime {
namespace {

/// The Eigen path of a model in memory (the node reads the same from weights.bin).
std::unique_ptr<Predictor> eigen_of(const model::MotionModel& m, int threads = 1) {
  return make_eigen_predictor(model::ModelParameters{m.info(), m.parameters()}, "m", threads);
}

// A plausible motion: the model's mean pose with a slow random walk on the modelled dims
// and, for canonicalising models, a root that walks and turns.
kinematics::PoseSequence synthetic_motion(const model::ModelInfo& info, int frames, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, 1.0);
  kinematics::PoseSequence poses = kinematics::PoseSequence::Zero(frames, info.pose_dim());
  const auto& n = info.normalisation;
  Eigen::VectorXd offset = Eigen::VectorXd::Zero(n.dims.size());
  for (int f = 0; f < frames; ++f) {
    for (std::size_t i = 0; i < n.dims.size(); ++i) {
      if (n.dims[i] >= info.pose_dim()) continue;  // the heading of local-motion models: not a pose value
      offset[i] += 0.2 * noise(rng) * n.velocity_std[i];
      poses(f, n.dims[i]) = n.mean[i] + offset[i];
    }
  }
  return poses;
}

/// Every predicted step (the first frame, then each frame's change from the one before) to
/// `tol`, relative to its magnitude where that exceeds 1. Steps, not positions: the root's
/// position integrates the steps, so the float rounding of two summation orders (BLAS vs
/// libtorch's GRU, ~1e-6 of a step) adds up linearly over the horizon (1e-4 cm after 30 frames).
void expect_close(const kinematics::PoseSequence& eigen, const kinematics::PoseSequence& torch, double tol) {
  ASSERT_EQ(eigen.rows(), torch.rows());
  ASSERT_EQ(eigen.cols(), torch.cols());
  double worst = 0;
  Eigen::Index wr = 0, wc = 0;
  for (Eigen::Index r = 0; r < eigen.rows(); ++r)
    for (Eigen::Index c = 0; c < eigen.cols(); ++c) {
      const double e = r > 0 ? eigen(r, c) - eigen(r - 1, c) : eigen(r, c);
      const double t = r > 0 ? torch(r, c) - torch(r - 1, c) : torch(r, c);
      const double err = std::abs(e - t) / std::max(1.0, std::abs(t));
      if (err > worst) worst = err, wr = r, wc = c;
    }
  EXPECT_LE(worst, tol) << "frame " << wr << " value " << wc << ": eigen " << eigen(wr, wc) << " torch "
                        << torch(wr, wc);
}

class EigenMatchesTorch : public ::testing::TestWithParam<std::string> {};

TEST_P(EigenMatchesTorch, SameLatentsAndWindowsIncrementalAndBatched) {
  const std::filesystem::path dir = std::filesystem::path(GetParam()).is_absolute()
                                        ? std::filesystem::path(GetParam())
                                        : std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / GetParam();
  if (!std::filesystem::exists(dir / "weights.pt")) GTEST_SKIP() << dir << " not found";
  auto model = std::make_shared<model::MotionModel>(model::MotionModel::load(dir));
  const auto torch_path = make_torch_predictor(model, "m");
  // What the node runs: the network read from weights.bin, without libtorch.
  const auto eigen_path = make_eigen_predictor(model::load_model_parameters(dir), "m", 2);
  const auto& info = model->info();
  const int frames = std::max(info.config.history, info.config.demo_length) + 7;

  std::vector<std::unique_ptr<PredictorState>> torch_states, eigen_states;
  std::vector<Eigen::VectorXf> styles;
  for (unsigned subject = 0; subject < 3; ++subject) {
    const auto motion = synthetic_motion(info, frames - 5 * static_cast<int>(subject), 17 + subject);
    auto ts = torch_path->new_state();
    auto es = eigen_path->new_state();
    for (Eigen::Index f = 0; f < motion.rows(); ++f) {
      torch_path->observe(*ts, motion.row(f).transpose());
      eigen_path->observe(*es, motion.row(f).transpose());
    }
    const Eigen::VectorXf bt = torch_path->encode_behavior(motion);
    const Eigen::VectorXf be = eigen_path->encode_behavior(motion);
    EXPECT_LE((bt - be).cwiseAbs().maxCoeff(), 1e-5) << "style latent of subject " << subject;
    // One window, and a horizon past it (the rollout feeds its window back into the encoder).
    {  // the model is trained: not the zero-velocity output of an untrained one
      const auto w = torch_path->rollout(*ts, bt, info.config.window);
      const Eigen::RowVectorXd last = motion.row(motion.rows() - 1);
      EXPECT_GT((w.rowwise() - last).cwiseAbs().maxCoeff(), 1e-3);
    }
    for (int horizon : {info.config.window, info.config.horizon}) {
      SCOPED_TRACE("subject " + std::to_string(subject) + ", horizon " + std::to_string(horizon));
      expect_close(eigen_path->rollout(*es, bt, horizon), torch_path->rollout(*ts, bt, horizon), 1e-5);
    }
    torch_states.push_back(std::move(ts));
    eigen_states.push_back(std::move(es));
    styles.push_back(bt);
  }
  // A batch of subjects of different history lengths gives each one's own window.
  std::vector<const PredictorState*> batch;
  std::vector<const Eigen::VectorXf*> b;
  for (std::size_t i = 0; i < eigen_states.size(); ++i) batch.push_back(eigen_states[i].get()), b.push_back(&styles[i]);
  std::vector<PoseSequence> out;
  eigen_path->rollout_batch(batch, b, info.config.window, out);
  ASSERT_EQ(out.size(), batch.size());
  for (std::size_t i = 0; i < out.size(); ++i)
    expect_close(out[i], torch_path->rollout(*torch_states[i], styles[i], info.config.window), 1e-5);
}

TEST_P(EigenMatchesTorch, ShortHistoriesAfterOneAndTwoFrames) {
  const std::filesystem::path dir = std::filesystem::path(GetParam()).is_absolute()
                                        ? std::filesystem::path(GetParam())
                                        : std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / GetParam();
  if (!std::filesystem::exists(dir / "weights.pt")) GTEST_SKIP() << dir << " not found";
  auto model = std::make_shared<model::MotionModel>(model::MotionModel::load(dir));
  const auto torch_path = make_torch_predictor(model, "m");
  const auto eigen_path = eigen_of(*model);
  const auto motion = synthetic_motion(model->info(), 2, 5);
  auto ts = torch_path->new_state();
  auto es = eigen_path->new_state();
  const Eigen::VectorXf b = Eigen::VectorXf::Constant(model->info().config.latent, 0.3f);
  for (Eigen::Index f = 0; f < motion.rows(); ++f) {
    torch_path->observe(*ts, motion.row(f).transpose());
    eigen_path->observe(*es, motion.row(f).transpose());
    expect_close(eigen_path->rollout(*es, b, 10), torch_path->rollout(*ts, b, 10), 1e-5);
  }
}

TEST_P(EigenMatchesTorch, AnAdaptedSubjectGetsTheSameWindowsOnBothPathsFromTheSharedEncoderState) {
  // The node keeps a subject's encoder state with its own predictor and rolls out with the
  // adapted one (runtime/style_adapter.hpp): both paths must agree on that too.
  const std::filesystem::path dir = std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / GetParam();
  if (!std::filesystem::exists(dir / "weights.pt")) GTEST_SKIP() << dir << " not found";
  auto model = std::make_shared<model::MotionModel>(model::MotionModel::load(dir));
  const auto& info = model->info();
  const auto demo = synthetic_motion(info, 60, 31);
  model::AdaptOptions ao;
  ao.steps = 6;
  ao.latent_steps = 2;
  ao.history = std::min(20, info.config.history);
  ao.target = info.config.window;
  ao.stride = 10;
  ao.lr_weights = 1e-2;  // large, so that the adapted decoder is clearly not the trained one
  const model::Adaptation a = model->adapt(demo, ao);
  EXPECT_EQ(a.steps, 6);
  EXPECT_LT(a.loss_after, a.loss_before) << "adaptation did not fit the demonstration";
  const auto torch_main = make_torch_predictor(model, "m");
  const auto eigen_main = eigen_of(*model);
  const auto torch_adapted = make_torch_predictor(std::make_shared<const model::MotionModel>(a.model.clone()), "m");
  const auto eigen_adapted = eigen_of(a.model);
  const auto motion = synthetic_motion(info, info.config.history + 5, 9);
  auto ts = torch_main->new_state();
  auto es = eigen_main->new_state();
  for (Eigen::Index f = 0; f < motion.rows(); ++f) {
    torch_main->observe(*ts, motion.row(f).transpose());
    eigen_main->observe(*es, motion.row(f).transpose());
  }
  const auto adapted = torch_adapted->rollout(*ts, a.b, info.config.horizon);
  expect_close(eigen_adapted->rollout(*es, a.b, info.config.horizon), adapted, 1e-5);
  // Adaptation changed the windows (the same b through the trained decoder differs).
  EXPECT_GT((adapted - torch_main->rollout(*ts, a.b, info.config.horizon)).cwiseAbs().maxCoeff(), 1e-3);
}

TEST_P(EigenMatchesTorch, AdaptsToADemonstrationAsLibtorchDoes) {
  // The node adapts on the Eigen path (gradients by hand, eigen_adaptation.cpp); libtorch's
  // autograd (MotionModel::adapt) is the reference: the same losses, b and adapted windows;
  // without and with the foot-contact term (AdaptOptions::foot_contact).
  const std::filesystem::path dir = std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / GetParam();
  if (!std::filesystem::exists(dir / "weights.pt")) GTEST_SKIP() << dir << " not found";
  auto model = std::make_shared<model::MotionModel>(model::MotionModel::load(dir));
  const auto& info = model->info();
  const auto demo = synthetic_motion(info, 60, 31);
  double loss_without_feet = 0;
  for (const double feet : {0.0, 0.05}) {
  SCOPED_TRACE("foot_contact " + std::to_string(feet));
  model::AdaptOptions ao = model::AdaptOptions::with_steps(12);
  ao.max_seconds = 0;  // the same number of steps on both paths, however slow the machine
  ao.foot_contact = feet;
  const model::Adaptation reference = model->adapt(demo, ao);
  if (feet == 0) loss_without_feet = reference.loss_before;
  else EXPECT_GT(reference.loss_before, loss_without_feet * (1 + 1e-3)) << "the demonstration plants a foot: the term adds";
  const auto eigen_main = eigen_of(*model);
  const AdaptedPredictor adapted = eigen_main->adapt(demo, ao);
  ASSERT_TRUE(adapted.predictor);
  EXPECT_EQ(adapted.steps, reference.steps);
  EXPECT_EQ(adapted.episodes, reference.episodes);
  EXPECT_NEAR(adapted.loss_before, reference.loss_before, 1e-5 * reference.loss_before);
  EXPECT_NEAR(adapted.loss_after, reference.loss_after, 1e-3 * reference.loss_after);
  EXPECT_LT(adapted.loss_after, 0.9 * adapted.loss_before) << "adaptation did not fit the demonstration";
  EXPECT_LE((adapted.b - reference.b).cwiseAbs().maxCoeff(), 1e-3 * std::max(1.0f, reference.b.cwiseAbs().maxCoeff()));

  const auto torch_adapted = make_torch_predictor(std::make_shared<const model::MotionModel>(reference.model.clone()), "m");
  const auto motion = synthetic_motion(info, info.config.history + 5, 9);
  auto ts = torch_adapted->new_state();
  auto es = eigen_main->new_state();  // the node's state of the subject, valid for its adapted predictor
  for (Eigen::Index f = 0; f < motion.rows(); ++f) {
    torch_adapted->observe(*ts, motion.row(f).transpose());
    eigen_main->observe(*es, motion.row(f).transpose());
  }
  const auto want = torch_adapted->rollout(*ts, reference.b, info.config.horizon);
  expect_close(adapted.predictor->rollout(*es, adapted.b, info.config.horizon), want, 1e-3);
  // Adaptation changed the windows by far more than the two paths differ.
  EXPECT_GT((want - eigen_main->rollout(*es, adapted.b, info.config.horizon)).cwiseAbs().maxCoeff(), 1e-2);
  }
}

TEST_P(EigenMatchesTorch, TheEncoderSeesTheHistoryLengthsTrainingSaw) {
  // models/h36m trained on histories of exactly 50 frames: for every window both paths read
  // the last 50 frames, as `stylecast eval h36m` and predict() do, however long the stream.
  // The locomotion models trained on 30-60 frames (train.history_max): their encoder runs on.
  const std::filesystem::path dir = std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / GetParam();
  if (!std::filesystem::exists(dir / "weights.pt")) GTEST_SKIP() << dir << " not found";
  auto model = std::make_shared<model::MotionModel>(model::MotionModel::load(dir));
  const auto& info = model->info();
  EXPECT_EQ(info.config.encoder_runs_on(), GetParam() != "h36m") << "history_max " << info.config.history_max;
  const auto torch_path = make_torch_predictor(model, "m");
  const auto eigen_path = eigen_of(*model);
  const int history = info.config.history;
  const auto motion = synthetic_motion(info, 4 * history + 3, 23);
  auto ts = torch_path->new_state();
  auto es = eigen_path->new_state();
  for (Eigen::Index f = 0; f < motion.rows(); ++f) {
    torch_path->observe(*ts, motion.row(f).transpose());
    eigen_path->observe(*es, motion.row(f).transpose());
  }
  const Eigen::VectorXf b = torch_path->encode_behavior(motion.bottomRows(info.config.demo_length));
  const auto last_history = model->rollout(motion.bottomRows(history), b, info.config.horizon);
  const auto running = torch_path->rollout(*ts, b, info.config.horizon);
  expect_close(eigen_path->rollout(*es, b, info.config.horizon), running, 1e-5);
  if (info.config.encoder_runs_on())
    EXPECT_GT((running - last_history).cwiseAbs().maxCoeff(), 1e-4) << "the encoder should remember more";
  else
    expect_close(running, last_history, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(ShippedModels, EigenMatchesTorch, ::testing::Values("h36m", "bandai-locomotion"));

// A history memory (ModelConfig::memory_keys) on the H3.6M model's layout, with random weights
// where an untrained model has zeros (the head) and in the query and key maps: both paths give
// the same windows for histories with every key, with a few and with none (shorter than M + m),
// for queries shorter and longer than a window (the next window's query then mixes observed and
// generated frames), one subject at a time and as one batch; with and without the memory's
// direct path to the output (ModelConfig::memory_residual, its gate random too).
TEST(EigenHistoryMemory, SameWindowsOnBothPathsForEveryHistoryLength) {
  const auto dir = std::filesystem::path(STYLECAST_SOURCE_DIR) / "models" / "h36m";
  model::ModelInfo info = model::read_model_info(dir);
  const int m = info.config.window;
  for (const auto& [query, residual] : {std::pair{5, false}, std::pair{12, false}, std::pair{12, true}}) {
    SCOPED_TRACE("memory_query " + std::to_string(query) + (residual ? ", residual" : ""));
    info.config.memory_keys = 16;
    info.config.memory_query = query;
    info.config.memory_residual = residual;
    model::ModelParameters p{info, model::MotionModel(info, 3).parameters()};
    std::mt19937 rng(11);
    std::normal_distribution<float> normal(0.0f, 1.0f);
    for (auto& [name, value] : p.parameters)
      if (name.rfind("policy.head.", 0) == 0 || name.rfind("policy.memory_", 0) == 0)
        value = value.unaryExpr([&](float) { return 0.1f * normal(rng); });
    auto torch_model = std::make_shared<model::MotionModel>(model::MotionModel::from_parameters(p));
    const auto torch_path = make_torch_predictor(torch_model, "m");
    const auto eigen_path = make_eigen_predictor(p, "m", 1);
    // The attention matters: other keys, other windows.
    model::ModelParameters other = p;
    other.parameters.at("policy.memory_key.weight") *= 4.0f;
    const auto eigen_other = make_eigen_predictor(other, "m", 1);

    std::vector<std::unique_ptr<PredictorState>> torch_states, eigen_states, other_states;
    const std::vector<int> lengths{info.config.history + 9, query + m + 4, query + m - 1};
    for (std::size_t i = 0; i < lengths.size(); ++i) {
      const auto motion = synthetic_motion(info, lengths[i], 40 + static_cast<unsigned>(i));
      torch_states.push_back(torch_path->new_state());
      eigen_states.push_back(eigen_path->new_state());
      other_states.push_back(eigen_other->new_state());
      for (Eigen::Index f = 0; f < motion.rows(); ++f) {
        torch_path->observe(*torch_states[i], motion.row(f).transpose());
        eigen_path->observe(*eigen_states[i], motion.row(f).transpose());
        eigen_other->observe(*other_states[i], motion.row(f).transpose());
      }
    }
    const Eigen::VectorXf b = Eigen::VectorXf::Constant(info.config.latent, 0.2f);
    for (std::size_t i = 0; i < lengths.size(); ++i) {
      SCOPED_TRACE("history of " + std::to_string(lengths[i]) + " frames");
      for (int horizon : {m, 3 * m}) {
        const auto want = torch_path->rollout(*torch_states[i], b, horizon);
        const auto got = eigen_path->rollout(*eigen_states[i], b, horizon);
        expect_close(got, want, 1e-5);
        const double moved = (eigen_other->rollout(*other_states[i], b, horizon) - got).cwiseAbs().maxCoeff();
        if (info.config.memory_slots(std::min(lengths[i], info.config.history)) >= 1) EXPECT_GT(moved, 1e-4);
        else EXPECT_EQ(moved, 0.0) << "no key: the attended velocity is zero whatever the keys";
      }
    }
    std::vector<const PredictorState*> batch;
    std::vector<const Eigen::VectorXf*> styles;
    for (const auto& s : eigen_states) batch.push_back(s.get()), styles.push_back(&b);
    std::vector<PoseSequence> out;
    eigen_path->rollout_batch(batch, styles, 3 * m, out);
    for (std::size_t i = 0; i < out.size(); ++i) expect_close(out[i], torch_path->rollout(*torch_states[i], b, 3 * m), 1e-5);

    // Adaptation: episodes of 30 frames of history have keys; both paths fit the same way.
    model::AdaptOptions ao = model::AdaptOptions::with_steps(12);
    ao.history = 30;
    ao.max_seconds = 0;
    const auto demo = synthetic_motion(info, 90, 31);
    const model::Adaptation reference = torch_model->adapt(demo, ao);
    const AdaptedPredictor adapted = eigen_path->adapt(demo, ao);
    ASSERT_TRUE(adapted.predictor);
    EXPECT_EQ(adapted.episodes, reference.episodes);
    EXPECT_NEAR(adapted.loss_before, reference.loss_before, 1e-5 * reference.loss_before);
    EXPECT_NEAR(adapted.loss_after, reference.loss_after, 1e-3 * reference.loss_after);
    EXPECT_LT(adapted.loss_after, 0.9 * adapted.loss_before) << "adaptation did not fit the demonstration";
    const auto torch_adapted = make_torch_predictor(std::make_shared<const model::MotionModel>(reference.model.clone()), "m");
    auto ts = torch_adapted->new_state();
    const auto motion = synthetic_motion(info, info.config.history + 5, 9);
    auto es = eigen_path->new_state();
    for (Eigen::Index f = 0; f < motion.rows(); ++f) {
      torch_adapted->observe(*ts, motion.row(f).transpose());
      eigen_path->observe(*es, motion.row(f).transpose());
    }
    expect_close(adapted.predictor->rollout(*es, adapted.b, 3 * m), torch_adapted->rollout(*ts, reference.b, 3 * m), 1e-3);
  }
}

}  // namespace
}  // namespace stylecast::runtime
