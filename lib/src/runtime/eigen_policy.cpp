// The node's Predictor on the Eigen network (eigen_network.hpp): per-subject states, the
// encoder stepped for all subjects at once, windows of many subjects as one batch.
// Matrix products go to BLAS (see lib/CMakeLists.txt).
#define EIGEN_USE_BLAS
#include "stylecast/runtime/eigen_policy.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <deque>
#include <stdexcept>

#include "eigen_network.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::runtime {
namespace {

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

class EigenPredictor final : public Predictor, private EigenNetwork {
 public:
  EigenPredictor(const EigenNetwork& network, std::string id, int threads)
      : EigenNetwork(network), id_(std::move(id)), threads_(std::max(1, threads)) {}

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

  Eigen::VectorXf encode_behavior(const PoseSequence& demo) const override { return EigenNetwork::encode_behavior(demo); }
  StylePosterior encode_posterior(const PoseSequence& demo) const override {
    StylePosterior p;
    EigenNetwork::encode_posterior(demo, p.mean, p.stddev);
    return p;
  }

  AdaptedPredictor adapt(const PoseSequence& demo, const model::AdaptOptions& options) const override {
    NetworkAdaptation a = adapt_network(*this, demo, options);
    auto predictor = std::make_unique<EigenPredictor>(a.network, id_, threads_);
    return adapted_predictor(std::move(predictor), std::move(a));
  }
  std::size_t parameter_bytes() const override { return parameter_count_ * sizeof(float); }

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
    // One batch: BLAS parallelises the large products itself (set_blas_threads); our own
    // threads calling an OpenMP BLAS concurrently oversubscribe the cores.
    run_chunk(states, styles, frames, out, 0, B);
  }

 private:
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

  std::string id_;
  int threads_;
};

}  // namespace

std::unique_ptr<Predictor> make_eigen_predictor(const model::ModelParameters& model, std::string model_id, int threads) {
  return std::make_unique<EigenPredictor>(EigenNetwork(model), std::move(model_id), threads);
}

bool set_blas_threads(int threads) {
  // OpenBLAS's own call, looked up at run time: libblas.so.3 is whichever BLAS Debian's
  // alternatives point to, and only OpenBLAS has it (a reference BLAS is single-threaded).
  using SetThreads = void (*)(int);
  auto set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!set) return false;
  set(std::max(1, threads));
  return true;
}

}  // namespace stylecast::runtime
