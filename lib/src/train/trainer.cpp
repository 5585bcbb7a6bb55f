// The training loop: sampling, losses, Adam, validation, checkpoints, progress.
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "data_parallel.hpp"
#include "model_impl.hpp"  // stylecast_model_internal
#include "stylecast/common/error.hpp"
#include "stylecast/kinematics/mirror.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/rotation.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::train {
namespace {

using json = nlohmann::json;
using model::MotionModel;
using Clock = std::chrono::steady_clock;

std::atomic<bool> g_interrupted{false};
extern "C" void on_sigint(int) { g_interrupted = true; }

// ---------------------------------------------------------------------------------------
// Normalisation statistics over the training data (in the model's canonical frame)

model::Normalisation compute_normalisation(const TrainerConfig& cfg, const TrainingData& data) {
  const auto& mc = cfg.model;
  const bool local = mc.canonicalise;
  const int P = local ? kinematics::local_dim(data.skeleton.joint_count()) : kinematics::pose_dim(data.skeleton.joint_count());
  const auto traj = kinematics::trajectory_dims(data.skeleton);
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(P), sq = Eigen::VectorXd::Zero(P), vsq = Eigen::VectorXd::Zero(P);
  double n = 0, nv = 0;
  auto add = [&](const kinematics::PoseSequence& poses) {
    for (Eigen::Index f = 0; f < poses.rows(); ++f) {
      const Eigen::VectorXd p = poses.row(f).transpose();
      sum += p;
      sq += p.cwiseAbs2();
      n += 1;
      if (f > 0) {
        const Eigen::VectorXd prev = poses.row(f - 1).transpose();
        vsq += (local ? kinematics::local_velocity(traj, prev, p) : Eigen::VectorXd(p - prev)).cwiseAbs2();
        nv += 1;
      }
    }
  };
  model::ModelInfo rows_info;  // what model::model_rows needs: skeleton, config, references
  rows_info.skeleton = data.skeleton;
  rows_info.config = mc;
  if (local) {
    // Joint rotations relative to their mean (kinematics::relative_to_references): no
    // exp-map wrap-around in the data. The mean of each take in its own first frame's terms.
    std::vector<kinematics::PoseSequence> locals;
    for (const auto& t : data.train) locals.push_back(kinematics::to_local(data.skeleton, t.poses, 0));
    rows_info.normalisation.rotation_references = kinematics::mean_joint_rotations(locals, data.skeleton.joint_count());
  }
  if (!mc.canonicalise) {
    for (const auto& t : data.train) add(t.poses);
  } else {
    // Windows canonicalised to their last history frame, as the policy sees them.
    std::mt19937_64 rng(cfg.train.seed + 17);
    const int W = mc.history + mc.horizon;
    for (const auto& t : data.train) {
      const int T = static_cast<int>(t.poses.rows());
      const int count = std::max(1, T / W * 2);
      for (int i = 0; i < count; ++i) {
        const int s = std::uniform_int_distribution<int>(0, T - W)(rng);
        const kinematics::PoseSequence w = t.poses.middleRows(s, W);
        add(model::model_rows(rows_info, w, mc.history - 1, nullptr));
      }
    }
  }
  const Eigen::VectorXd mean = sum / n;
  const Eigen::VectorXd stdv = (sq / n - mean.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
  const Eigen::VectorXd vstd = (vsq / std::max(nv, 1.0)).cwiseSqrt();
  model::Normalisation norm;
  std::vector<float> m, s, v;
  for (int i = 0; i < P; ++i) {
    if (mc.drop_global && i < 6) continue;
    if (stdv[i] < 1e-4) continue;  // no variance: held at the last observed value
    norm.dims.push_back(i);
    m.push_back(static_cast<float>(mean[i]));
    // Floors keep nearly constant dims from dominating a loss in normalised space.
    s.push_back(static_cast<float>(std::max(stdv[i], 1e-2)));
    v.push_back(static_cast<float>(std::max(vstd[i], 1e-3)));
  }
  norm.mean = Eigen::Map<Eigen::VectorXf>(m.data(), m.size());
  norm.std = Eigen::Map<Eigen::VectorXf>(s.data(), s.size());
  norm.velocity_std = Eigen::Map<Eigen::VectorXf>(v.data(), v.size());
  norm.rotation_references = rows_info.normalisation.rotation_references;
  return norm;
}

// ---------------------------------------------------------------------------------------
// Self-supervised samples

struct Batch {
  torch::Tensor history, target, demo;  // (B, H, D), (B, F, D), (B, L, D)
  torch::Tensor eps;                    // (B, Z) reparameterisation noise
};

/// One sample's style augmentation (TrainConfig::augment_*): the same for its history,
/// target and demonstration. Identity when every range is 0.
struct Augmentation {
  double speed = 1.0;                       // source frames per output frame
  double amplitude = 1.0;                   // scale of each joint's rotation away from its mean
  std::vector<Eigen::Quaterniond> posture;  // per joint, applied after the rotation (empty: none)
  const kinematics::MirrorMap* mirror = nullptr;  // left-right mirrored when set
  bool identity() const { return speed == 1.0 && amplitude == 1.0 && posture.empty() && mirror == nullptr; }
};

/// Frames [start, start + count) of `poses` played at `a.speed` (linear root, slerped joints),
/// with the amplitude and posture of `a` applied to the joints below the root. `references`:
/// the joints' training-mean rotations (exp-maps; empty: amplitude relative to no rotation).
/// Mirroring, when drawn, comes last.
kinematics::PoseSequence augmented(const kinematics::PoseSequence& poses, int start, int count, const Augmentation& a,
                                   const std::vector<Eigen::Vector3d>& references) {
  if (a.identity()) return poses.middleRows(start, count);
  if (a.mirror) {
    Augmentation rest = a;
    rest.mirror = nullptr;
    return kinematics::mirrored(*a.mirror, augmented(poses, start, count, rest, references));
  }
  const int T = static_cast<int>(poses.rows());
  const int J = (static_cast<int>(poses.cols()) - 3) / 3;
  kinematics::PoseSequence out(count, poses.cols());
  for (int k = 0; k < count; ++k) {
    const double t = (start + k) * a.speed;
    int i = static_cast<int>(std::floor(t));
    double f = t - i;
    if (i >= T - 1) {
      i = T - 1;
      f = 0;
    }
    const int n = std::min(i + 1, T - 1);
    out.row(k).head<3>() = (1 - f) * poses.row(i).head<3>() + f * poses.row(n).head<3>();
    for (int j = 0; j < J; ++j) {
      const int c = kinematics::rotation_index(j);
      const Eigen::Quaterniond q0 = kinematics::expmap_to_quaternion(poses.row(i).segment<3>(c).transpose());
      const Eigen::Quaterniond q1 = kinematics::expmap_to_quaternion(poses.row(n).segment<3>(c).transpose());
      Eigen::Quaterniond q = q0.slerp(f, q1);
      if (j > 0 && a.amplitude != 1.0) {
        const Eigen::Quaterniond ref = static_cast<int>(references.size()) > j
                                           ? kinematics::expmap_to_quaternion(references[static_cast<std::size_t>(j)])
                                           : Eigen::Quaterniond::Identity();
        const Eigen::Vector3d away = kinematics::quaternion_to_expmap(ref.conjugate() * q) * a.amplitude;
        q = ref * kinematics::expmap_to_quaternion(away);
      }
      if (j > 0 && !a.posture.empty()) q = q * a.posture[static_cast<std::size_t>(j)];
      out.row(k).segment<3>(c) = kinematics::quaternion_to_expmap(q.normalized()).transpose();
    }
  }
  return out;
}

class Sampler {
 public:
  /// `augment`: draw an Augmentation per sample (training); validation samples are the data's own.
  Sampler(const TrainerConfig& cfg, const std::vector<TrainingTake>& takes,
          const MotionModel::Impl& model, bool augment)
      : cfg_(cfg), takes_(takes), model_(model), dims_(model.info.normalisation.dims), augment_(augment) {
    const int W = cfg.model.history + cfg.model.horizon;
    std::vector<double> weights;
    for (const auto& t : takes) weights.push_back(std::max<double>(0, static_cast<double>(t.poses.rows()) - W + 1));
    pick_ = std::discrete_distribution<int>(weights.begin(), weights.end());
    if (augment_ && cfg.train.augment_mirror > 0) {
      try {
        mirror_ = kinematics::mirror_map(model.info.skeleton);
      } catch (const std::invalid_argument& e) {
        throw InputError(cfg.source.string(), std::string("train: augment_mirror: ") + e.what());
      }
    }
  }

  /// `history_frames` >= model.history; takes too short for it are redrawn.
  Batch sample(std::mt19937_64& rng, int B, int demo_frames, int history_frames) {
    const auto& mc = cfg_.model;
    const int H = history_frames, F = mc.horizon, L = demo_frames, D = static_cast<int>(dims_.size());
    Batch b;
    b.history = torch::empty({B, H, D});
    b.target = torch::empty({B, F, D});
    b.demo = torch::empty({B, L, D});
    b.eps = torch::empty({B, mc.latent});
    auto ah = b.history.accessor<float, 3>(), at = b.target.accessor<float, 3>(), ad = b.demo.accessor<float, 3>();
    auto ae = b.eps.accessor<float, 2>();
    for (int i = 0; i < B; ++i) {
      for (int attempt = 0;; ++attempt) {
        const auto& take = takes_[pick_(rng)];
        const Augmentation style = draw_augmentation(rng, static_cast<int>((take.poses.cols() - 3) / 3));
        // The take as played at the augmented speed has this many frames.
        const int T = static_cast<int>(std::floor((static_cast<double>(take.poses.rows()) - 1) / style.speed)) + 1;
        if (T < H + F) {
          if (attempt > 1000)
            throw InputError(cfg_.source.string(), "no training take has history + horizon (" + std::to_string(H + F) +
                                                       ") frames");
          continue;
        }
        const int s = std::uniform_int_distribution<int>(0, T - H - F)(rng);
        // Demonstration: L frames of the same take that tell nothing of the target frames
        // [s+H, s+H+F): ending in or before the history, or starting a horizon after the
        // target. A demonstration right after the target would begin where the target ends,
        // and b would learn to carry that pose (a leak validation, with the history as the
        // demonstration, cannot use: measured on H3.6M, KL rose to 3.5 nats while the
        // validation error grew).
        const int before = s + H - L + 1;               // starts 0 .. s+H-L
        const int after = T - L - (s + H + 2 * F) + 1;  // starts s+H+2F .. T-L
        const int choices = std::max(0, before) + std::max(0, after);
        if (choices == 0) {
          if (attempt > 1000)
            throw InputError(cfg_.source.string(), "no training take is long enough for a demonstration of " +
                                                       std::to_string(L) + " frames beside history and horizon");
          continue;
        }
        int d = std::uniform_int_distribution<int>(0, choices - 1)(rng);
        if (d >= std::max(0, before)) d = s + H + 2 * F + (d - std::max(0, before));
        // The rows the networks read: canonical / local to the last history frame (the
        // demonstration to its first, as MotionModel::encode_behavior does).
        const auto& refs = model_.info.normalisation.rotation_references;
        const kinematics::PoseSequence window =
            model_.model_rows(augmented(take.poses, s, H + F, style, refs), H - 1, nullptr);
        const kinematics::PoseSequence demo = model_.model_rows(augmented(take.poses, d, L, style, refs), 0, nullptr);
        for (int k = 0; k < D; ++k) {
          const int c = dims_[k];
          for (int f = 0; f < H; ++f) ah[i][f][k] = static_cast<float>(window(f, c));
          for (int f = 0; f < F; ++f) at[i][f][k] = static_cast<float>(window(H + f, c));
          for (int f = 0; f < L; ++f) ad[i][f][k] = static_cast<float>(demo(f, c));
        }
        break;
      }
      std::normal_distribution<float> normal;
      for (int z = 0; z < mc.latent; ++z) ae[i][z] = normal(rng);
    }
    return b;
  }

 private:
  Augmentation draw_augmentation(std::mt19937_64& rng, int joints) const {
    Augmentation a;
    const TrainConfig& t = cfg_.train;
    if (!augment_) return a;
    auto around_one = [&](double spread) {
      return spread > 0 ? std::uniform_real_distribution<double>(1 - spread, 1 + spread)(rng) : 1.0;
    };
    a.speed = around_one(t.augment_time_warp);
    a.amplitude = around_one(t.augment_amplitude);
    if (t.augment_mirror > 0 && std::bernoulli_distribution(t.augment_mirror)(rng)) a.mirror = &mirror_;
    if (t.augment_posture_rad > 0) {
      a.posture.assign(static_cast<std::size_t>(joints), Eigen::Quaterniond::Identity());
      std::normal_distribution<double> offset(0.0, t.augment_posture_rad);
      std::bernoulli_distribution chosen(0.2);
      for (int j = 1; j < joints; ++j)
        if (chosen(rng)) {
          const Eigen::Vector3d e(offset(rng), offset(rng), offset(rng));
          a.posture[static_cast<std::size_t>(j)] = kinematics::expmap_to_quaternion(e);
        }
    }
    return a;
  }

  const TrainerConfig& cfg_;
  const std::vector<TrainingTake>& takes_;
  const MotionModel::Impl& model_;
  std::vector<int> dims_;
  std::discrete_distribution<int> pick_;
  bool augment_;
  kinematics::MirrorMap mirror_;  // the skeleton's, when augment_mirror > 0
};

// ---------------------------------------------------------------------------------------
// Losses

struct Losses {
  torch::Tensor total, bc, info, style, kl;
};

/// Per-feature mean and standard deviation over time of network inputs (T, B, 2D) -> (B, 4D).
torch::Tensor feature_statistics(const torch::Tensor& x) {
  return torch::cat({x.mean(0), (x.var(0, /*unbiased=*/false) + 1e-6).sqrt()}, 1);
}

/// L_BC over the rolled-out horizon: L1 between generated and expert poses in normalised
/// space, or (`frame_l2`) the mean over frames of each frame's raw Euclidean error. L_info (fixed variance): || sg(b) - mu_phi(generated) ||^2 for the rollout under
/// the sample's own b and for one under another take's b (Eq. 3's b ~ p(b) line); or, with
/// `contrastive`, the same likelihood normalised over the batch (an InfoNCE bound).
Losses compute_losses(const MotionModel::Impl& m, const Batch& batch, double lambda_info, double beta_kl,
                      bool train, bool frame_l2, bool contrastive = false, double lambda_style = 0) {
  const auto& mc = m.info.config;
  const int F = mc.horizon;
  const int rolled = (F + mc.window - 1) / mc.window * mc.window;
  auto [mu, logvar] = m.encode_behavior(batch.demo);
  torch::Tensor b = train ? mu + torch::exp(0.5 * logvar) * batch.eps : mu;
  torch::Tensor h = m.encode_state(batch.history);
  const long H = batch.history.size(1);
  torch::Tensor last = batch.history.select(1, H - 1);
  torch::Tensor vel = m.last_velocity(batch.history);
  const MotionModel::Impl::Memory memory = m.memory_for(batch.history, batch.demo);
  // Under another take's b the memory is that take's demonstration too (a demonstration memory);
  // computed only when a cross-style term rolls out (once: gen_other).
  auto memory_other = [&] { return mc.memory_from_demo ? m.memory_for(batch.history, batch.demo.roll(1, 0)) : memory; };
  torch::Tensor gen = m.rollout(h, last, vel, b, rolled, memory);
  Losses out;
  const torch::Tensor error = gen.narrow(1, 0, F) - batch.target;
  out.bc = frame_l2 ? (error.pow(2).sum(2) + 1e-8).sqrt().mean() : (error.abs() / m.std).mean();
  out.kl = 0.5 * (mu.pow(2) + logvar.exp() - 1.0 - logvar).sum(1).mean();
  out.info = torch::zeros({});
  out.style = torch::zeros({});
  torch::Tensor gen_other;  // the rollout under another take's b, shared by L_info and L_style
  if (train && lambda_style > 0) {
    // L_style: the statistics of the generation under b' (another take's latent) are those
    // of the demonstration b' came from. The demonstrations are real motion, so this pulls
    // cross-style generations towards real styles rather than towards whatever q_phi reads.
    gen_other = m.rollout(h, last, vel, b.roll(1, 0), rolled, memory_other());
    const torch::Tensor target = feature_statistics(m.features(batch.demo)).roll(1, 0).detach();
    out.style = (feature_statistics(m.features(gen_other, last)) - target).abs().mean();
  }
  if (train && lambda_info > 0) {
    if (contrastive) {
      // -log q(b | generated) with the same fixed-variance Gaussian, normalised over the
      // batch's latents: generation i must be nearer its own b than the others'. Collapsing
      // every b to one point no longer helps, so b is not detached.
      const long B = b.size(0);
      torch::Tensor b_other = b.roll(1, 0);
      if (!gen_other.defined()) gen_other = m.rollout(h, last, vel, b_other, rolled, memory_other());
      torch::Tensor mu_other = m.encode_behavior(gen_other).first;
      torch::Tensor mu_own = m.encode_behavior(gen).first;
      torch::Tensor labels = torch::arange(B, torch::kLong);
      auto nce = [&](const torch::Tensor& mu_gen, const torch::Tensor& targets) {
        torch::Tensor d2 = (mu_gen.unsqueeze(1) - targets.unsqueeze(0)).pow(2).sum(2);  // (B, B)
        return torch::nn::functional::cross_entropy(-0.5 * d2, labels);
      };
      out.info = 0.5 * (nce(mu_other, b_other) + nce(mu_own, b));
    } else {
      torch::Tensor b_other = b.roll(1, 0).detach();
      if (!gen_other.defined()) gen_other = m.rollout(h, last, vel, b_other, rolled, memory_other());
      torch::Tensor mu_other = m.encode_behavior(gen_other).first;
      torch::Tensor mu_own = m.encode_behavior(gen).first;
      out.info = 0.5 * ((mu_other - b_other).pow(2).mean() + (mu_own - b.detach()).pow(2).mean());
    }
  }
  out.total = out.bc + lambda_info * out.info + lambda_style * out.style + beta_kl * out.kl;
  return out;
}

double learning_rate(const TrainConfig& t, int step) {
  if (t.lr_decay == "none") return t.lr;
  if (t.lr_decay == "step") return t.lr * std::pow(t.lr_final, step / std::max(1, t.lr_step_every));
  const double progress = std::min(1.0, static_cast<double>(step) / std::max(1, t.steps));
  return t.lr * (t.lr_final + (1.0 - t.lr_final) * 0.5 * (1.0 + std::cos(M_PI * progress)));
}

std::string format_duration(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  const long v = std::lround(s);
  char buf[32];
  if (v >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", v / 3600, (v / 60) % 60, v % 60);
  else
    std::snprintf(buf, sizeof buf, "%02ld:%02ld", v / 60, v % 60);
  return buf;
}

struct CheckpointState {
  int step = 0;
  double best_val = INFINITY;
  int best_step = 0;
  double elapsed_s = 0;
  std::string rng;
};

void save_checkpoint(const std::filesystem::path& dir, const MotionModel& model, torch::optim::AdamW& opt,
                     const CheckpointState& st) {
  model.save(dir / "model");
  torch::save(opt, (dir / "optimizer.pt.tmp").string());
  std::filesystem::rename(dir / "optimizer.pt.tmp", dir / "optimizer.pt");
  json j{{"step", st.step}, {"best_val", st.best_val}, {"best_step", st.best_step},
         {"elapsed_s", st.elapsed_s}, {"rng", st.rng}};
  {
    std::ofstream os(dir / "state.json.tmp");
    os << j.dump(2) << "\n";
    if (!os) throw InputError((dir / "state.json").string(), "cannot write");
  }
  std::filesystem::rename(dir / "state.json.tmp", dir / "state.json");
}

}  // namespace

TrainResult train(const TrainerConfig& cfg, const TrainingData& data, const std::filesystem::path& out_dir,
                  const TrainOptions& options) {
  const auto& tc = cfg.train;
  std::ostream null_stream(nullptr);
  // Rank 0 speaks for the group and writes the model, the log and the checkpoints.
  const bool lead = options.distributed.rank == 0;
  std::ostream& log = options.progress && lead ? *options.progress : null_stream;
  torch::set_num_threads(tc.threads);
  const std::filesystem::path ckpt_dir = tc.checkpoint_dir.empty() ? out_dir / "checkpoint" : tc.checkpoint_dir;
  if (lead) {
    std::filesystem::create_directories(out_dir);
    std::filesystem::create_directories(ckpt_dir);
  }

  // The model: fresh, or the checkpoint's (whose normalisation then wins).
  CheckpointState st;
  std::mt19937_64 rng(tc.seed);
  std::unique_ptr<MotionModel> model;
  const bool resuming = options.resume && std::filesystem::exists(ckpt_dir / "state.json");
  if (options.resume && !resuming) log << "no checkpoint in " << ckpt_dir.string() << ": starting fresh\n";
  if (resuming) {
    model = std::make_unique<MotionModel>(MotionModel::load(ckpt_dir / "model"));
    std::ifstream is(ckpt_dir / "state.json");
    try {
      const json j = json::parse(is);
      st.step = j.at("step").get<int>();
      st.best_val = j.at("best_val").is_number() ? j.at("best_val").get<double>() : INFINITY;
      st.best_step = j.at("best_step").get<int>();
      st.elapsed_s = j.at("elapsed_s").get<double>();
      std::istringstream(j.at("rng").get<std::string>()) >> rng;
    } catch (const json::exception& e) {
      throw InputError((ckpt_dir / "state.json").string(), std::string("corrupt checkpoint state: ") + e.what());
    }
    log << "resuming from " << ckpt_dir.string() << " at step " << st.step << "\n";
  } else {
    model::ModelInfo info;
    info.skeleton = data.skeleton;
    info.frame_time_s = data.frame_time_s;
    info.config = cfg.model;
    info.config.history_max = tc.history_max;  // what the node's encoder may run on for (ModelConfig)
    info.normalisation = compute_normalisation(cfg, data);
    model = std::make_unique<MotionModel>(info, tc.seed);
  }
  auto& m = model->impl();
  log << "data: " << data.summary << "\n";
  log << "model: " << m.dims << " modelled dims of " << m.info.pose_dim() << ", " << model->parameter_count()
      << " parameters (" << std::fixed << std::setprecision(1) << model->parameter_count() * 4.0 / 1e6
      << " MB float32)\n"
      << std::defaultfloat << std::setprecision(6);

  // AdamW: decoupled weight decay (train.weight_decay; 0 is plain Adam).
  torch::optim::AdamW opt(m.parameters(), torch::optim::AdamWOptions(tc.lr).weight_decay(tc.weight_decay));
  if (resuming) torch::load(opt, (ckpt_dir / "optimizer.pt").string());

  // The group: every rank starts from rank 0's weights, and from the same step.
  DataParallel group(options.distributed);
  if (group.world_size() > 1) {
    if (tc.batch < group.world_size())
      throw InputError(cfg.source.string(), "train.batch " + std::to_string(tc.batch) + " is smaller than the " +
                                                std::to_string(group.world_size()) + " ranks");
    const std::int64_t step0 = group.from_rank0(st.step);
    if (step0 != st.step)
      throw InputError(ckpt_dir.string(), "rank " + std::to_string(group.rank()) + " resumed at step " +
                                              std::to_string(st.step) + ", rank 0 at step " + std::to_string(step0) +
                                              ": every rank resumes from the same checkpoint");
    torch::NoGradGuard no_grad;
    std::vector<torch::Tensor> weights = m.parameters();
    group.broadcast(weights);
    log << "data parallel: " << group.world_size() << " ranks, " << tc.batch / group.world_size()
        << " samples each per step, rendezvous at " << options.distributed.master << "\n";
  }

  // Fixed validation set: its own seed; demonstrations as long as predict() uses (the history).
  Sampler train_sampler(cfg, data.train, m, /*augment=*/true);
  Sampler val_sampler(cfg, data.validation, m, /*augment=*/false);
  std::vector<Batch> val_batches;
  {
    std::mt19937_64 vrng(tc.seed + 1000003);
    for (int left = tc.validation_samples; left > 0; left -= 64)
      val_batches.push_back(
          val_sampler.sample(vrng, std::min(64, left), std::min(cfg.model.demo_length, cfg.model.history),
                             cfg.model.history));
  }
  const bool frame_l2 = tc.bc_loss == "frame_l2";
  auto validate = [&]() {
    torch::NoGradGuard no_grad;
    double sum = 0, n = 0;
    for (const auto& vb : val_batches) {
      sum += compute_losses(m, vb, 0, 0, false, frame_l2).bc.item<double>() * vb.history.size(0);
      n += vb.history.size(0);
    }
    return sum / n;
  };

  // Best model in memory (written to out_dir when it improves).
  auto write_best = [&](double val, int step) {
    json summary{{"data", data.summary},       {"config_file", cfg.source.string()}, {"config_yaml", cfg.yaml_text},
                 {"info_loss", tc.info_loss}, {"bc_loss", tc.bc_loss},
                 {"best_step", step},          {"best_validation_l1", val},         {"steps_planned", tc.steps},
                 {"lambda_info", tc.lambda_info}, {"lambda_style", tc.lambda_style},
                 {"history_max", tc.history_max}, {"beta_kl", tc.beta_kl},          {"seed", tc.seed}};
    m.info.training_json = summary.dump();
    model->save(out_dir);
  };

  const bool tty = lead && isatty(fileno(stderr)) && options.progress == &std::cerr;
  const bool csv_exists = resuming && std::filesystem::exists(out_dir / "train_log.csv");
  std::ofstream csv;
  if (lead) {
    csv.open(out_dir / "train_log.csv", csv_exists ? std::ios::app : std::ios::trunc);
    if (!csv_exists) csv << "step,elapsed_s,lr,loss,l_bc,l_info,l_style,kl,val_l_bc,steps_per_s\n";
  }

  g_interrupted = false;
  auto previous_handler = std::signal(SIGINT, on_sigint);
  const auto t0 = Clock::now();
  const double elapsed0 = st.elapsed_s;
  auto elapsed = [&] { return std::chrono::duration<double>(Clock::now() - t0).count(); };
  const int start_step = st.step;
  double acc_loss = 0, acc_bc = 0, acc_info = 0, acc_style = 0, acc_kl = 0;
  int acc_n = 0;
  double last_val = NAN;
  TrainResult result;
  std::uniform_int_distribution<int> demo_len(cfg.model.demo_min, cfg.model.demo_length);
  std::uniform_int_distribution<int> history_len(cfg.model.history, std::max(cfg.model.history, tc.history_max));

  if (!resuming && lead) {
    last_val = validate();
    st.best_val = last_val;
    st.best_step = 0;
    write_best(last_val, 0);
    log << "step 0: validation L1 " << last_val << " (zero-velocity, the untrained model)\n";
    csv << "0,0," << tc.lr << ",,,,,," << last_val << ",\n";
  }

  while (st.step < tc.steps) {
    // A stop is taken by all ranks together (one of them alone would leave the others waiting).
    const bool out_of_time = tc.max_minutes > 0 && elapsed0 + elapsed() >= tc.max_minutes * 60.0;
    if (group.any(g_interrupted || out_of_time)) {
      result.stop_reason = g_interrupted      ? "interrupted (SIGINT)"
                           : out_of_time      ? "max_minutes reached"
                                              : "stopped by another rank";
      break;
    }
    const double lr = learning_rate(tc, st.step);
    for (auto& group : opt.param_groups()) static_cast<torch::optim::AdamWOptions&>(group.options()).lr(lr);
    const int demo_frames = demo_len(rng);
    Batch batch = train_sampler.sample(rng, tc.batch, demo_frames, history_len(rng));
    // Every rank draws the same global batch (one random stream) and learns from its slice.
    const auto [first, count] = group.slice(tc.batch);
    if (group.world_size() > 1)
      batch = Batch{batch.history.narrow(0, first, count), batch.target.narrow(0, first, count),
                    batch.demo.narrow(0, first, count), batch.eps.narrow(0, first, count)};
    opt.zero_grad();
    Losses losses = compute_losses(m, batch, tc.lambda_info, tc.beta_kl, true, frame_l2, tc.info_loss == "contrastive",
                                   tc.lambda_style);
    losses.total.backward();
    if (group.world_size() > 1) result.gradient_bytes_per_step = group.average_gradients(m.parameters(), count, tc.batch);
    if (tc.clip > 0) torch::nn::utils::clip_grad_norm_(m.parameters(), tc.clip);
    opt.step();
    ++st.step;
    acc_loss += losses.total.item<double>();
    acc_bc += losses.bc.item<double>();
    acc_info += losses.info.item<double>();
    acc_style += losses.style.item<double>();
    acc_kl += losses.kl.item<double>();
    ++acc_n;

    bool validated = false;
    if (lead && (st.step % tc.validate_every == 0 || st.step == tc.steps)) {
      last_val = validate();
      validated = true;
      if (last_val < st.best_val) {
        st.best_val = last_val;
        st.best_step = st.step;
        write_best(last_val, st.step);
      }
    }
    const double t = elapsed();
    const double rate = (st.step - start_step) / std::max(t, 1e-9);
    if (st.step % tc.log_every == 0 || validated || tty) {
      double eta = (tc.steps - st.step) / std::max(rate, 1e-9);
      if (tc.max_minutes > 0) eta = std::min(eta, tc.max_minutes * 60.0 - elapsed0 - t);
      std::ostringstream line;
      line << std::fixed << "step " << st.step << "/" << tc.steps << std::setprecision(4) << "  bc "
           << acc_bc / acc_n << "  info " << acc_info / acc_n << "  style " << acc_style / acc_n << "  kl " << std::setprecision(2) << acc_kl / acc_n
           << std::setprecision(4) << "  val " << last_val << " (best " << st.best_val << " @" << st.best_step << ")"
           << std::setprecision(2) << "  " << rate << " steps/s  " << rate * tc.batch << " samples/s  ETA "
           << format_duration(eta);
      if (tty)
        log << "\r" << line.str() << "\033[K" << std::flush;
      else if (st.step % tc.log_every == 0 || validated)
        log << line.str() << "\n" << std::flush;
    }
    if (lead && (st.step % tc.log_every == 0 || validated)) {
      csv << st.step << "," << elapsed0 + t << "," << lr << "," << acc_loss / acc_n << "," << acc_bc / acc_n << ","
          << acc_info / acc_n << "," << acc_style / acc_n << "," << acc_kl / acc_n << ",";
      if (validated) csv << last_val;
      csv << "," << rate << "\n" << std::flush;
      acc_loss = acc_bc = acc_info = acc_style = acc_kl = 0;
      acc_n = 0;
    }
    if (lead && st.step % tc.checkpoint_every == 0) {
      st.elapsed_s = elapsed0 + elapsed();
      std::ostringstream r;
      r << rng;
      st.rng = r.str();
      save_checkpoint(ckpt_dir, *model, opt, st);
    }
  }
  if (tty) log << "\n";
  std::signal(SIGINT, previous_handler);
  if (result.stop_reason.empty()) result.stop_reason = "finished";

  st.elapsed_s = elapsed0 + elapsed();
  {
    std::ostringstream r;
    r << rng;
    st.rng = r.str();
  }
  if (lead) save_checkpoint(ckpt_dir, *model, opt, st);

  result.steps_done = st.step;
  result.steps_this_run = st.step - start_step;
  result.wall_s = elapsed();
  result.steps_per_s = result.steps_this_run / std::max(result.wall_s, 1e-9);
  result.samples_per_s = result.steps_per_s * tc.batch;
  result.best_validation = st.best_val;
  result.best_step = st.best_step;
  result.interrupted = result.stop_reason != "finished";
  if (!lead) return result;

  // The shipped model: the best validation checkpoint, with the run's summary.
  {
    if (!std::filesystem::exists(out_dir / "model.json"))
      throw InputError(out_dir.string(),
                       "holds no best model: the best validation step (" + std::to_string(st.best_step) +
                           ") was written to the --out of the run that reached it (the checkpoint in " +
                           ckpt_dir.string() + " is saved; resume with that --out)");
    auto best = MotionModel::load(out_dir);
    json summary = json::parse(best.info().training_json);
    summary["steps_done"] = st.step;
    summary["stop_reason"] = result.stop_reason;
    summary["wall_s_total"] = st.elapsed_s;
    summary["steps_per_s_last_run"] = result.steps_per_s;
    summary["samples_per_s_last_run"] = result.samples_per_s;
    summary["batch"] = tc.batch;
    summary["threads"] = tc.threads;
    summary["ranks"] = group.world_size();
    best.impl().info.training_json = summary.dump();
    best.save(out_dir);
  }
  log << result.stop_reason << " at step " << st.step << ": best validation L1 " << st.best_val << " at step "
      << st.best_step << "; " << result.steps_per_s << " steps/s, " << result.samples_per_s << " samples/s over "
      << format_duration(result.wall_s) << "; model in " << out_dir.string() << ", checkpoint in "
      << ckpt_dir.string() << "\n";
  return result;
}

}  // namespace stylecast::train
