#pragma once
// The trained network in plain Eigen, shared by the node's Predictor (eigen_policy.cpp) and
// test-time adaptation (eigen_adaptation.cpp). Private to lib/src/runtime.
//
// Mirrors lib/src/model/torch/motion_model.cpp: features = [(pose - mean) / std ;
// velocity / velocity_std], torch's GRU gate order (r, z, n), the policy's decoder reads
// [pose features ; velocity features ; b]. Layout: one column per subject (or episode), so a
// batch step is a matrix-matrix product. Products go to BLAS (EIGEN_USE_BLAS, lib/CMakeLists).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/rotation.hpp"
#include "stylecast/model/adapt_options.hpp"
#include "stylecast/model/parameters.hpp"

namespace stylecast::runtime {

using PoseSequence = kinematics::PoseSequence;
using MatF = Eigen::MatrixXf;
using VecF = Eigen::VectorXf;

inline const MatF& param(const std::map<std::string, MatF>& p, const std::string& name) {
  auto it = p.find(name);
  if (it == p.end()) throw std::invalid_argument("eigen policy: the model has no parameter " + name);
  return it->second;
}

/// out = W x. A single column goes to BLAS as a matrix-vector product (sgemv), which at
/// batch 1 costs less than sgemm's packing. Several columns go to sgemm with beta = 0: Eigen's
/// own route zeroes the destination first and adds to it, a pass over out (W's rows x the batch)
/// for nothing, 3 % of a 400-subject tick. `x`: a matrix or a block of columns of one.
template <typename X>
void product(MatF& out, const MatF& W, const X& x) {
  out.resize(W.rows(), x.cols());
  if (x.cols() == 1) {
    out.col(0).noalias() = W * x.col(0);
    return;
  }
#ifdef EIGEN_USE_BLAS
  static_assert(!X::IsRowMajor, "product: x must be column-major");
  const int m = static_cast<int>(W.rows()), n = static_cast<int>(x.cols()), k = static_cast<int>(W.cols());
  const int lda = static_cast<int>(W.outerStride()), ldb = static_cast<int>(x.outerStride()), ldc = m;
  if (x.rows() != W.cols()) throw std::invalid_argument("product: sizes do not agree");
  const float one = 1.0f, zero = 0.0f;
  sgemm_("N", "N", &m, &n, &k, &one, W.data(), &lda, x.data(), &ldb, &zero, out.data(), &ldc);
#else
  out.noalias() = W * x;
#endif
}

struct Gru {
  MatF w_ih, w_hh;
  VecF b_ih, b_hh;
  int hidden = 0;

  Gru() = default;
  Gru(const std::map<std::string, MatF>& p, const std::string& prefix, const std::string& suffix)
      : w_ih(param(p, prefix + "weight_ih" + suffix)),
        w_hh(param(p, prefix + "weight_hh" + suffix)),
        b_ih(param(p, prefix + "bias_ih" + suffix)),
        b_hh(param(p, prefix + "bias_hh" + suffix)),
        hidden(static_cast<int>(w_hh.cols())) {}

  /// h <- GRU(x, h) for every column. gi, gh: scratch.
  template <typename X>
  void step(const X& x, MatF& h, MatF& gi, MatF& gh) const {
    project(x, gi);
    gates(gi, h, gh);
  }

  /// gi = W_ih x + b_ih. For the inputs of several time steps at once (one column each) this
  /// is one matrix-matrix product: W_ih is read once, not once per step.
  template <typename X>
  void project(const X& x, MatF& gi) const {
    product(gi, w_ih, x);
    gi.colwise() += b_ih;
  }

