// The style classifier (style_classifier.hpp): features, network, training, directory.
#include "stylecast/train/style_classifier.hpp"

#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "../model/model_json.hpp"
#include "../model/weights_archive.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::train {
namespace {

using json = nlohmann::json;
using kinematics::PoseSequence;
constexpr int kFormatVersion = 1;

struct ClassifierNetImpl : torch::nn::Module {
  ClassifierNetImpl(int features, int channels, int labels) {
    auto conv = [&](int in, int dilation) {
      return torch::nn::Conv1d(torch::nn::Conv1dOptions(in, channels, 5).dilation(dilation).padding(2 * dilation));
    };
    c1 = register_module("c1", conv(features, 1));
    c2 = register_module("c2", conv(channels, 2));
    c3 = register_module("c3", conv(channels, 4));
    head = register_module("head", torch::nn::Linear(channels, labels));
  }
  /// x: (B, F, T) -> logits (B, labels). Mean over time: any clip length reads the same way.
  torch::Tensor forward(const torch::Tensor& x) {
    torch::Tensor h = torch::relu(c1->forward(x));
    h = torch::relu(c2->forward(h)) + h;
    h = torch::relu(c3->forward(h)) + h;
    return head->forward(h.mean(2));
  }
  torch::nn::Conv1d c1{nullptr}, c2{nullptr}, c3{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(ClassifierNet);

}  // namespace

struct StyleClassifier::Impl {
  kinematics::Skeleton skeleton;
  std::vector<std::string> labels;
  int clip_frames = 60, channels = 64;
  std::vector<int> pose_dims, velocity_dims;  // indices into the local layout
  Eigen::VectorXf mean, std;                  // per feature
  std::vector<Eigen::Vector3d> references;    // joint rotations relative to these (as the generator)
  std::string training_json = "{}";
  mutable ClassifierNet net{nullptr};

  int feature_count() const { return static_cast<int>(pose_dims.size() + velocity_dims.size()); }
  void build() {
    net = ClassifierNet(feature_count(), channels, static_cast<int>(labels.size()));
    net->eval();
  }

