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
// time, configuration, normalisation, training summary) and `weights.pt` (libtorch archive
// of the named parameters).
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::model {

using kinematics::PoseSequence;

/// Architecture and the time scales the model was trained on (frames at the model's rate).
struct ModelConfig {
  int hidden = 256;           ///< policy encoder GRU and decoder GRUCell width
  int behavior_hidden = 128;  ///< behavior encoder GRU width
  int latent = 32;            ///< dimension of b
  int history = 50;           ///< frames of pose history the policy encoder summarises
  int window = 10;            ///< m: frames the decoder emits per window
  int horizon = 25;           ///< frames the training loss covers (rolled out window after window)
  int demo_length = 50;       ///< L: maximum demonstration frames the behavior encoder reads
  int demo_min = 25;          ///< shortest demonstration used in training
  /// Root position and heading relative to the last observed frame, in the local-motion layout
  /// (kinematics::to_local): pose features without the trajectory, velocities in each frame's
  /// own heading frame. Every input is then frame-invariant and the policy encoder advances one
  /// GRU step per observed frame (the node's incremental path). `local_motion` must equal it:
  /// the first Bandai-Namco models canonicalised without it (re-encoding every window) and are
  /// no longer read.
  bool canonicalise = false;
  bool local_motion = false;
  bool drop_global = false;   ///< dims 0-5 (global translation, rotation) held, not modelled
  /// The longest history the policy encoder was trained on (train.history_max; 0: `history`
  /// alone). The node's encoder must see what training saw: a model trained on one length
  /// reads exactly its last `history` frames for every window (re-encoded); one trained on a
  /// range of lengths advances one GRU step per observed frame and runs on.
  int history_max = 0;

  /// Whether the node's policy encoder runs on frame by frame (see history_max).
  bool encoder_runs_on() const { return history_max > history; }
};

/// Which pose dimensions are modelled and how they are scaled.
struct Normalisation {
  std::vector<int> dims;         ///< modelled indices into the pose vector (ascending)
  Eigen::VectorXf mean;          ///< per modelled dim, pose units
  Eigen::VectorXf std;           ///< per modelled dim (floored), pose units
  Eigen::VectorXf velocity_std;  ///< per modelled dim (floored), pose units per frame
  /// Per joint: the networks see its rotation relative to this one (kinematics::
  /// relative_to_references); empty: absolute (models/h36m).
  std::vector<Eigen::Vector3d> rotation_references;
};

struct ModelInfo {
  int format_version = 1;
  kinematics::Skeleton skeleton;
  double frame_time_s = 1.0 / 25.0;
  ModelConfig config;
  Normalisation normalisation;
  /// Free-form JSON text (data, hyper-parameters, steps, losses, wall time); "{}" if none.
  std::string training_json = "{}";

  int pose_dim() const { return kinematics::pose_dim(skeleton.joint_count()); }
  /// Width of the rows the networks' dims index: pose_dim, or local_dim with local motion.
  int model_dim() const { return config.canonicalise ? kinematics::local_dim(skeleton.joint_count()) : pose_dim(); }
};

class MotionModel;

/// Test-time adaptation to one demonstration (docs/MODEL.md, "Adaptation to the
/// demonstration"): the demonstration is cut into episodes (`history` frames as the policy's
/// history, the next `target` frames as the behaviour-cloning target, one every `stride`
/// frames) and a few gradient steps fit the model to them: first b alone, from q_phi's mean,
/// then b and the weights in `scope` with an L2 pull back to the trained ones. The trained
/// model is never changed: adaptation returns an adapted copy.
struct AdaptOptions {
  int steps = 30;             ///< gradient steps in all (0: no adaptation, b = q_phi's mean)
  int latent_steps = 10;      ///< of which the first adapt b alone
  double lr_latent = 0.05;    ///< Adam's step on b
  double lr_weights = 2e-3;   ///< Adam's step on the weights
  double pull = 1e-2;         ///< weight of || w - w_trained ||^2 (sum over the adapted weights)
  int history = 20;           ///< frames of each episode's history
  int target = 30;            ///< frames of each episode's continuation (rounded down to fit)
  int stride = 2;             ///< frames between episode starts
  /// What is adapted besides b: "latent" (b only), "decoder" (decoder GRU cell and output
  /// layer), "policy" (the policy's encoder too).
  std::string scope = "decoder";
  double max_seconds = 2.0;   ///< stops early past this wall time (0: no limit)

  /// The defaults with `steps` in all, a third of them (at most latent_steps) on b alone.
  static AdaptOptions with_steps(int steps) {
    AdaptOptions o;
    o.steps = steps;
    o.latent_steps = std::min(o.latent_steps, steps / 3);
    return o;
  }
  /// Shortest demonstration adapt() takes for a model of window m: one episode of history + the
  /// continuation, cut to one window at least.
  int min_demo_frames(int window) const { return history + std::min(target, window); }
};

/// What adapt() produced: the adapted copy of the model and its b.
struct Adaptation;

/// World poses (pose_dim wide) -> the rows the networks' dims index (model_dim wide):
/// canonicalised to row `reference` (canonicalise), in the local-motion layout (local_motion),
/// joint rotations relative to the references (when set). `frame` receives the reference's
/// canonical frame. The trainer, the libtorch path and the Eigen path all convert here.
/// `reference_quaternions`: the rotation references as quaternions, when a hot path keeps them.
PoseSequence model_rows(const ModelInfo& info, const PoseSequence& poses, Eigen::Index reference,
                        kinematics::CanonicalFrame* frame,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions = nullptr);
/// Inverse of model_rows: generated rows back to world poses.
PoseSequence world_rows(const ModelInfo& info, PoseSequence rows, const kinematics::CanonicalFrame& frame,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions = nullptr);

/// Identity of a skeleton for a model: Skeleton::stable_id with the translation joint's
/// offset ignored (its position channels replace it; Bandai-Namco files differ there by
/// actor). Two skeletons with the same signature share one pose layout and bone lengths.
std::uint64_t skeleton_signature(const kinematics::Skeleton& skeleton);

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

  /// Reads `dir`/model.json and `dir`/weights.pt.
  /// @throws InputError naming the file when either is missing, corrupt or inconsistent.
  static MotionModel load(const std::filesystem::path& dir);
  /// Writes model.json and weights.pt into `dir` (created if needed).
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
