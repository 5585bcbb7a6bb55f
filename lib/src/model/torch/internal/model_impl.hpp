#pragma once
// Torch side of MotionModel, shared by lib/src/model and lib/src/train (private header).
//
// Tensor conventions: B batch, T time, D modelled dims, H hidden, Z latent. Poses and
// velocities are "raw" (pose units of the modelled dims, in the model's canonical frame);
// the networks see normalised values: (pose - mean) / std and velocity / velocity_std.
#include <torch/torch.h>

#include <filesystem>
#include <utility>
#include <vector>

#include "stylecast/model/motion_model.hpp"

namespace stylecast::model {

/// pi_theta: GRU encoder over the state, GRUCell decoder over one window, linear head that
/// emits normalised velocities (zero-initialised: an untrained policy is zero-velocity).
/// With a history memory (ModelConfig::memory_keys) also the query and key maps (no bias), and
/// the decoder reads [pose ; velocity ; b ; attended velocity].
struct PolicyNetImpl : torch::nn::Module {
  PolicyNetImpl(int dims, int hidden, int latent, int memory_keys, int memory_query, bool memory_residual);
  torch::nn::GRU encoder{nullptr};
  torch::nn::GRUCell decoder{nullptr};
  torch::nn::Linear head{nullptr};
  torch::nn::Linear memory_query{nullptr}, memory_key{nullptr};
  torch::Tensor memory_gate;  ///< (D), ModelConfig::memory_residual; undefined without
};
TORCH_MODULE(PolicyNet);

/// q_phi: GRU over the demonstration, linear head to (mean, log-variance).
struct BehaviorEncoderImpl : torch::nn::Module {
  BehaviorEncoderImpl(int dims, int hidden, int latent);
  torch::nn::GRU gru{nullptr};
  torch::nn::Linear head{nullptr};
};
TORCH_MODULE(BehaviorEncoder);

struct MotionModel::Impl {
  Impl(ModelInfo info, std::uint64_t seed);

  ModelInfo info;
  std::filesystem::path source;  // the directory it was loaded from (for messages)
  int dims = 0;                  // D
  torch::Tensor mean, std, velocity_std;  // (D)
  // Local motion: modelled indices of the trajectory dims (-1 otherwise) and the mask that
  // removes them from the pose features (they depend on the reference frame).
  int traj_forward = -1, traj_side = -1, traj_heading = -1;
  torch::Tensor pose_mask;                 // (D): 0 at trajectory dims, else 1
  torch::Tensor onehot_forward, onehot_side;  // (D)
  bool local() const { return traj_heading >= 0; }
  /// Rotates the horizontal components of velocities v (..., D) by angle (...) about up.
  torch::Tensor rotate_horizontal(const torch::Tensor& v, const torch::Tensor& angle) const;
  // mutable: forward() of torch modules is non-const, inference on a const model is not a mutation.
  mutable PolicyNet policy{nullptr};
  mutable BehaviorEncoder behavior{nullptr};

  /// Named parameters of both networks ("policy.*", "behavior.*"), the weights.pt keys.
  std::vector<std::pair<std::string, torch::Tensor>> named_parameters() const;
  std::vector<torch::Tensor> parameters() const;

  // ---- tensor API (training and inference) ----
  /// (B, T, D) raw poses -> (T, B, 2D) network input: normalised pose ++ normalised velocity.
  /// The velocity of frame 0 is poses[0] - previous (zero when `previous` is undefined).
  /// Local motion: trajectory dims masked out of the pose part, velocities in the previous
  /// frame's heading frame (kinematics::local_velocity).
  torch::Tensor features(const torch::Tensor& poses, const torch::Tensor& previous = {}) const;
  /// (B, L, D) demonstrations (canonicalised to their first frame) -> (mean, logvar), (B, Z).
  std::pair<torch::Tensor, torch::Tensor> encode_behavior(const torch::Tensor& demo) const;
  /// (B, T, D) history -> encoder state (1, B, H).
  torch::Tensor encode_state(const torch::Tensor& history) const;
  /// A memory over `source` (B, T, D) raw (the history, or the demonstration with
  /// ModelConfig::memory_from_demo): the keys of its sub-sequences (B, K, keys), the normalised
  /// velocities that followed each (B, K, m D); and the last M frames' velocity features of
  /// `history`, the first window's query input (B, M D). Undefined tensors when the model has
  /// no memory or the source no key (ModelConfig::memory_slots): the decoder then reads zeros
  /// for the attended velocity.
  struct Memory {
    torch::Tensor keys, values, tail;
  };
  Memory memory_of(const torch::Tensor& source, const torch::Tensor& history) const;
  /// The model's own memory of a sample: over the demonstration or over the history.
  Memory memory_for(const torch::Tensor& history, const torch::Tensor& demo) const {
    return memory_of(info.config.memory_from_demo && demo.defined() ? demo : history, history);
  }
  /// The attended velocities of one window (B, m, D) for the query input `tail` (B, M D).
  torch::Tensor attend(const Memory& memory, const torch::Tensor& tail) const;
  /// Window after window from encoder state h, last pose and last velocity (B, D), b (B, Z):
  /// (B, frames, D) raw poses. Each window's frames are fed back into the encoder (and, with a
  /// memory, their velocities into the next window's query, without gradient). With local
  /// motion the velocity is local (as features() computes it) and integrated in the world.
  torch::Tensor rollout(torch::Tensor h, torch::Tensor pose, torch::Tensor velocity, const torch::Tensor& b,
                        int frames, const Memory& memory = {}) const;
  /// rollout() from a history (B, T, D): last velocity = last frame - the one before; `demo`
  /// (B, L, D): the demonstration a demonstration memory reads (undefined: the history).
  torch::Tensor rollout_from(const torch::Tensor& history, const torch::Tensor& b, int frames,
                             const torch::Tensor& demo = {}) const;

  // ---- Eigen glue ----
  /// Last velocity (B, D) of a history (B, T, D): zero for one frame, local with local motion.
  torch::Tensor last_velocity(const torch::Tensor& history) const;
  /// Rows of model_dim() values (T, model_dim) -> modelled dims (T, D) float tensor.
  torch::Tensor modelled(const PoseSequence& poses) const;
  /// Canonicalised (when configured) demo, first demo_length frames -> modelled (1, L, D).
  torch::Tensor demo_tensor(const PoseSequence& demo) const;
  /// World poses -> the rows the networks read (canonicalised / local to row `reference`).
  PoseSequence model_rows(const PoseSequence& poses, Eigen::Index reference, kinematics::CanonicalFrame* frame) const;
  /// Inverse of model_rows for generated rows.
  PoseSequence world_rows(const PoseSequence& rows, const kinematics::CanonicalFrame& frame) const;
};

struct PolicyState::Data {
  PoseSequence recent;  // last `history` observed frames, world frame
  long count = 0;
  torch::Tensor h;      // (1, 1, H) running encoder state; undefined when it does not run on
                        // (ModelConfig::encoder_runs_on: rollout re-encodes `recent`)
};

/// Checks finite, width and frame count of a pose sequence given to the model.
void check_poses(const ModelInfo& info, const PoseSequence& poses, const char* what, int min_frames);

}  // namespace stylecast::model
