// The node's Predictor on the Eigen network (eigen_network.hpp): per-subject states, the
// encoder stepped for all subjects at once, windows of many subjects as one batch.
// Matrix products go to BLAS (see lib/CMakeLists.txt).
#define EIGEN_USE_BLAS
#include "stylecast/runtime/eigen_policy.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>

#include "eigen_network.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/foot_planting.hpp"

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
  // (columns [0, pending) of `inputs`; stepped for all subjects at once at the next rollout).
  mutable VecF h;
  mutable MatF inputs;  // 2D x capacity: grows to the most frames ever pending (then stays)
  mutable int pending = 0;
  // A model whose encoder does not run on (ModelConfig::encoder_runs_on): the input features
  // of the last `history` frames (a ring: oldest at recent_start), re-encoded from a zero state
  // for every window.
  MatF recent;
  int recent_start = 0, recent_count = 0;
  // observe's conversions, sized at the first frame: nothing is allocated per frame.
  PoseSequence world_row, model_row;
};

/// Everything a batch needs besides the states, kept from batch to batch: with the same number
/// of subjects nothing is allocated (a batch of another size resizes these once).
struct Workspace {
  std::vector<const EigenState*> batch;
  std::vector<Eigen::Index> first;
  // The encoder: flush_pending, and the rollout's feedback of each window (its own projection:
  // a buffer shared by two sizes would be reallocated every batch).
  MatF encoder_in, projected, feedback_projected, h, gi, gh, before;
  MatF dh, dgi, dgh, x, styles_in, style_part, pose, velocity, head_out, window_start, step, feedback, generated;
  PoseSequence rows;  // one subject's generated rows
  // A history memory: each subject's, its ring's velocity features oldest first, the decoder's
  // memory input of one step (D x B) and its projection.
  std::vector<EigenNetwork::Memory> memories;
  MatF velocities, memory_in, memory_part, generated_velocity;
  std::optional<model::FootPlanter> planter;  // made at the first rollout: it needs the model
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
    // A node holds up to a thousand states: each gets what it needs as it needs it (the inputs
    // grow with the frames pending between its windows), not a worst case up front.
    if (!info_.config.encoder_runs_on()) s->recent.resize(2 * D_, info_.config.history);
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
    s.world_row.resize(1, pose.size());
    s.world_row.row(0) = pose.transpose();
    model::model_rows(info_, s.world_row, 0, &frame, references_.empty() ? nullptr : &references_, s.model_row);
    const bool first = s.count == 0;
    if (first) {
      s.modelled.resize(D_);
      s.velocity.resize(D_);
    }
    for (int i = 0; i < D_; ++i) {
      const float v = static_cast<float>(s.model_row(0, dims_[i]));
      s.velocity[i] = first ? 0.0f : v - s.modelled[i];
      s.modelled[i] = v;
    }
    const Eigen::Vector3d translation = pose.segment<3>(kinematics::translation_index());
    if (local() && !first) {
      const int up = info_.skeleton.up_axis;
      const Eigen::Vector3d step =
          Eigen::AngleAxisd(-s.frame.heading_rad, Eigen::Vector3d::Unit(up)) * (translation - s.translation);
      s.velocity[tf_] = static_cast<float>(step[(up + 1) % 3]);
      s.velocity[ts_] = static_cast<float>(step[(up + 2) % 3]);
      s.velocity[th_] = static_cast<float>(std::remainder(frame.heading_rad - s.frame.heading_rad, 2.0 * M_PI));
    }
    auto x = input_column(s);
    x.head(D_) = ((s.modelled - mean_).cwiseQuotient(std_)).cwiseProduct(mask_);
    x.tail(D_) = s.velocity.cwiseQuotient(vstd_);
    s.row = s.model_row.row(0).transpose();
    s.frame = frame;
    s.translation = translation;
    ++s.count;
    if (info_.config.encoder_runs_on() && s.pending >= kPendingCapacity) {  // a subject nobody asks for windows
      WorkspaceLease ws(*this);
      ws->batch.assign(1, &s);
      flush_pending(ws->batch, *ws);
    }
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
    out.resize(B);  // each out[i] is overwritten, in place when it has the size already
    // One batch: BLAS parallelises the large products itself (set_blas_threads); our own
    // threads calling an OpenMP BLAS concurrently oversubscribe the cores.
    WorkspaceLease ws(*this);
    run_batch(states, styles, frames, out, *ws);
  }

 private:
  static constexpr int kPendingCapacity = 64;

  /// The predictor's workspace while no other thread holds it, else a fresh one: one thread
  /// (the node's loop) never allocates for it, and concurrent callers stay correct.
  class WorkspaceLease {
   public:
    explicit WorkspaceLease(const EigenPredictor& p) : lock_(p.workspace_mutex_, std::try_to_lock) {
      if (lock_.owns_lock()) ws_ = &p.workspace_;
      else {
        own_ = std::make_unique<Workspace>();
        ws_ = own_.get();
      }
    }
    Workspace* operator->() { return ws_; }
    Workspace& operator*() { return *ws_; }

   private:
    std::unique_lock<std::mutex> lock_;
    std::unique_ptr<Workspace> own_;
    Workspace* ws_ = nullptr;
  };

  /// The column of the state's inputs this frame's features go to.
  Eigen::Block<MatF, Eigen::Dynamic, 1, true> input_column(EigenState& s) const {
    if (info_.config.encoder_runs_on()) {
      if (s.pending == s.inputs.cols())  // observe flushes at kPendingCapacity
        s.inputs.conservativeResize(2 * D_, std::min<Eigen::Index>(kPendingCapacity, std::max<Eigen::Index>(4, 2 * s.inputs.cols())));
      return s.inputs.col(s.pending++);
    }
    const int H = info_.config.history;
    if (s.recent_count < H) return s.recent.col((s.recent_start + s.recent_count++) % H);
    auto col = s.recent.col(s.recent_start);  // the oldest makes room
    s.recent_start = (s.recent_start + 1) % H;
    return col;
  }

  /// Steps the pending frames of the states into their encoder states, all states at once.
  void flush_pending(const std::vector<const EigenState*>& states, Workspace& ws) const {
    int steps = 0;
    for (const auto* s : states) steps = std::max(steps, s->pending);
    if (steps == 0) return;
    const int B = static_cast<int>(states.size()), H = encoder_.hidden;
    // Every pending frame's input projection in one product; only the recurrent part is
    // sequential.
    ws.first.resize(B);
    Eigen::Index total = 0;
    for (int i = 0; i < B; ++i) {
      ws.first[i] = total;
      total += states[i]->pending;
    }
    ws.encoder_in.resize(2 * D_, total);
    for (int i = 0; i < B; ++i) {
      const EigenState& s = *states[i];
      if (info_.config.encoder_runs_on()) {
        ws.encoder_in.middleCols(ws.first[i], s.pending) = s.inputs.leftCols(s.pending);
        continue;
      }
      // The last `history` frames, oldest first, as MotionModel::rollout(history) reads them:
      // the first frame without a velocity.
      const int T = info_.config.history;
      for (int k = 0; k < s.pending; ++k) ws.encoder_in.col(ws.first[i] + k) = s.recent.col((s.recent_start + k) % T);
      ws.encoder_in.col(ws.first[i]).tail(D_).setZero();
    }
    encoder_.project(ws.encoder_in, ws.projected);
    ws.h.resize(H, B);
    ws.gi.setZero(3 * H, B);
    for (int i = 0; i < B; ++i) ws.h.col(i) = states[i]->h;
    for (int t = 0; t < steps; ++t) {
      // States with fewer pending frames than the longest keep their h from here on.
      bool partial = false;
      for (int i = 0; i < B; ++i) {
        if (t < states[i]->pending) ws.gi.col(i) = ws.projected.col(ws.first[i] + t);
        else partial = true;
      }
      if (partial) ws.before = ws.h;
      encoder_.gates(ws.gi, ws.h, ws.gh);
      if (!partial) continue;
      for (int i = 0; i < B; ++i)
        if (t >= states[i]->pending) ws.h.col(i) = ws.before.col(i);
    }
    for (int i = 0; i < B; ++i) {
      states[i]->h = ws.h.col(i);
      states[i]->pending = 0;
    }
  }

  void run_batch(const std::vector<const PredictorState*>& states, const std::vector<const Eigen::VectorXf*>& styles,
                 int frames, std::vector<PoseSequence>& out, Workspace& ws) const {
    const int B = static_cast<int>(states.size());
    if (B <= 0) return;
    const auto& cfg = info_.config;
    const int H = cfg.hidden, Z = cfg.latent, m = cfg.window;
    ws.batch.clear();
    for (int i = 0; i < B; ++i) {
      const auto* s = static_cast<const EigenState*>(states[i]);
      if (!cfg.encoder_runs_on()) {  // re-encoded from a zero state (flush_pending reads the ring)
        s->h.setZero();
        s->pending = s->recent_count;
      }
      ws.batch.push_back(s);
    }
    flush_pending(ws.batch, ws);
    // Per subject: the last frame relative to itself (the rollout's frame) and its velocity.
    ws.x.resize(2 * D_, B);
    ws.styles_in.resize(Z, B);
    ws.pose.resize(D_, B);
    ws.velocity.resize(D_, B);
    for (int i = 0; i < B; ++i) {
      const auto& s = *ws.batch[i];
      ws.pose.col(i) = s.modelled;
      ws.velocity.col(i) = s.velocity;
      ws.styles_in.col(i) = *styles[i];
    }
    const bool memory = cfg.has_memory();
    if (memory) {  // memory models re-encode their ring: it holds the last `history` frames
      ws.memories.resize(B);
      for (int i = 0; i < B; ++i) {
        const auto& s = *ws.batch[i];
        const int T = s.recent_count, R = cfg.history;
        ws.velocities.resize(D_, T);
        for (int t = 0; t < T; ++t) ws.velocities.col(t) = s.recent.col((s.recent_start + t) % R).tail(D_);
        memory_of(ws.velocities, ws.memories[i]);
      }
      ws.memory_in.resize(D_, B);
    }
    // The decoder reads [pose ; velocity ; b (; attended)]; b is the same for every step of the
    // rollout, so its part of the input projection (with the bias) is computed once.
    product(ws.style_part, decoder_style_w_, ws.styles_in);
    ws.style_part.colwise() += decoder_.b_ih;
    const int windows = (frames + m - 1) / m;
    ws.generated.resize(D_, static_cast<Eigen::Index>(windows) * m * B);  // frame f of subject i: column f B + i
    ws.head_out.resize(D_, B);
    ws.feedback.resize(2 * D_, static_cast<Eigen::Index>(m) * B);
    ws.h.resize(H, B);  // the encoder's state through the rollout (the states keep theirs)
    for (int i = 0; i < B; ++i) ws.h.col(i) = ws.batch[i]->h;
    auto frame_of = [&](int f) { return ws.generated.middleCols(static_cast<Eigen::Index>(f) * B, B); };
    for (int done = 0; done < frames; done += m) {
      ws.dh = ws.h;
      ws.window_start = ws.pose;
      if (memory)
        for (auto& mem : ws.memories)
          if (!mem.empty()) attend(mem);
      for (int k = 0; k < m; ++k) {
        features_into(ws.pose, ws.velocity, ws.x);
        product(ws.dgi, decoder_motion_w_, ws.x);
        ws.dgi += ws.style_part;
        if (memory) {
          for (int i = 0; i < B; ++i) {
            const auto& mem = ws.memories[i];
            if (mem.empty()) ws.memory_in.col(i).setZero();
            else ws.memory_in.col(i) = mem.attended.col(k);
          }
          product(ws.memory_part, decoder_memory_w_, ws.memory_in);
          ws.dgi += ws.memory_part;
        }
        decoder_.gates(ws.dgi, ws.dh, ws.dgh);
        product(ws.head_out, head_w_, ws.dh);
        ws.head_out.colwise() += head_b_;
        if (memory_gate_.size()) ws.head_out += (ws.memory_in.array().colwise() * memory_gate_.array()).matrix();
        ws.velocity = ws.head_out.array().colwise() * vstd_.array();
        if (local()) {  // local velocity: into the world through the current heading
          ws.step = ws.velocity;
          rotate_horizontal(ws.step, ws.pose.row(th_));
          ws.pose += ws.step;
        } else {
          ws.pose += ws.velocity;
        }
        frame_of(done + k) = ws.pose;
      }
      if (done + m < frames) {  // feed the window back into the encoder, projected at once
        auto feed = [&](int k, const auto& prev) {
          ws.step = frame_of(done + k) - prev;  // the velocity after the frame before
          if (local()) rotate_horizontal(ws.step, -prev.row(th_));
          features_into(frame_of(done + k), ws.step, ws.feedback.middleCols(static_cast<Eigen::Index>(k) * B, B));
        };
        feed(0, ws.window_start);
        for (int k = 1; k < m; ++k) feed(k, frame_of(done + k - 1));
        if (memory) {  // the next query: the last M frames' velocities, generated ones included
          ws.generated_velocity.resize(D_, m);
          for (int i = 0; i < B; ++i) {
            if (ws.memories[i].empty()) continue;
            for (int k = 0; k < m; ++k)
              ws.generated_velocity.col(k) = ws.feedback.col(static_cast<Eigen::Index>(k) * B + i).segment(D_, D_);
            advance_tail(ws.memories[i], ws.generated_velocity);
          }
        }
        encoder_.project(ws.feedback, ws.feedback_projected);
        for (int k = 0; k < m; ++k) {
          ws.gi = ws.feedback_projected.middleCols(static_cast<Eigen::Index>(k) * B, B);
          encoder_.gates(ws.gi, ws.h, ws.gh);
        }
      }
    }
    for (int i = 0; i < B; ++i) {
      const auto& s = *ws.batch[i];
      ws.rows.resize(frames, info_.model_dim());
      for (int f = 0; f < frames; ++f) {
        ws.rows.row(f) = s.row.transpose();
        for (int d = 0; d < D_; ++d) ws.rows(f, dims_[d]) = ws.generated(d, static_cast<Eigen::Index>(f) * B + i);
      }
      model::world_rows_in_place(info_, ws.rows, s.frame, references_.empty() ? nullptr : &references_, out[i]);
      if (!ws.planter) ws.planter.emplace(info_);
      ws.planter->plant(out[i]);
    }
  }

  mutable std::mutex workspace_mutex_;
  mutable Workspace workspace_;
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