  /// Un-normalised features: one row per frame after the first.
  Eigen::MatrixXf raw_features(const PoseSequence& clip) const {
    PoseSequence local = kinematics::to_local(skeleton, clip, 0);
    kinematics::relative_to_references(local, references, false);
    const auto traj = kinematics::trajectory_dims(skeleton);
    Eigen::MatrixXf out(std::max<Eigen::Index>(0, local.rows() - 1), feature_count());
    for (Eigen::Index f = 1; f < local.rows(); ++f) {
      const Eigen::VectorXd v = kinematics::local_velocity(traj, local.row(f - 1).transpose(), local.row(f).transpose());
      int c = 0;
      for (int k : pose_dims) out(f - 1, c++) = static_cast<float>(local(f, k));
      for (int k : velocity_dims) out(f - 1, c++) = static_cast<float>(v[k]);
    }
    return out;
  }
  Eigen::MatrixXf features(const PoseSequence& clip) const {
    Eigen::MatrixXf x = raw_features(clip);
    x = (x.rowwise() - mean.transpose()).array().rowwise() / std.transpose().array();
    return x;
  }
  /// Rows of `x` (T x F) as a (1, F, T) tensor.
  static torch::Tensor to_input(const Eigen::MatrixXf& x) {
    // Eigen is column-major: x.data() is F-contiguous per feature... store as (F, T) row-major.
    torch::Tensor t = torch::empty({x.cols(), x.rows()});
    auto a = t.accessor<float, 2>();
    for (Eigen::Index f = 0; f < x.cols(); ++f)
      for (Eigen::Index r = 0; r < x.rows(); ++r) a[f][r] = x(r, f);
    return t.unsqueeze(0);
  }
};

StyleClassifier::StyleClassifier(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StyleClassifier::~StyleClassifier() = default;
StyleClassifier::StyleClassifier(StyleClassifier&&) noexcept = default;
StyleClassifier& StyleClassifier::operator=(StyleClassifier&&) noexcept = default;

const std::vector<std::string>& StyleClassifier::labels() const { return impl_->labels; }
const kinematics::Skeleton& StyleClassifier::skeleton() const { return impl_->skeleton; }
int StyleClassifier::clip_frames() const { return impl_->clip_frames; }
const std::string& StyleClassifier::training_json() const { return impl_->training_json; }

Eigen::MatrixXf StyleClassifier::features(const PoseSequence& clip) const {
  if (clip.cols() != kinematics::pose_dim(impl_->skeleton.joint_count()) || clip.rows() < 2 || !clip.allFinite())
    throw std::invalid_argument("style classifier: needs >= 2 finite frames of the classifier's skeleton");
  return impl_->features(clip);
}

Eigen::VectorXf StyleClassifier::probabilities(const PoseSequence& clip) const {
  const Eigen::MatrixXf x = features(clip);
  torch::NoGradGuard no_grad;
  const torch::Tensor p = torch::softmax(impl_->net->forward(Impl::to_input(x)), 1).squeeze(0).contiguous();
  Eigen::VectorXf out(p.numel());
  std::memcpy(out.data(), p.data_ptr<float>(), sizeof(float) * out.size());
  return out;
}

int StyleClassifier::classify(const PoseSequence& clip) const {
  const Eigen::VectorXf p = probabilities(clip);
  Eigen::Index best = 0;
  p.maxCoeff(&best);
  return static_cast<int>(best);
}

double ConfusionMatrix::accuracy() const {
  const double total = counts.sum();
  return total > 0 ? counts.trace() / total : 0.0;
}

double ConfusionMatrix::mean_recall() const {
  double sum = 0;
  int n = 0;
  for (Eigen::Index r = 0; r < counts.rows(); ++r) {
    const double row = counts.row(r).sum();
    if (row == 0) continue;
    sum += counts(r, r) / row;
    ++n;
  }
  return n > 0 ? sum / n : 0.0;
}

// ---------------------------------------------------------------------------------------
// Directory

namespace {
json vec_json(const Eigen::VectorXf& v) { return std::vector<float>(v.data(), v.data() + v.size()); }
Eigen::VectorXf json_vec(const json& j) {
  const auto v = j.get<std::vector<float>>();
  return Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size()));
}
}  // namespace

void StyleClassifier::save(const std::filesystem::path& dir) const {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), "cannot create the classifier directory: " + ec.message());
  const auto& m = *impl_;
  json j{{"format", "stylecast-style-classifier"},
         {"format_version", kFormatVersion},
         {"skeleton", model::skeleton_to_json(m.skeleton)},
         {"labels", m.labels},
         {"clip_frames", m.clip_frames},
         {"channels", m.channels},
         {"pose_dims", m.pose_dims},
         {"velocity_dims", m.velocity_dims},
         {"mean", vec_json(m.mean)},
         {"std", vec_json(m.std)}};
  json refs = json::array();
  for (const auto& r : m.references) refs.push_back({r.x(), r.y(), r.z()});
  j["rotation_references"] = refs;
  try {
    j["training"] = json::parse(m.training_json);
  } catch (const json::exception&) {
    j["training"] = m.training_json;
  }
  {
    std::ofstream os(dir / "classifier.json.tmp");
    os << j.dump(2) << "\n";
    if (!os) throw InputError((dir / "classifier.json").string(), "cannot write");
  }
  try {
    torch::serialize::OutputArchive archive;
    for (const auto& p : m.net->named_parameters()) archive.write(p.key(), p.value().detach());
    archive.save_to((dir / "weights.pt.tmp").string());
  } catch (const c10::Error& e) {
    throw InputError((dir / "weights.pt").string(), std::string("cannot write: ") + e.what_without_backtrace());
  }
  std::filesystem::rename(dir / "classifier.json.tmp", dir / "classifier.json", ec);
  if (!ec) std::filesystem::rename(dir / "weights.pt.tmp", dir / "weights.pt", ec);
  if (ec) throw InputError(dir.string(), "cannot move the classifier files into place: " + ec.message());
}

