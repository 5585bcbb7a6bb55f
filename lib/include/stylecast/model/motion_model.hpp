#pragma once
// The style-conditioned motion model of Sun, Tomizuka, Zhan ("Multi-Style Human Motion
// Prediction and Generation via Meta-Learning"): a behavior encoder q_phi(b | demo) and a
// sequence-to-sequence policy pi_theta(velocities of the next m frames | pose history, b).
//
// This header is free of libtorch (pimpl): the node and tools include it cheaply.
//
// Poses in and out are in the canonical layout (kinematics/pose_vector.hpp) and in the
// world frame of the input. Internally the model
//   - canonicalises when ModelConfig::canonicalise is set (Bandai-Namco: root position and
//     heading relative to the last observed frame, PROTOCOLS.md §2, in the local-motion layout;
//     demonstrations relative to their own first frame) and maps its output back to the
//     input's frame;
//   - models only Normalisation::dims (dimensions with variance in the training data; for
//     H3.6M also without the global translation and rotation, dims 0-5); every other
//     dimension is held at its last observed value;
//   - normalises poses by a per-dimension mean/std and velocities (frame differences) by
//     their own std.
//
// A model directory holds `model.json` (readable metadata: format version, skeleton, frame
// time, configuration, normalisation, training summary), `weights.pt` (libtorch archive of
// the named parameters) and `weights.bin` (the same parameters in a format read without
// libtorch: parameters.hpp).
//
// Implemented in stylecast_model, which links libtorch (lib/src/model/torch); what the node
// needs without it (model_info.hpp, parameters.hpp, adapt_options.hpp) is in stylecast_model_core.
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "stylecast/model/adapt_options.hpp"
#include "stylecast/model/model_info.hpp"
#include "stylecast/model/parameters.hpp"

namespace stylecast::model {

using kinematics::PoseSequence;

class MotionModel;

/// What adapt() produced: the adapted copy of the model and its b.
struct Adaptation;

/// Threads libtorch may use for inference and training in this process (torch::set_num_threads).
void set_inference_threads(int threads);

/// Per-subject state of the policy for incremental use (the node): the observed frames are
/// pushed one at a time with MotionModel::observe; MotionModel::rollout then predicts.
/// Keeps the last ModelConfig::history frames and the encoder's recurrent state, updated by
/// one GRU step per observed frame.
/// Copyable (a copy is independent); default-constructed states are empty.
class PolicyState {
 public:
  PolicyState();
  ~PolicyState();
  PolicyState(const PolicyState& other);
  PolicyState& operator=(const PolicyState& other);
  PolicyState(PolicyState&&) noexcept;
  PolicyState& operator=(PolicyState&&) noexcept;

  /// Frames observed since creation.
  long frames_observed() const;
  /// The last observed frames (at most ModelConfig::history), oldest first.
  const PoseSequence& recent_frames() const;

  struct Data;
  Data& data();
  const Data& data() const;

 private:
  std::unique_ptr<Data> data_;
};

class MotionModel {
 public:
  /// An untrained model: parameters initialised from `seed`, output layer zero, so its
  /// predictions are exactly zero-velocity (the last observed pose repeated).
  /// @throws std::invalid_argument when the info is inconsistent (sizes, skeleton).
  explicit MotionModel(ModelInfo info, std::uint64_t seed = 1);
  ~MotionModel();
  MotionModel(MotionModel&&) noexcept;
  MotionModel& operator=(MotionModel&&) noexcept;

  /// Reads `dir`/model.json and `dir`/weights.pt (weights.bin is not needed).
  /// @throws InputError naming the file when either is missing, corrupt or inconsistent.
  static MotionModel load(const std::filesystem::path& dir);
  /// Writes model.json, weights.pt and weights.bin into `dir` (created if needed).
  /// @throws InputError naming the path when it cannot be written.
  void save(const std::filesystem::path& dir) const;

  const ModelInfo& info() const;
  /// @throws InputError (source: the model's path or "model") when `skeleton` is not the one
  /// the model was trained on (joint names, parents, offsets: skeleton_signature).
  void check_skeleton(const kinematics::Skeleton& skeleton, const std::string& source) const;

  /// Mean of q_phi(b | demo): the first ModelConfig::demo_length frames of `demo`.
  /// @pre demo has >= 2 frames of info().pose_dim() values (else std::invalid_argument)
  Eigen::VectorXf encode_behavior(const PoseSequence& demo) const;

  /// Prediction: b from the first demo_length frames of `history`, the policy over its last
  /// ModelConfig::history frames, `frames` future poses (window after window).
  PoseSequence predict(const PoseSequence& history, int frames) const;
  /// One-shot styled generation: b from `demo`, the policy over the last frames of `initial`.
  PoseSequence generate(const PoseSequence& initial, const PoseSequence& demo, int frames) const;
  /// The policy under a given b (e.g. one computed once with encode_behavior).
  PoseSequence rollout(const PoseSequence& history, const Eigen::VectorXf& b, int frames) const;

  /// Adapts a copy of this model to `demo` (AdaptOptions). Deterministic for the same input.
  /// @throws std::invalid_argument when demo has fewer than options.history + window frames,
  /// is not finite or has the wrong width, or the options are out of range.
  Adaptation adapt(const PoseSequence& demo, const AdaptOptions& options) const;

  /// A copy with the same parameters (independent of this one).
  MotionModel clone() const;
  /// Sets ModelConfig::foot_planting_mm (0: off) for this model and the copies made after.
  void set_foot_planting(double max_step_mm);

  /// Incremental API for the node.
  PolicyState new_state() const;
  /// Pushes one observed pose (world frame, pose_dim values).
  void observe(PolicyState& state, const Eigen::Ref<const Eigen::VectorXd>& pose) const;
  /// `frames` future poses from the state under b. Equals rollout(recent_frames, b, frames)
  /// while frames_observed() <= history, and always when the encoder does not run on
  /// (ModelConfig::encoder_runs_on); afterwards a running encoder summarises everything
  /// observed since the state was created.
  /// @pre frames_observed() >= 1
  PoseSequence rollout(const PolicyState& state, const Eigen::VectorXf& b, int frames) const;

  /// Parameter count and on-disk-size estimate (float32), for reports.
  long parameter_count() const;
  /// Every named parameter, copied (parameters.hpp's layout): what weights.bin holds.
  ParameterMap parameters() const;
  /// The model of `model.info` with `model.parameters` (the inverse of parameters(): what the
  /// Eigen network reads, back in libtorch).
  /// @throws std::invalid_argument naming a parameter that is missing or of another shape.
  static MotionModel from_parameters(const ModelParameters& model);

  /// rollout(history, b, frames) with the demonstration a demonstration memory reads
  /// (ModelConfig::memory_from_demo; null or another model: the history's).
  PoseSequence rollout_with_demo(const PoseSequence& history, const Eigen::VectorXf& b, int frames,
                                 const PoseSequence* demo) const;

  struct Impl;  // lib/src/model/internal/model_impl.hpp (torch), used by the trainer
  Impl& impl();
  const Impl& impl() const;

 private:
  explicit MotionModel(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

struct Adaptation {
  MotionModel model;    ///< the adapted copy (weights outside the scope are the trained ones)
  Eigen::VectorXf b;    ///< the adapted style latent
  int steps = 0;        ///< gradient steps taken (fewer than asked when max_seconds ran out)
  int episodes = 0;     ///< episodes cut from the demonstration
  double loss_before = 0, loss_after = 0;  ///< behaviour-cloning L1 on the episodes (normalised)
  double seconds = 0;   ///< wall time of adapt()
};

}  // namespace stylecast::model
