#pragma once
// Torch side of the style classifier (model/style_classifier.hpp), shared by lib/src/model and
// the classifier's trainer in lib/src/train (through stylecast_model_internal).
#include <torch/torch.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/style_classifier.hpp"

namespace stylecast::model {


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
  Eigen::MatrixXf raw_features(const kinematics::PoseSequence& clip) const {
    kinematics::PoseSequence local = kinematics::to_local(skeleton, clip, 0);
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
  Eigen::MatrixXf features(const kinematics::PoseSequence& clip) const {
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

}  // namespace stylecast::model