  /// h <- GRU given the input projection gi = W_ih x + b_ih (3H x B), which it overwrites:
  /// the gates are computed in place, with no temporaries on the per-frame path.
  void gates(MatF& gi, MatF& h, MatF& gh) const {
    const int H = hidden;
    product(gh, w_hh, h);
    gh.colwise() += b_hh;
    auto rz = gi.topRows(2 * H).array();  // r, z = sigmoid(W_i x + b_i + W_h h + b_h)
    rz = (rz + gh.topRows(2 * H).array()).logistic();
    auto n = gi.bottomRows(H).array();  // n = tanh(W_in x + b_in + r * (W_hn h + b_hn))
    n = (n + rz.topRows(H) * gh.bottomRows(H).array()).tanh();
    h.array() = (1.0f - rz.bottomRows(H)) * n + rz.bottomRows(H) * h.array();
  }
};

/// Every parameter and constant of the network, and the conversions its inputs go through.
/// Copyable: an adapted network is a copy with other decoder and head weights.
struct EigenNetwork {
  explicit EigenNetwork(const model::ModelParameters& m) : info_(m.info) {
    const auto& p = m.parameters;
    for (const auto& [name, value] : p) parameter_count_ += static_cast<std::size_t>(value.size());
    encoder_ = Gru(p, "policy.encoder.", "_l0");
    decoder_ = Gru(p, "policy.decoder.", "");
    head_w_ = param(p, "policy.head.weight");
    head_b_ = param(p, "policy.head.bias");
    behavior_ = Gru(p, "behavior.gru.", "_l0");
    behavior_head_w_ = param(p, "behavior.head.weight");
    behavior_head_b_ = param(p, "behavior.head.bias");
    const auto& n = info_.normalisation;
    dims_ = n.dims;
    D_ = static_cast<int>(dims_.size());
    mean_ = n.mean;
    std_ = n.std;
    vstd_ = n.velocity_std;
    mask_ = VecF::Ones(D_);
    const auto& c = info_.config;
    if (c.has_memory() && c.memory_from_demo)
      throw std::invalid_argument("eigen policy: a model whose memory is the demonstration (model.memory_source: demo) "
                                  "runs in libtorch only so far, not in the node");
    if (c.has_memory()) {
      memory_query_w_ = param(p, "policy.memory_query.weight");
      memory_key_w_ = param(p, "policy.memory_key.weight");
      if (c.memory_residual) memory_gate_ = param(p, "policy.memory_gate");
    }
    if (decoder_.w_ih.cols() != 2 * D_ + c.latent + (c.has_memory() ? D_ : 0))
      throw std::invalid_argument(c.has_memory()
                                      ? "eigen policy: the decoder's input is not [pose ; velocity ; b ; attended velocity]"
                                      : "eigen policy: the decoder's input is not [pose ; velocity ; b]");
    split_decoder_input();
    for (const auto& r : n.rotation_references) references_.push_back(kinematics::expmap_to_quaternion(r));
    if (info_.config.canonicalise) {
      const auto t = kinematics::trajectory_dims(info_.skeleton);
      auto index = [&](int k) { return static_cast<int>(std::find(dims_.begin(), dims_.end(), k) - dims_.begin()); };
      tf_ = index(t.forward);
      ts_ = index(t.side);
      th_ = index(t.heading);
      mask_[tf_] = mask_[ts_] = mask_[th_] = 0.0f;
    }
  }

  /// decoder_motion_w_ / decoder_style_w_ / decoder_memory_w_ from decoder_.w_ih (after the
  /// decoder changed).
  void split_decoder_input() {
    decoder_motion_w_ = decoder_.w_ih.leftCols(2 * D_);
    decoder_style_w_ = decoder_.w_ih.middleCols(2 * D_, info_.config.latent);
    if (info_.config.has_memory()) decoder_memory_w_ = decoder_.w_ih.rightCols(D_);
  }

