// Training the style classifier (train/classifier_training.hpp).
#include "stylecast/train/classifier_training.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "style_classifier_impl.hpp"  // stylecast_model_internal
#include "stylecast/common/error.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::train {

using json = nlohmann::json;
using kinematics::PoseSequence;
using model::ConfusionMatrix;
using model::StyleClassifier;

namespace {

struct LabelledFeatures {
  Eigen::MatrixXf x;  // frames - 1 x F, normalised
  int label = 0;
};

std::string format_matrix(const ConfusionMatrix& cm) {
  std::ostringstream os;
  os << std::setw(12) << "true \\ pred";
  for (const auto& l : cm.labels) os << std::setw(10) << l.substr(0, 9);
  os << "   recall\n";
  for (Eigen::Index r = 0; r < cm.counts.rows(); ++r) {
    os << std::setw(12) << cm.labels[r];
    for (Eigen::Index c = 0; c < cm.counts.cols(); ++c) os << std::setw(10) << cm.counts(r, c);
    const double row = cm.counts.row(r).sum();
    os << std::setw(9) << std::fixed << std::setprecision(2) << (row > 0 ? cm.counts(r, r) / row : 0.0) << "\n";
  }
  return os.str();
}

}  // namespace

StyleClassifier train_classifier(const ClassifierConfig& cfg, const std::filesystem::path& out_dir,
                                 std::ostream* progress) {
  std::ostream null_stream(nullptr);
  std::ostream& log = progress ? *progress : null_stream;
  torch::set_num_threads(std::max(1, cfg.threads));
  torch::manual_seed(cfg.seed);

  // The generator's own split and validation takes: one rule for both (trainer.cpp).
  TrainerConfig tc;
  tc.data.kind = "bvh";
  tc.data.dir = cfg.data_dir;
  tc.data.pattern = cfg.pattern;
  tc.data.test_fraction = cfg.test_fraction;
  tc.data.bvh_val_fraction = cfg.val_fraction;
  tc.model.history = cfg.clip_frames;
  tc.model.horizon = 1;
  tc.source = cfg.data_dir;
  const TrainingData data = load_training_data(tc);
  const data::TakeNamePattern pattern(cfg.pattern);
  auto label_of = [&](const std::string& file_name) {
    const auto labels = pattern.match(file_name);
    if (!labels || !labels->count(cfg.label))
      throw InputError(file_name, "file name does not carry the label '" + cfg.label + "' (pattern " + cfg.pattern + ")");
    return labels->at(cfg.label);
  };

  auto impl = std::make_unique<StyleClassifier::Impl>();
  impl->skeleton = data.skeleton;
  impl->clip_frames = cfg.clip_frames;
  impl->channels = cfg.channels;
  std::map<std::string, int> label_index;
  for (const auto& t : data.train) label_index.emplace(label_of(t.name), 0);
  for (auto& [name, index] : label_index) {
    index = static_cast<int>(impl->labels.size());
    impl->labels.push_back(name);
  }
  if (impl->labels.size() < 2) throw InputError(cfg.data_dir.string(), "fewer than two labels in the training takes");

  // Feature dims: every local dim with variance; the pose part without the trajectory and
  // without the root's height, whose level tells the actor (three actors share the styles
  // out between them, data README), not the way of moving. The statistics come from whole
  // training takes (features do not depend on the reference).
  const int height = kinematics::translation_index() + data.skeleton.up_axis;
  const auto traj = kinematics::trajectory_dims(data.skeleton);
  const int L = kinematics::local_dim(data.skeleton.joint_count());
  {
    std::vector<PoseSequence> locals;
    for (const auto& t : data.train) locals.push_back(kinematics::to_local(data.skeleton, t.poses, 0));
    impl->references = kinematics::mean_joint_rotations(locals, data.skeleton.joint_count());
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(L), sq = Eigen::VectorXd::Zero(L);
    double n = 0;
    for (auto& local : locals) {
      kinematics::relative_to_references(local, impl->references, false);
      for (Eigen::Index f = 0; f < local.rows(); ++f) {
        sum += local.row(f).transpose();
        sq += local.row(f).transpose().cwiseAbs2();
        n += 1;
      }
    }
    const Eigen::VectorXd var = sq / n - (sum / n).cwiseAbs2();
    for (int k = 0; k < L; ++k) {
      if (var[k] < 1e-8) continue;
      impl->velocity_dims.push_back(k);
      if (k != traj.forward && k != traj.side && k != traj.heading && k != height) impl->pose_dims.push_back(k);
    }
  }
  const int F = impl->feature_count();
  impl->mean = Eigen::VectorXf::Zero(F);
  impl->std = Eigen::VectorXf::Ones(F);
  auto featurise = [&](const std::vector<TrainingTake>& takes) {
    std::vector<LabelledFeatures> out;
    for (const auto& t : takes) out.push_back({impl->raw_features(t.poses), label_index.at(label_of(t.name))});
    return out;
  };
  std::vector<LabelledFeatures> train = featurise(data.train), val = featurise(data.validation);
  {
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(F), sq = Eigen::VectorXd::Zero(F);
    double n = 0;
    for (const auto& t : train) {
      sum += t.x.cast<double>().colwise().sum().transpose();
      sq += t.x.cast<double>().array().square().colwise().sum().matrix().transpose();
      n += t.x.rows();
    }
    const Eigen::VectorXd mean = sum / n;
    impl->mean = mean.cast<float>();
    impl->std = (sq / n - mean.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt().cwiseMax(1e-3).cast<float>();
    for (auto* set : {&train, &val})
      for (auto& t : *set) t.x = (t.x.rowwise() - impl->mean.transpose()).array().rowwise() / impl->std.transpose().array();
  }
  impl->build();
  impl->net->train();
  log << "style classifier: " << train.size() << " training and " << val.size() << " validation takes, "
      << impl->labels.size() << " labels, " << F << " features per frame, clips of " << cfg.clip_frames << " frames\n";

  // Balanced sampling: a label, then one of its takes, then a clip.
  std::vector<std::vector<int>> by_label(impl->labels.size());
  for (int i = 0; i < static_cast<int>(train.size()); ++i)
    if (train[i].x.rows() >= cfg.clip_frames - 1) by_label[train[i].label].push_back(i);
  std::mt19937_64 rng(cfg.seed);
  const int T = cfg.clip_frames - 1;  // feature rows per clip
  auto batch_of = [&](int B, torch::Tensor& x, torch::Tensor& y) {
    x = torch::empty({B, F, T});
    y = torch::empty({B}, torch::kLong);
    auto ax = x.accessor<float, 3>();
    auto ay = y.accessor<long, 1>();
    for (int b = 0; b < B; ++b) {
      int label;
      do label = std::uniform_int_distribution<int>(0, static_cast<int>(by_label.size()) - 1)(rng);
      while (by_label[label].empty());
      const auto& take = train[by_label[label][std::uniform_int_distribution<std::size_t>(0, by_label[label].size() - 1)(rng)]];
      const int s = std::uniform_int_distribution<int>(0, static_cast<int>(take.x.rows()) - T)(rng);
      for (int f = 0; f < F; ++f)
        for (int t = 0; t < T; ++t) ax[b][f][t] = take.x(s + t, f);
      ay[b] = take.label;
    }
  };
  auto val_accuracy = [&]() {
    torch::NoGradGuard no_grad;
    impl->net->eval();
    double right = 0, total = 0;
    for (const auto& t : val)
      for (int s = 0; s + T <= t.x.rows(); s += T / 2) {
        const torch::Tensor logits = impl->net->forward(StyleClassifier::Impl::to_input(t.x.middleRows(s, T)));
        right += logits.argmax(1).item<long>() == t.label;
        total += 1;
      }
    impl->net->train();
    return total > 0 ? right / total : 0.0;
  };

  torch::optim::AdamW opt(impl->net->parameters(), torch::optim::AdamWOptions(cfg.lr).weight_decay(1e-4));
  std::filesystem::create_directories(out_dir);
  std::ofstream csv(out_dir / "train_log.csv");
  csv << "step,elapsed_s,lr,loss,train_accuracy,val_accuracy\n";
  const auto t0 = std::chrono::steady_clock::now();
  auto elapsed = [&] { return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(); };
  double best = -1, acc_loss = 0, acc_right = 0, acc_n = 0;
  int best_step = 0, step = 0;
  std::string stop = "finished";
  for (step = 1; step <= cfg.steps; ++step) {
    if (cfg.max_minutes > 0 && elapsed() > cfg.max_minutes * 60) {
      stop = "max_minutes reached";
      --step;
      break;
    }
    const double lr = cfg.lr * (0.05 + 0.95 * 0.5 * (1 + std::cos(M_PI * step / cfg.steps)));
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(g.options()).lr(lr);
    torch::Tensor x, y;
    batch_of(cfg.batch, x, y);
    const torch::Tensor logits = impl->net->forward(x);
    const torch::Tensor loss = torch::nn::functional::cross_entropy(logits, y);
    opt.zero_grad();
    loss.backward();
    opt.step();
    acc_loss += loss.item<double>() * cfg.batch;
    acc_right += (logits.argmax(1) == y).sum().item<double>();
    acc_n += cfg.batch;
    const bool validate = step % cfg.validate_every == 0 || step == cfg.steps;
    double v = NAN;
    if (validate) {
      v = val_accuracy();
      if (v > best) {
        best = v;
        best_step = step;
        impl->net->eval();
        StyleClassifier(std::make_unique<StyleClassifier::Impl>(*impl)).save(out_dir);
        impl->net->train();
      }
    }
    if (step % cfg.log_every == 0 || validate) {
      log << "step " << step << "/" << cfg.steps << std::fixed << std::setprecision(4) << "  loss " << acc_loss / acc_n
          << "  train acc " << acc_right / acc_n;
      if (best >= 0) log << "  val acc " << (validate ? v : best) << " (best " << best << " @" << best_step << ")";
      log << "  " << std::setprecision(1) << step / std::max(elapsed(), 1e-9) << " steps/s\n"
          << std::flush;
      csv << step << "," << elapsed() << "," << lr << "," << acc_loss / acc_n << "," << acc_right / acc_n << ",";
      if (validate) csv << v;
      csv << "\n" << std::flush;
      acc_loss = acc_right = acc_n = 0;
    }
  }
  step = std::min(step, cfg.steps);
  // The best by validation accuracy, judged once on the test split.
  StyleClassifier best_model = StyleClassifier::load(out_dir);
  const auto takes = data::list_takes(cfg.data_dir, cfg.pattern);
  data::TakeSplitOptions split_opt;
  split_opt.test_fraction = cfg.test_fraction;
  const auto split = data::split_takes(takes, split_opt);
  const ConfusionMatrix cm = evaluate_classifier(best_model, split.test, cfg.label, cfg.clip_frames / 2);
  json summary{{"data", data.summary},
               {"label", cfg.label},
               {"steps_done", step},
               {"stop_reason", stop},
               {"best_step", best_step},
               {"best_validation_accuracy", best},
               {"test_accuracy", cm.accuracy()},
               {"test_mean_recall", cm.mean_recall()},
               {"test_clips", cm.counts.sum()},
               {"test_confusion", [&] {
                  json rows = json::array();
                  for (Eigen::Index r = 0; r < cm.counts.rows(); ++r) {
                    std::vector<int> row(cm.counts.cols());
                    for (Eigen::Index c = 0; c < cm.counts.cols(); ++c) row[c] = cm.counts(r, c);
                    rows.push_back(row);
                  }
                  return rows;
                }()},
               {"wall_s", elapsed()},
               {"seed", cfg.seed}};
  best_model.impl().training_json = summary.dump();
  best_model.save(out_dir);
  log << stop << " at step " << step << ": best validation accuracy " << best << " at step " << best_step
      << "; test split: accuracy " << cm.accuracy() << ", mean recall " << cm.mean_recall() << " over "
      << cm.counts.sum() << " clips of " << cfg.clip_frames << " frames\n"
      << format_matrix(cm);
  return best_model;
}

}  // namespace stylecast::train
