#pragma once
// What a model directory's model.json says of a trained network (architecture, time scales,
// skeleton, normalisation), and the conversion of world poses into the rows its networks
// read. Free of libtorch, implemented in stylecast_model_core: the node uses it without torch.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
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

  /// History memory ("History Repeats Itself", Mao 2020; issue 15): at each step of a window the
  /// decoder also reads the velocities that followed those sub-sequences of the observed
  /// history that are most like its last `memory_query` frames (softmax attention; learned
  /// query and key maps of `memory_keys` outputs over the sub-sequences' velocity features).
  /// 0: no memory. A history memory only for models that re-encode their last `history`
  /// frames.
  int memory_keys = 0;
  int memory_query = 10;  ///< M: frames of a query and of a key
  /// Where the keys come from (issue 14's "demonstration as memory"): false, the observed
  /// history; true, the demonstration b is inferred from (the history itself when predicting).
  /// The query is the context's last M frames either way. A demonstration memory runs in
  /// libtorch only so far (training, eval, predict), not in the node's Eigen network.
  bool memory_from_demo = false;
  /// A direct path from the memory to the output: each step's velocity is the head's output
  /// plus a learned per-dimension gate times the attended velocity (normalised units; the
  /// gate starts at 0), so copying what followed the matching sub-sequence needs no detour
  /// through the GRU, as History Repeats Itself adds its attended motion to its output.
  bool memory_residual = false;

  /// Foot planting after every rollout (model/foot_planting.hpp): a foot near the ground whose
  /// predicted step is shorter than this (mm a frame) is held in place by turning its leg; 0
  /// plants nothing. Not learned: models written before session 16 read the default. 30 mm:
  /// chosen on the validation model (docs/MODEL.md, "Planted feet").
  double foot_planting_mm = kDefaultFootPlantingMm;
  static constexpr double kDefaultFootPlantingMm = 30.0;

  /// Whether the node's policy encoder runs on frame by frame (see history_max).
  bool encoder_runs_on() const { return history_max > history; }
  bool has_memory() const { return memory_keys > 0; }
  /// Keys of a history of T frames: sub-sequences starting at frames 1 .. T - M - m (frame 0
  /// has no velocity), each followed by the m frames its value holds. <= 0: no key.
  int memory_slots(int T) const { return T - memory_query - window; }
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

/// World poses (pose_dim wide) -> the rows the networks' dims index (model_dim wide):
/// canonicalised to row `reference` (canonicalise), in the local-motion layout (local_motion),
/// joint rotations relative to the references (when set). `frame` receives the reference's
/// canonical frame. The trainer, the libtorch path and the Eigen path all convert here.
/// `reference_quaternions`: the rotation references as quaternions, when a hot path keeps them.
PoseSequence model_rows(const ModelInfo& info, const PoseSequence& poses, Eigen::Index reference,
                        kinematics::CanonicalFrame* frame,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions = nullptr);
/// The same into `out`, which allocates nothing when it has the size already (the node's
/// steady state); `out` may be `poses` when the model does not canonicalise.
void model_rows(const ModelInfo& info, const PoseSequence& poses, Eigen::Index reference,
                kinematics::CanonicalFrame* frame, const std::vector<Eigen::Quaterniond>* reference_quaternions,
                PoseSequence& out);
/// Inverse of model_rows: generated rows back to world poses.
PoseSequence world_rows(const ModelInfo& info, PoseSequence rows, const kinematics::CanonicalFrame& frame,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions = nullptr);
/// The same into `out` (not `rows`); `rows` is used up (its rotations made absolute).
void world_rows_in_place(const ModelInfo& info, PoseSequence& rows, const kinematics::CanonicalFrame& frame,
                         const std::vector<Eigen::Quaterniond>* reference_quaternions, PoseSequence& out);

/// Identity of a skeleton for a model: Skeleton::stable_id with the translation joint's
/// offset ignored (its position channels replace it; Bandai-Namco files differ there by
/// actor). Two skeletons with the same signature share one pose layout and bone lengths.
std::uint64_t skeleton_signature(const kinematics::Skeleton& skeleton);

}  // namespace stylecast::model