  /// A history memory (ModelConfig::memory_keys, MotionModel::Impl::memory_of) over the velocity
  /// features of T frames, oldest first (D x T; frame 0's never read).
  struct Memory {
    MatF keys;    // keys x K
    MatF values;  // m D x K: the m frames after each key's sub-sequence, frame-major
    VecF tail;    // M D: the last M frames, the next window's query input
    MatF windows;        // M D x K: the keys' sub-sequences
    VecF query, scores;  // scratch of attend()
    MatF attended;  // D x m: the current window's attended velocity per step
    bool empty() const { return keys.cols() == 0; }
  };
  /// `velocities`: D x T, contiguous. No key (T <= M + m) leaves the memory empty.
  template <typename V>
  void memory_of(const V& velocities, Memory& out) const {
    const auto& c = info_.config;
    const int T = static_cast<int>(velocities.cols()), M = c.memory_query, m = c.window;
    const int K = std::max(0, c.memory_slots(T));
    if (K == 0) {
      out.keys.resize(c.memory_keys, 0);
      return;
    }
    // Consecutive frames of a column-major D x T matrix are one flat run: frames s .. s+M-1 are
    // column s of a (M D) x K view with outer stride D (overlapping columns, which BLAS does not
    // take: copied into `windows` first).
    using View = Eigen::Map<const MatF, 0, Eigen::OuterStride<>>;
    const float* v = velocities.data();
    out.windows = View(v + D_, M * D_, K, Eigen::OuterStride<>(D_));
    product(out.keys, memory_key_w_, out.windows);
    out.values = View(v + static_cast<Eigen::Index>(1 + M) * D_, m * D_, K, Eigen::OuterStride<>(D_));
    out.tail = Eigen::Map<const VecF>(v + static_cast<Eigen::Index>(T - M) * D_, M * D_);
  }
  /// memory.attended for the query input memory.tail (softmax over the keys).
  void attend(Memory& memory) const {
    const int m = info_.config.window;
    memory.query.noalias() = memory_query_w_ * memory.tail;
    memory.scores.noalias() = memory.keys.transpose() * memory.query;
    memory.scores *= 1.0f / std::sqrt(static_cast<float>(info_.config.memory_keys));
    memory.scores = (memory.scores.array() - memory.scores.maxCoeff()).exp().matrix();
    memory.scores /= memory.scores.sum();
    memory.attended.resize(D_, m);
    Eigen::Map<VecF>(memory.attended.data(), static_cast<Eigen::Index>(m) * D_).noalias() = memory.values * memory.scores;
  }
  /// The next query input after a window whose velocity features are `generated` (D x m).
  template <typename G>
  void advance_tail(Memory& memory, const G& generated) const {
    const int M = info_.config.memory_query, m = info_.config.window;
    if (m >= M) {
      for (int j = 0; j < M; ++j) memory.tail.segment(static_cast<Eigen::Index>(j) * D_, D_) = generated.col(m - M + j);
      return;
    }
    const Eigen::Index keep = static_cast<Eigen::Index>(M - m) * D_;
    float* t = memory.tail.data();
    std::copy(t + static_cast<Eigen::Index>(m) * D_, t + static_cast<Eigen::Index>(M) * D_, t);  // forward: no temporary
    for (int j = 0; j < m; ++j) memory.tail.segment(keep + static_cast<Eigen::Index>(j) * D_, D_) = generated.col(j);
  }

  /// Mean of q_phi(b | demo) over the first demo_length frames (pose_dim wide, >= 2 frames).
  Eigen::VectorXf encode_behavior(const PoseSequence& demo_in) const { return behavior_stats(demo_in).head(info_.config.latent); }
  /// Its mean and standard deviation (the head gives [mean ; log variance]).
  void encode_posterior(const PoseSequence& demo_in, VecF& mean, VecF& stddev) const {
    const VecF stats = behavior_stats(demo_in);
    const int Z = info_.config.latent;
    mean = stats.head(Z);
    stddev = (0.5f * stats.segment(Z, Z).array()).exp().matrix();
  }
  VecF behavior_stats(const PoseSequence& demo_in) const {
    if (demo_in.cols() != info_.pose_dim() || demo_in.rows() < 2 || !demo_in.allFinite())
      throw std::invalid_argument("encode_behavior: needs >= 2 finite frames of " + std::to_string(info_.pose_dim()) +
                                  " values");
    const Eigen::Index L = std::min<Eigen::Index>(demo_in.rows(), info_.config.demo_length);
    const MatF M = modelled_rows(model_rows(demo_in.topRows(L), 0, nullptr));  // D x L
    // Every frame's input projection in one product (W_ih read once, not L times: two thirds of
    // the encoder's work, and a node re-encodes a subject's style every second); only the
    // recurrent part is sequential.
    MatF x(2 * D_, L), projected;
    for (Eigen::Index t = 0; t < L; ++t) {
      x.col(t).head(D_) = pose_features(M.col(t));
      x.col(t).tail(D_) = velocity_features(M.col(t > 0 ? t - 1 : 0), M.col(t));
    }
    behavior_.project(x, projected);
    MatF h = MatF::Zero(behavior_.hidden, 1), gi, gh;
    for (Eigen::Index t = 0; t < L; ++t) {
      gi = projected.col(t);
      behavior_.gates(gi, h, gh);
    }
    return behavior_head_w_ * h.col(0) + behavior_head_b_;
  }

