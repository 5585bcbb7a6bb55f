#pragma once
// The seam between the node's per-subject state machine and the network: everything the
// runtime needs from a motion model, behind a small interface, so the state machine runs in
// tests with a fake or an untrained model, and the hot path can be libtorch
// (MotionModel::observe/rollout) or a plain Eigen implementation of the same network.
//
// Poses are in the canonical layout (kinematics/pose_vector.hpp), world frame of the stream.
#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::model {
class MotionModel;
}

namespace stylecast::runtime {

using kinematics::PoseSequence;

/// Per-subject state of a Predictor (the policy encoder's state and recent frames).
class PredictorState {
 public:
  virtual ~PredictorState() = default;
  /// Frames observed since creation.
  virtual long frames_observed() const = 0;
};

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
  /// `frames` future poses. @pre state.frames_observed() >= 1
  virtual PoseSequence rollout(const PredictorState& state, const Eigen::VectorXf& b, int frames) const = 0;
  /// Several subjects at once (out[i] for states[i] under *styles[i]); the default loops.
  virtual void rollout_batch(const std::vector<const PredictorState*>& states,
                             const std::vector<const Eigen::VectorXf*>& styles, int frames,
                             std::vector<PoseSequence>& out) const;
};

/// The libtorch path: MotionModel::new_state/observe/rollout. Takes ownership of the model.
/// `model_id` names it (see model_id_for).
std::unique_ptr<Predictor> make_torch_predictor(std::shared_ptr<const model::MotionModel> model, std::string model_id);

/// "<directory name>@<first 8 hex digits of FNV-1a of weights.pt>", e.g. "bandai-locomotion@3f2a9c01".
std::string model_id_for(const std::string& model_dir);

}  // namespace stylecast::runtime
