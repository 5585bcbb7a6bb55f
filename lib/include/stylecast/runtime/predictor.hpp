#pragma once
// The seam between the node's per-subject state machine and the network: everything the
// runtime needs from a motion model, behind a small interface, so the state machine runs in
// tests with a fake or an untrained model, and the hot path is a plain Eigen implementation
// of the network (eigen_policy.hpp) that needs no libtorch; the libtorch one
// (torch_predictor.hpp, MotionModel) is the reference the tests and bench_node compare it with.
//
// Poses are in the canonical layout (kinematics/pose_vector.hpp), world frame of the stream.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/model/adapt_options.hpp"

namespace stylecast::runtime {

using kinematics::PoseSequence;

/// Per-subject state of a Predictor (the policy encoder's state and recent frames).
class PredictorState {
 public:
  virtual ~PredictorState() = default;
  /// Frames observed since creation.
  virtual long frames_observed() const = 0;
};

class Predictor;

/// q_phi(b | clip), the behavior encoder's posterior: its mean and standard deviation.
struct StylePosterior {
  Eigen::VectorXf mean, stddev;
};

/// What Predictor::adapt produced: a predictor of the adapted copy of the network and its b.
struct AdaptedPredictor {
  std::unique_ptr<Predictor> predictor;
  Eigen::VectorXf b;
  int steps = 0;     ///< gradient steps taken (fewer than asked when max_seconds ran out)
  int episodes = 0;  ///< episodes cut from the demonstration
  double loss_before = 0, loss_after = 0;  ///< behaviour-cloning L1 on the episodes (normalised)
  double seconds = 0;
};

/// `predictor` with the figures of an adaptation result (model::Adaptation, or the Eigen
/// path's): steps, episodes, losses, seconds and b.
template <typename Result>
AdaptedPredictor adapted_predictor(std::unique_ptr<Predictor> predictor, Result&& a) {
  AdaptedPredictor out;
  out.predictor = std::move(predictor);
  out.b = std::move(a.b);
  out.steps = a.steps;
  out.episodes = a.episodes;
  out.loss_before = a.loss_before;
  out.loss_after = a.loss_after;
  out.seconds = a.seconds;
  return out;
}

/// What the node needs of a model. Implementations are immutable after construction and
/// safe to call from one thread at a time.
class Predictor {
 public:
  virtual ~Predictor() = default;

  /// The skeleton the model was trained on (FK of the output uses the subject's own).
  virtual const kinematics::Skeleton& skeleton() const = 0;
  /// Throws InputError(source, ...) when `skeleton` does not match the model.
  virtual void check_skeleton(const kinematics::Skeleton& skeleton, const std::string& source) const = 0;
  virtual double frame_time_s() const = 0;
  /// m: frames per decoded window.
  virtual int window() const = 0;
  virtual int latent() const = 0;
  /// Frames of history the policy summarises / of a demonstration the encoder reads.
  virtual int history() const = 0;
  virtual int demo_length() const = 0;
  /// Shortest demonstration accepted (the model's training minimum).
  virtual int demo_min() const = 0;
  /// Names the model in PredictedWindow.model_id.
  virtual std::string model_id() const = 0;
  /// A short description for the start-up log ("libtorch", "eigen, batched").
  virtual std::string backend() const = 0;

  virtual std::unique_ptr<PredictorState> new_state() const = 0;
  /// One observed pose (pose_dim values, finite).
  virtual void observe(PredictorState& state, const Eigen::Ref<const Eigen::VectorXd>& pose) const = 0;
  /// Mean of the style latent of a clip (>= 2 frames).
  virtual Eigen::VectorXf encode_behavior(const PoseSequence& demo) const = 0;
  /// The whole posterior of a clip; the default knows only the mean (stddev zero).
  virtual StylePosterior encode_posterior(const PoseSequence& demo) const;
  /// `frames` future poses. @pre state.frames_observed() >= 1
  virtual PoseSequence rollout(const PredictorState& state, const Eigen::VectorXf& b, int frames) const = 0;
  /// Test-time adaptation to a demonstration (model::AdaptOptions, docs/MODEL.md): a copy of
  /// the network with b and the weights in options.scope fitted to it. Deterministic for the
  /// same input. The adapted predictor shares this one's encoder: states of this predictor
  /// are valid for it when the scope leaves the encoder alone ("latent", "decoder").
  /// @throws std::invalid_argument for a demonstration too short, not finite or of the wrong
  /// width, or options out of range.
  virtual AdaptedPredictor adapt(const PoseSequence& demo, const model::AdaptOptions& options) const = 0;
  /// Bytes of the network's parameters (float32): what one adapted copy costs.
  virtual std::size_t parameter_bytes() const = 0;

  /// Several subjects at once (out[i] for states[i] under *styles[i]); the default loops.
  virtual void rollout_batch(const std::vector<const PredictorState*>& states,
                             const std::vector<const Eigen::VectorXf*>& styles, int frames,
                             std::vector<PoseSequence>& out) const;
};

/// "<directory name>@<first 8 hex digits of FNV-1a of weights.bin>" (of weights.pt for a
/// directory without weights.bin), e.g. "bandai-locomotion@3f2a9c01".
std::string model_id_for(const std::string& model_dir);

}  // namespace stylecast::runtime
