// The trained network in plain Eigen (see eigen_policy.hpp). Layout: one column per subject,
// so a batch step is a matrix-matrix product. Mirrors lib/src/model/motion_model.cpp:
// features = [(pose - mean) / std ; velocity / velocity_std], torch's GRU gate order (r, z, n).
// Matrix products go to BLAS (see lib/CMakeLists.txt); only this file does float GEMMs.
#define EIGEN_USE_BLAS
#include "stylecast/runtime/eigen_policy.hpp"

#include <algorithm>
#include <deque>
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/model/parameters.hpp"

namespace stylecast::runtime {
namespace {

using MatF = Eigen::MatrixXf;
using VecF = Eigen::VectorXf;

const MatF& param(const std::map<std::string, MatF>& p, const std::string& name) {
  auto it = p.find(name);
  if (it == p.end()) throw std::invalid_argument("eigen policy: the model has no parameter " + name);
  return it->second;
}

/// out = W x. A single column goes to BLAS as a matrix-vector product (sgemv), which at
/// batch 1 costs less than sgemm's packing.
template <typename X>
void product(MatF& out, const MatF& W, const X& x) {
  if (x.cols() == 1) {
    out.resize(W.rows(), 1);
    out.col(0).noalias() = W * x.col(0);
  } else {
    out.noalias() = W * x;
  }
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

class EigenState final : public PredictorState {
 public:
  long frames_observed() const override { return count; }
  long count = 0;
  // The last observed frame, converted once: its model row relative to itself (model_dim,
  // for the held dims of the output), its modelled dims, its canonical frame (world position
  // and heading), and its velocity after the frame before (raw, local with local motion).
  Eigen::VectorXd row;
  VecF modelled, velocity;
  kinematics::CanonicalFrame frame;
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();
  // The encoder state, and the input features of observed frames not yet stepped into it
  // (stepped for all subjects at once at the next rollout).
  mutable VecF h;
  mutable std::vector<VecF> pending;
  // A model whose encoder does not run on (ModelConfig::encoder_runs_on): the input features
  // of the last `history` frames, re-encoded from a zero state for every window.
  std::deque<VecF> recent_inputs;
};

class EigenPredictor final : public Predictor {
 public:
  EigenPredictor(const model::MotionModel& m, std::string id, int threads)
      : info_(m.info()), id_(std::move(id)), threads_(std::max(1, threads)) {
    const auto p = model::export_parameters(m);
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
    if (decoder_.w_ih.cols() != 2 * D_ + info_.config.latent)
      throw std::invalid_argument("eigen policy: the decoder's input is not [pose ; velocity ; b]");
    decoder_motion_w_ = decoder_.w_ih.leftCols(2 * D_);
    decoder_style_w_ = decoder_.w_ih.rightCols(info_.config.latent);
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

  const kinematics::Skeleton& skeleton() const override { return info_.skeleton; }
  void check_skeleton(const kinematics::Skeleton& s, const std::string& source) const override {
    if (model::skeleton_signature(s) == model::skeleton_signature(info_.skeleton)) return;
    const auto& mine = info_.skeleton;
    throw InputError(source, "skeleton does not match the model " + id_ + " (" + std::to_string(s.joint_count()) +
                                 " joints" + (s.joint_count() > 0 ? ", root " + s.joint_names[0] : std::string()) +
                                 " vs the model's " + std::to_string(mine.joint_count()) + " joints, root " +
                                 mine.joint_names[0] + ")");
  }
  double frame_time_s() const override { return info_.frame_time_s; }
  int window() const override { return info_.config.window; }
  int latent() const override { return info_.config.latent; }
  int history() const override { return info_.config.history; }
  int demo_length() const override { return info_.config.demo_length; }
  int demo_min() const override { return info_.config.demo_min; }
  std::string model_id() const override { return id_; }
  std::string backend() const override {
    return std::string("eigen + BLAS, batched") + (threads_ > 1 ? ", " + std::to_string(threads_) + " BLAS threads" : "");
  }

  std::unique_ptr<PredictorState> new_state() const override {
    auto s = std::make_unique<EigenState>();
    s->h = VecF::Zero(info_.config.hidden);
    return s;
  }

  void observe(PredictorState& state_in, const Eigen::Ref<const Eigen::VectorXd>& pose) const override {
    auto& s = static_cast<EigenState&>(state_in);
    if (pose.size() != info_.pose_dim())
      throw std::invalid_argument("observe: pose has " + std::to_string(pose.size()) + " values, the model needs " +
                                  std::to_string(info_.pose_dim()));
    if (!pose.allFinite()) throw std::invalid_argument("observe: pose is not finite");
    // This frame in its own terms (one conversion a frame); the step from the previous frame
    // is what to_local of the pair and local_velocity give: the invariant dims' difference, the
    // root's displacement in the previous heading frame and the turn (MotionModel::observe).
    kinematics::CanonicalFrame frame;
    const PoseSequence row = model_rows(PoseSequence(pose.transpose()), 0, &frame);
    const MatF M = modelled_rows(row);
    VecF velocity = s.count > 0 ? VecF(M.col(0) - s.modelled) : VecF::Zero(D_);
    const Eigen::Vector3d translation = pose.segment<3>(kinematics::translation_index());
    if (local() && s.count > 0) {
      const int up = info_.skeleton.up_axis;
      const Eigen::Vector3d step =
          Eigen::AngleAxisd(-s.frame.heading_rad, Eigen::Vector3d::Unit(up)) * (translation - s.translation);
      velocity[tf_] = static_cast<float>(step[(up + 1) % 3]);
      velocity[ts_] = static_cast<float>(step[(up + 2) % 3]);
      velocity[th_] = static_cast<float>(std::remainder(frame.heading_rad - s.frame.heading_rad, 2.0 * M_PI));
    }
    VecF x(2 * D_);
    x.head(D_) = pose_features(M.col(0));
    x.tail(D_) = velocity.cwiseQuotient(vstd_);
    if (info_.config.encoder_runs_on()) {
      s.pending.push_back(std::move(x));
    } else {
      s.recent_inputs.push_back(std::move(x));
      while (s.recent_inputs.size() > static_cast<std::size_t>(info_.config.history)) s.recent_inputs.pop_front();
    }
    s.row = row.row(0).transpose();
    s.modelled = M.col(0);
    s.velocity = std::move(velocity);
    s.frame = frame;
    s.translation = translation;
    ++s.count;
    if (s.pending.size() >= 64) flush_pending({&s});  // a subject nobody asks for windows
  }

  Eigen::VectorXf encode_behavior(const PoseSequence& demo_in) const override {
    if (demo_in.cols() != info_.pose_dim() || demo_in.rows() < 2 || !demo_in.allFinite())
      throw std::invalid_argument("encode_behavior: needs >= 2 finite frames of " + std::to_string(info_.pose_dim()) +
                                  " values");
    const Eigen::Index L = std::min<Eigen::Index>(demo_in.rows(), info_.config.demo_length);
    const MatF M = modelled_rows(model_rows(demo_in.topRows(L), 0, nullptr));  // D x L
    MatF h = MatF::Zero(behavior_.hidden, 1), gi, gh;
    VecF x(2 * D_);
    for (Eigen::Index t = 0; t < L; ++t) {
      x.head(D_) = pose_features(M.col(t));
      x.tail(D_) = velocity_features(M.col(t > 0 ? t - 1 : 0), M.col(t));
      behavior_.step(x, h, gi, gh);
    }
    const VecF stats = behavior_head_w_ * h.col(0) + behavior_head_b_;
    return stats.head(info_.config.latent);
  }

  PoseSequence rollout(const PredictorState& state, const Eigen::VectorXf& b, int frames) const override {
    std::vector<PoseSequence> out;
    rollout_batch({&state}, {&b}, frames, out);
    return std::move(out[0]);
  }

  void rollout_batch(const std::vector<const PredictorState*>& states, const std::vector<const Eigen::VectorXf*>& styles,
                     int frames, std::vector<PoseSequence>& out) const override {
    const std::size_t B = states.size();
    if (styles.size() != B) throw std::invalid_argument("rollout_batch: one style per state");
    for (std::size_t i = 0; i < B; ++i) {
      if (states[i]->frames_observed() < 1) throw std::invalid_argument("rollout: the state has observed no frame");
      if (styles[i]->size() != info_.config.latent) throw std::invalid_argument("rollout: b has the wrong size");
    }
    if (frames < 0) throw std::invalid_argument("rollout: negative frame count");
    out.assign(B, PoseSequence());
    // One batch: BLAS parallelises the large products itself (set_inference_threads); our own
    // threads calling an OpenMP BLAS concurrently oversubscribe the cores.
    run_chunk(states, styles, frames, out, 0, B);
  }

 private:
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

  template <typename Out>
  void features_into(const MatF& pose, const MatF& velocity, Out&& x) const {  // pose, velocity: D x B
    x.topRows(D_) = ((pose.array().colwise() - mean_.array()).colwise() / std_.array()).colwise() * mask_.array();
    x.middleRows(D_, D_) = velocity.array().colwise() / vstd_.array();
  }

  /// Steps the pending frames of the states into their encoder states, all states at once.
  void flush_pending(const std::vector<const EigenState*>& states) const {
    std::size_t steps = 0;
    for (const auto* s : states) steps = std::max(steps, s->pending.size());
    if (steps == 0) return;
    const int B = static_cast<int>(states.size()), H = encoder_.hidden;
    // Every pending frame's input projection in one product; only the recurrent part is
    // sequential.
    std::vector<Eigen::Index> first(B);
    Eigen::Index total = 0;
    for (int i = 0; i < B; ++i) {
      first[i] = total;
      total += static_cast<Eigen::Index>(states[i]->pending.size());
    }
    MatF x(2 * D_, total), projected;
    for (int i = 0; i < B; ++i)
      for (std::size_t t = 0; t < states[i]->pending.size(); ++t) x.col(first[i] + t) = states[i]->pending[t];
    encoder_.project(x, projected);
    MatF h(H, B), gi = MatF::Zero(3 * H, B), gh;
    for (int i = 0; i < B; ++i) h.col(i) = states[i]->h;
    MatF before;
    for (std::size_t t = 0; t < steps; ++t) {
      // States with fewer pending frames than the longest keep their h from here on.
      bool partial = false;
      for (int i = 0; i < B; ++i) {
        if (t < states[i]->pending.size()) gi.col(i) = projected.col(first[i] + t);
        else partial = true;
      }
      if (partial) before = h;
      encoder_.gates(gi, h, gh);
      if (!partial) continue;
      for (int i = 0; i < B; ++i)
        if (t >= states[i]->pending.size()) h.col(i) = before.col(i);
    }
    for (int i = 0; i < B; ++i) {
      states[i]->h = h.col(i);
      states[i]->pending.clear();
    }
  }

  void run_chunk(const std::vector<const PredictorState*>& states, const std::vector<const Eigen::VectorXf*>& styles,
                 int frames, std::vector<PoseSequence>& out, std::size_t lo, std::size_t hi) const {
    const int B = static_cast<int>(hi - lo);
    if (B <= 0) return;
    const auto& cfg = info_.config;
    const int H = cfg.hidden, Z = cfg.latent, m = cfg.window;
    {
      std::vector<const EigenState*> batch;
      for (std::size_t i = lo; i < hi; ++i) {
        const auto* s = static_cast<const EigenState*>(states[i]);
        if (!info_.config.encoder_runs_on()) {
          // The last `history` frames as MotionModel::rollout(history) reads them: from a zero
          // state, the first frame without a velocity.
          s->h = VecF::Zero(H);
          s->pending.assign(s->recent_inputs.begin(), s->recent_inputs.end());
          s->pending.front().tail(D_).setZero();
        }
        batch.push_back(s);
      }
      flush_pending(batch);
    }
    // Per subject: the last frame relative to itself (the rollout's frame) and its velocity.
    MatF h(H, B), gi, gh, x(2 * D_, B), styles_in(Z, B), style_part;
    MatF pose(D_, B), velocity(D_, B);
    for (int i = 0; i < B; ++i) {
      const auto& s = static_cast<const EigenState&>(*states[lo + i]);
      pose.col(i) = s.modelled;
      velocity.col(i) = s.velocity;
      styles_in.col(i) = *styles[lo + i];
      h.col(i) = s.h;
    }
    // The decoder reads [pose ; velocity ; b]; b is the same for every step of the rollout, so
    // its part of the input projection (with the bias) is computed once.
    product(style_part, decoder_style_w_, styles_in);
    style_part.colwise() += decoder_.b_ih;
    std::vector<MatF> generated;  // frames of D x B
    generated.reserve(frames);
    MatF hd, head_out(D_, B), xe(2 * D_, m * B), projected;
    for (int done = 0; done < frames; done += m) {
      hd = h;
      const MatF window_start = pose;
      for (int k = 0; k < m; ++k) {
        features_into(pose, velocity, x);
        product(gi, decoder_motion_w_, x);
        gi += style_part;
        decoder_.gates(gi, hd, gh);
        product(head_out, head_w_, hd);
        head_out.colwise() += head_b_;
        velocity = head_out.array().colwise() * vstd_.array();
        if (local()) {  // local velocity: into the world through the current heading
          MatF step = velocity;
          rotate_horizontal(step, VecF(pose.row(th_).transpose()));
          pose += step;
        } else {
          pose += velocity;
        }
        generated.push_back(pose);
      }
      if (done + m < frames) {  // feed the window back into the encoder, projected at once
        for (int k = 0; k < m; ++k) {
          const MatF& cur = generated[done + k];
          const MatF& prev = k > 0 ? generated[done + k - 1] : window_start;
          MatF v = cur - prev;
          if (local()) rotate_horizontal(v, VecF(-prev.row(th_).transpose()));
          auto block = xe.middleCols(k * B, B);
          features_into(cur, v, block);
        }
        encoder_.project(xe, projected);
        for (int k = 0; k < m; ++k) {
          gi = projected.middleCols(k * B, B);
          encoder_.gates(gi, h, gh);
        }
      }
    }
    for (int i = 0; i < B; ++i) {
      const auto& s = static_cast<const EigenState&>(*states[lo + i]);
      PoseSequence o(frames, info_.model_dim());
      for (int f = 0; f < frames; ++f) {
        o.row(f) = s.row.transpose();
        for (int d = 0; d < D_; ++d) o(f, dims_[d]) = generated[f](d, i);
      }
      out[lo + i] = world_rows(o, s.frame);
    }
  }

  model::ModelInfo info_;
  std::string id_;
  int threads_;
  Gru encoder_, decoder_, behavior_;
  MatF head_w_, behavior_head_w_;
  MatF decoder_motion_w_, decoder_style_w_;  // the decoder's W_ih split: [pose ; velocity] | b
  VecF head_b_, behavior_head_b_;
  std::vector<int> dims_;
  int D_ = 0;
  VecF mean_, std_, vstd_;
  VecF mask_;                        // 0 at the trajectory dims of local-motion models
  std::vector<Eigen::Quaterniond> references_;  // rotation references, converted once, not per frame
  int tf_ = -1, ts_ = -1, th_ = -1;  // their modelled indices (forward, side, heading)
};

}  // namespace

std::unique_ptr<Predictor> make_eigen_predictor(const model::MotionModel& model, std::string model_id, int threads) {
  return std::make_unique<EigenPredictor>(model, std::move(model_id), threads);
}

}  // namespace stylecast::runtime