StyleClassifier StyleClassifier::load(const std::filesystem::path& dir) {
  const auto json_path = dir / "classifier.json", weights_path = dir / "weights.pt";
  std::ifstream is(json_path);
  if (!is) throw InputError(json_path.string(), "cannot open (a classifier directory holds classifier.json and weights.pt)");
  auto impl = std::make_unique<Impl>();
  try {
    const json j = json::parse(is);
    if (j.value("format", "") != "stylecast-style-classifier")
      throw std::invalid_argument("not a stylecast style classifier (\"format\" is not \"stylecast-style-classifier\")");
    const int version = model::json_int(j.at("format_version"), "format_version", 0, std::numeric_limits<int>::max());
    if (version != kFormatVersion)
      throw std::invalid_argument("format version " + std::to_string(version) + ", this build reads " +
                                  std::to_string(kFormatVersion));
    impl->skeleton = model::skeleton_from_json(j.at("skeleton"));
    impl->labels = j.at("labels").get<std::vector<std::string>>();
    impl->clip_frames = model::json_int(j.at("clip_frames"), "clip_frames", 2, 100000);
    impl->channels = model::json_int(j.at("channels"), "channels", 1, 2048);
    impl->pose_dims = model::json_ints(j.at("pose_dims"), "pose_dims", 0, std::numeric_limits<int>::max());
    impl->velocity_dims = model::json_ints(j.at("velocity_dims"), "velocity_dims", 0, std::numeric_limits<int>::max());
    impl->mean = json_vec(j.at("mean"));
    impl->std = json_vec(j.at("std"));
    for (const auto& r : j.at("rotation_references")) {
      const auto v = r.get<std::vector<double>>();
      if (v.size() != 3) throw std::invalid_argument("a rotation reference needs 3 values");
      impl->references.emplace_back(v[0], v[1], v[2]);
    }
    if (static_cast<int>(impl->references.size()) != impl->skeleton.joint_count())
      throw std::invalid_argument("one rotation reference per joint");
    impl->training_json = j.contains("training") ? j.at("training").dump() : "{}";
    const int L = kinematics::local_dim(impl->skeleton.joint_count());
    for (const auto* dims : {&impl->pose_dims, &impl->velocity_dims})
      for (int k : *dims)
        if (k < 0 || k >= L) throw std::invalid_argument("feature dim " + std::to_string(k) + " outside the layout");
    if (impl->labels.size() < 2 || impl->channels < 1 || impl->clip_frames < 2 ||
        impl->mean.size() != impl->feature_count() || impl->std.size() != impl->feature_count() ||
        !(impl->std.array() > 0).all())
      throw std::invalid_argument("inconsistent sizes (labels, channels, clip_frames, mean/std)");
  } catch (const json::exception& e) {
    throw InputError(json_path.string(), std::string("corrupt classifier metadata: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw InputError(json_path.string(), std::string("invalid classifier metadata: ") + e.what());
  }
  impl->build();
  model::check_weights_archive(weights_path);
  try {
    torch::serialize::InputArchive archive;
    archive.load_from(weights_path.string());
    torch::NoGradGuard no_grad;
    for (auto& p : impl->net->named_parameters()) {
      torch::Tensor v;
      if (!archive.try_read(p.key(), v)) throw InputError(weights_path.string(), "missing parameter " + p.key());
      if (v.sizes() != p.value().sizes()) throw InputError(weights_path.string(), "parameter " + p.key() + " has the wrong shape");
      p.value().copy_(v);
    }
  } catch (const InputError&) {
    throw;
  } catch (const c10::Error& e) {
    throw InputError(weights_path.string(), std::string("corrupt weights: ") + e.what_without_backtrace());
  } catch (const std::exception& e) {
    throw InputError(weights_path.string(), std::string("corrupt weights: ") + e.what());
  }
  return StyleClassifier(std::move(impl));
}

// ---------------------------------------------------------------------------------------
// Evaluation and training

ConfusionMatrix evaluate_classifier(const StyleClassifier& classifier, const std::vector<data::Take>& takes,
                                    const std::string& label, int stride) {
  ConfusionMatrix cm;
  cm.labels = classifier.labels();
  const int n = static_cast<int>(cm.labels.size()), W = classifier.clip_frames();
  cm.counts = Eigen::MatrixXi::Zero(n, n);
  for (const auto& take : takes) {
    const auto it = std::find(cm.labels.begin(), cm.labels.end(), take.label(label));
    if (it == cm.labels.end()) continue;
    const int truth = static_cast<int>(it - cm.labels.begin());
    const auto clip = data::load_take(take);
    for (int s = 0; s + W <= clip.frame_count(); s += std::max(1, stride))
      ++cm.counts(truth, classifier.classify(clip.poses.middleRows(s, W)));
  }
  return cm;
}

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
  best_model.impl_->training_json = summary.dump();
  best_model.save(out_dir);
  log << stop << " at step " << step << ": best validation accuracy " << best << " at step " << best_step
      << "; test split: accuracy " << cm.accuracy() << ", mean recall " << cm.mean_recall() << " over "
      << cm.counts.sum() << " clips of " << cfg.clip_frames << " frames\n"
      << format_matrix(cm);
  return best_model;
}

}  // namespace stylecast::train