  VecF modelled(const Eigen::Ref<const Eigen::VectorXd>& pose) const {
    VecF v(D_);
    for (int i = 0; i < D_; ++i) v[i] = static_cast<float>(pose[dims_[i]]);
    return v;
  }
  MatF modelled_rows(const PoseSequence& poses) const {  // D x T
    MatF m(D_, poses.rows());
    for (Eigen::Index t = 0; t < poses.rows(); ++t)
      for (int i = 0; i < D_; ++i) m(i, t) = static_cast<float>(poses(t, dims_[i]));
    return m;
  }

  bool local() const { return th_ >= 0; }

  PoseSequence model_rows(const PoseSequence& poses, Eigen::Index reference, kinematics::CanonicalFrame* frame) const {
    return model::model_rows(info_, poses, reference, frame, references_.empty() ? nullptr : &references_);
  }
  PoseSequence world_rows(const PoseSequence& rows, const kinematics::CanonicalFrame& frame) const {
    return model::world_rows(info_, rows, frame, references_.empty() ? nullptr : &references_);
  }

  /// Rotates the horizontal components of every column of v by angle[column] about up.
  template <typename V, typename A>
  void rotate_horizontal(V&& v, const A& angle) const {
    for (Eigen::Index i = 0; i < v.cols(); ++i) {
      const float c = std::cos(angle[i]), s = std::sin(angle[i]);
      const float f = v(tf_, i), d = v(ts_, i);
      v(tf_, i) = c * f - s * d;
      v(ts_, i) = s * f + c * d;
    }
  }
  VecF pose_features(const VecF& pose) const { return (pose - mean_).cwiseQuotient(std_).cwiseProduct(mask_); }
  /// Velocity of `cur` after `prev` (local to prev's heading with local motion), raw and
  /// normalised as the networks read it.
  VecF local_delta(const VecF& prev, const VecF& cur) const {
    MatF v = cur - prev;
    if (local()) rotate_horizontal(v, Eigen::VectorXf::Constant(1, -prev[th_]));
    return v.col(0);
  }
  VecF velocity_features(const VecF& prev, const VecF& cur) const { return local_delta(prev, cur).cwiseQuotient(vstd_); }

  template <typename P, typename V, typename Out>
  void features_into(const P& pose, const V& velocity, Out&& x) const {  // pose, velocity: D x B
    x.topRows(D_) = ((pose.array().colwise() - mean_.array()).colwise() / std_.array()).colwise() * mask_.array();
    x.middleRows(D_, D_) = velocity.array().colwise() / vstd_.array();
  }

  model::ModelInfo info_;
  Gru encoder_, decoder_, behavior_;
  MatF head_w_, behavior_head_w_;
  MatF decoder_motion_w_, decoder_style_w_;  // the decoder's W_ih split: [pose ; velocity] | b | attended
  MatF decoder_memory_w_;                     // (empty without a history memory)
  MatF memory_query_w_, memory_key_w_;
  VecF memory_gate_;                 // ModelConfig::memory_residual (empty without)
  VecF head_b_, behavior_head_b_;
  std::vector<int> dims_;
  int D_ = 0;
  VecF mean_, std_, vstd_;
  VecF mask_;                        // 0 at the trajectory dims of local-motion models
  std::vector<Eigen::Quaterniond> references_;  // rotation references, converted once, not per frame
  int tf_ = -1, ts_ = -1, th_ = -1;  // their modelled indices (forward, side, heading)
  std::size_t parameter_count_ = 0;
};

/// What adapt_network produced.
struct NetworkAdaptation {
  EigenNetwork network;
  Eigen::VectorXf b;
  int steps = 0, episodes = 0;
  double loss_before = 0, loss_after = 0, seconds = 0;
};

/// Test-time adaptation (model::AdaptOptions, docs/MODEL.md) of a copy of `network` to `demo`:
/// the same episodes, loss, Adam steps and pull as MotionModel::adapt, with the gradients by
/// hand (backpropagation through the decoder's rollout and the encoder's feedback of each
/// window). @throws std::invalid_argument as MotionModel::adapt does.
NetworkAdaptation adapt_network(const EigenNetwork& network, const PoseSequence& demo, const model::AdaptOptions& options);

}  // namespace stylecast::runtime
