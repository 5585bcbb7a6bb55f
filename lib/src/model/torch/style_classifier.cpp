// The style classifier (model/style_classifier.hpp): features, inference, directory, evaluation.
#include "stylecast/model/style_classifier.hpp"

#include <algorithm>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>

#include "internal/model_files.hpp"
#include "internal/style_classifier_impl.hpp"
#include "model_json.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::model {
namespace {

using json = nlohmann::json;
using kinematics::PoseSequence;
constexpr int kFormatVersion = 1;

}  // namespace

StyleClassifier::StyleClassifier(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
StyleClassifier::~StyleClassifier() = default;
StyleClassifier::StyleClassifier(StyleClassifier&&) noexcept = default;
StyleClassifier& StyleClassifier::operator=(StyleClassifier&&) noexcept = default;
StyleClassifier::Impl& StyleClassifier::impl() { return *impl_; }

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

void StyleClassifier::save(const std::filesystem::path& dir) const {
  const auto& m = *impl_;
  json j{{"format", "stylecast-style-classifier"},
         {"format_version", kFormatVersion},
         {"skeleton", skeleton_to_json(m.skeleton)},
         {"labels", m.labels},
         {"clip_frames", m.clip_frames},
         {"channels", m.channels},
         {"pose_dims", m.pose_dims},
         {"velocity_dims", m.velocity_dims},
         {"mean", float_vector_json(m.mean)},
         {"std", float_vector_json(m.std)}};
  j["rotation_references"] = rotation_references_json(m.references);
  j["training"] = training_summary_json(m.training_json);
  NamedTensors parameters;
  for (const auto& p : m.net->named_parameters()) parameters.emplace_back(p.key(), p.value());
  write_network_directory(dir, "classifier.json", j, parameters, "classifier");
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
    const int version = json_int(j.at("format_version"), "format_version", 0, std::numeric_limits<int>::max());
    if (version != kFormatVersion)
      throw std::invalid_argument("format version " + std::to_string(version) + ", this build reads " +
                                  std::to_string(kFormatVersion));
    impl->skeleton = skeleton_from_json(j.at("skeleton"));
    impl->labels = j.at("labels").get<std::vector<std::string>>();
    impl->clip_frames = json_int(j.at("clip_frames"), "clip_frames", 2, 100000);
    impl->channels = json_int(j.at("channels"), "channels", 1, 2048);
    impl->pose_dims = json_ints(j.at("pose_dims"), "pose_dims", 0, std::numeric_limits<int>::max());
    impl->velocity_dims = json_ints(j.at("velocity_dims"), "velocity_dims", 0, std::numeric_limits<int>::max());
    impl->mean = json_float_vector(j.at("mean"));
    impl->std = json_float_vector(j.at("std"));
    impl->references = json_rotation_references(j.at("rotation_references"));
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
  NamedTensors parameters;
  for (const auto& p : impl->net->named_parameters()) parameters.emplace_back(p.key(), p.value());
  read_weights(weights_path, parameters, "classifier.json");
  return StyleClassifier(std::move(impl));
}

// ---------------------------------------------------------------------------------------
// Evaluation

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

}  // namespace stylecast::model
