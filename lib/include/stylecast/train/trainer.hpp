#pragma once
// Training of the motion model (`stylecast train --config FILE.yaml`). Torch-free header.
//
// The configuration file (documented key by key in configs/README.md and configs/*.yaml):
//   data:  {kind: h36m|bvh, dir, subjects, actions, val_subjects, val_fraction, test_fraction,
//           exclude_styles}
//   model: {hidden, behavior_hidden, latent, history, window, horizon, demo_length, demo_min,
//           canonicalise, drop_global, local_motion}
//   train: {steps, batch, lr, lr_decay, lr_final, clip, weight_decay, augment_time_warp, augment_amplitude,
//           augment_posture_rad, augment_mirror, lambda_info, info_loss, bc_loss, lambda_style,
//           history_max, beta_kl, validate_every, validation_samples, seed, threads,
//           max_minutes, log_every, checkpoint_dir}
//
// Samples are self-supervised (no labels anywhere): a take drawn with probability
// proportional to its length, a window of history + horizon frames, and a demonstration of
// demo_min..demo_length frames from the same take that does not overlap the window's
// target frames.
#include <cstdint>
#include <chrono>
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/motion_model.hpp"

namespace stylecast::train {

struct DataConfig {
  std::string kind = "h36m";  ///< "h36m" or "bvh"
  std::filesystem::path dir;  ///< relative paths are relative to the config file's folder
  // h36m
  std::vector<int> subjects = {1, 6, 7, 8, 9, 11};
  std::vector<std::string> actions;  ///< empty: all 15
  bool leak_free = true;             ///< drop training files byte-identical to S5 files
  /// Takes of these subjects give their last val_fraction of frames to validation (the rest
  /// trains); val_fraction 1 holds the subjects out entirely.
  std::vector<int> val_subjects = {11};
  double val_fraction = 1.0;
  // bvh
  std::string pattern = "dataset-2_{content}_{style}_{take}.bvh";  ///< labels only stratify the split
  double test_fraction = 0.2;      ///< take-level test split (data::split_takes)
  double bvh_val_fraction = 0.1;   ///< of the training takes (by hash of the name), for validation
  /// Takes whose "style" label is listed are dropped from training and validation (the
  /// unseen-styles model); the label is read for this only, never by the model.
  std::vector<std::string> exclude_styles;
};

struct TrainConfig {
  int steps = 10000;
  int batch = 32;
  double lr = 1e-3;
  std::string lr_decay = "cosine";  ///< "cosine", "step" or "none"
  double lr_final = 0.05;           ///< final lr as a fraction of lr (cosine), or step factor
  int lr_step_every = 2000;         ///< "step": multiply by lr_final every this many steps
  double clip = 1.0;                ///< gradient norm clip (0: none)
  double lambda_info = 0.1;         ///< weight of L_info (0: the ablation without it)
  /// "l2": || sg(b) - mu_phi(generated) ||^2 (fixed-variance Gaussian NLL); "contrastive": that
  /// likelihood normalised over the batch's latents (InfoNCE), which also keeps b informative.
  std::string info_loss = "l2";
  /// L_BC's form. "std_l1": L1 of each dimension over its training spread (every dimension
  /// counts alike). "frame_l2": the Euclidean norm of each frame's raw error, averaged over
  /// frames: the form of the H3.6M Euler-angle metric, where a low-variance angle counts as
  /// much as its error in radians and no more. Validation uses the same form.
  std::string bc_loss = "std_l1";
  /// Weight of L_style: the generation under another take's b must have that take's
  /// demonstration statistics (per-feature mean and spread over time of the network inputs);
  /// a non-learned critic next to L_info that q_phi cannot be fooled around (0: off).
  double lambda_style = 0.0;
  /// Each step draws the history length in [model.history, history_max] (0: model.history),
  /// so an incremental encoder sees histories longer than the shortest it must handle.
  int history_max = 0;
  double beta_kl = 1e-3;            ///< weight of KL(q || N(0, I))
  /// AdamW's decoupled weight decay (0: Adam); against overfitting on long H3.6M runs.
  double weight_decay = 0.0;
  /// Style augmentation of training samples (0: off), drawn once per sample and applied alike
  /// to its history, target and demonstration, so that b meets more gaits than the takes hold:
  /// playback speed in [1 - w, 1 + w]; each joint's rotation away from its training mean
  /// scaled by [1 - a, 1 + a]; a constant posture offset (normal, this spread in radians per
  /// axis) on a fifth of the joints below the root. Never on validation samples.
  double augment_time_warp = 0.0;
  double augment_amplitude = 0.0;
  double augment_posture_rad = 0.0;
  /// Probability that a training sample is replayed left-right mirrored (kinematics/mirror.hpp):
  /// the same motion by the subject's mirror image, a second body of data for free. 0: off.
  double augment_mirror = 0.0;
  int validate_every = 200;
  int validation_samples = 256;
  std::uint64_t seed = 1;
  int threads = 1;
  double max_minutes = 0;  ///< wall-time limit (0: none); stops cleanly with a checkpoint
  int log_every = 10;      ///< CSV row and non-TTY progress line every this many steps
  int checkpoint_every = 500;
  std::filesystem::path checkpoint_dir;  ///< empty: <out>/checkpoint
};

struct TrainerConfig {
  DataConfig data;
  model::ModelConfig model;
  TrainConfig train;
  std::filesystem::path source;  ///< the YAML file
  std::string yaml_text;         ///< its content, stored in the model's training summary
};

/// Reads a YAML configuration. Unknown keys are errors (a typo must not silently train a
/// different model). @throws InputError naming the file (and line where known).
TrainerConfig load_config(const std::filesystem::path& path);

/// One motion of the training data, in the canonical layout at the model's frame rate.
struct TrainingTake {
  std::string name;
  kinematics::PoseSequence poses;
};

struct TrainingData {
  kinematics::Skeleton skeleton;
  double frame_time_s = 0;
  std::vector<TrainingTake> train, validation;
  std::string summary;  ///< what was loaded, dropped, split (for the log and model.json)
};

/// Loads the configured data source. @throws InputError for missing or malformed data.
TrainingData load_training_data(const TrainerConfig& config);

/// Data-parallel training (docs in README "Scaling out"): world_size processes, on one machine
/// or several, each with the whole model and 1/world_size of every batch; gradients averaged
/// over them (Gloo all-reduce over TCP). Rank 0 validates, checkpoints and writes the model.
struct DistributedOptions {
  int world_size = 1;
  int rank = 0;
  std::string master = "127.0.0.1:29500";  ///< HOST:PORT of rank 0's rendezvous store
  std::chrono::seconds timeout{120};       ///< to form the group, and for any one collective
};

struct TrainOptions {
  bool resume = false;
  std::ostream* progress = nullptr;  ///< progress bar and messages (nullptr: silent)
  DistributedOptions distributed;
};

struct TrainResult {
  int steps_done = 0;   ///< total, including resumed steps
  int steps_this_run = 0;
  double best_validation = 0;
  int best_step = 0;
  double wall_s = 0;
  double steps_per_s = 0;
  double samples_per_s = 0;
  bool interrupted = false;  ///< Ctrl-C or max_minutes
  std::string stop_reason;
  std::size_t gradient_bytes_per_step = 0;  ///< what each rank all-reduces per step (0: one rank)
};

/// Trains and writes the best model (by validation loss) to `out_dir` (model.json,
/// weights.pt, train_log.csv); the resumable checkpoint goes to train.checkpoint_dir.
/// SIGINT during training saves a checkpoint and the best model, then returns with
/// interrupted = true.
TrainResult train(const TrainerConfig& config, const TrainingData& data, const std::filesystem::path& out_dir,
                  const TrainOptions& options = {});

}  // namespace stylecast::train
