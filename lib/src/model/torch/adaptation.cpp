// Test-time adaptation of the policy to one demonstration (AdaptOptions, docs/MODEL.md).
//
// Why: b alone can only select among the gaits the policy learned; a style it never saw is
// mapped onto the nearest learned one. A few gradient steps on the demonstration's own
// behaviour-cloning loss let the decoder produce the new gait (the inner loop of few-shot
// motion prediction by meta-learning, the paper's ref. [12]); the L2 pull to the trained
// weights keeps what the policy knows about moving at all.
#include <chrono>
#include <stdexcept>

#include "internal/model_impl.hpp"
#include "stylecast/model/foot_contact.hpp"

namespace stylecast::model {

MotionModel MotionModel::clone() const {
  auto copy = std::make_unique<Impl>(impl_->info, 1);
  copy->source = impl_->source;
  torch::NoGradGuard no_grad;
  const auto from = impl_->named_parameters();
  const auto to = copy->named_parameters();
  for (std::size_t i = 0; i < from.size(); ++i) to[i].second.copy_(from[i].second);
  return MotionModel(std::move(copy));
}

Adaptation MotionModel::adapt(const PoseSequence& demo, const AdaptOptions& o) const {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto& info = impl_->info;
  const int m = info.config.window;
  if (o.steps < 0 || o.latent_steps < 0 || o.history < 2 || o.target < 1 || o.stride < 1 || !(o.lr_latent >= 0) ||
      !(o.lr_weights >= 0) || !(o.pull >= 0) || !(o.max_seconds >= 0) || !(o.foot_contact >= 0))
    throw std::invalid_argument("adapt: options out of range (steps, latent_steps >= 0; history >= 2; target, stride >= 1)");
  if (o.scope != "latent" && o.scope != "decoder" && o.scope != "policy")
    throw std::invalid_argument("adapt: scope must be latent, decoder or policy, not '" + o.scope + "'");
  check_poses(info, demo, "adapt", o.min_demo_frames(m));
  const int T = static_cast<int>(demo.rows());
  const int F = std::min(o.target, T - o.history);  // episode continuation, at least one window
  const int H = o.history;

  Adaptation out{clone(), Eigen::VectorXf(), 0, 0, 0, 0, 0};
  Impl& a = out.model.impl();
  // Episodes, each in the canonical frame of its last history frame, as the trainer samples.
  std::vector<torch::Tensor> histories, targets;
  std::vector<PoseSequence> rows;
  for (int s = 0; s + H + F <= T; s += o.stride) {
    rows.push_back(a.model_rows(demo.middleRows(s, H + F), H - 1, nullptr));
    const torch::Tensor w = a.modelled(rows.back());
    histories.push_back(w.narrow(0, 0, H));
    targets.push_back(w.narrow(0, H, F));
  }
  out.episodes = static_cast<int>(histories.size());
  const long N = out.episodes;
  const torch::Tensor history = torch::stack(histories), target = torch::stack(targets);
  const int rolled = (F + m - 1) / m * m;

  torch::Tensor b0;
  {
    torch::NoGradGuard no_grad;
    b0 = a.encode_behavior(a.demo_tensor(demo)).first;  // (1, Z)
  }
  torch::Tensor b = b0.clone().set_requires_grad(true);
  std::vector<torch::Tensor> weights, anchors;
  for (auto& [name, t] : a.named_parameters()) {
    const bool adapted = (o.scope == "decoder" && (name.rfind("policy.decoder.", 0) == 0 || name.rfind("policy.head.", 0) == 0)) ||
                         (o.scope == "policy" && name.rfind("policy.", 0) == 0);
    t.set_requires_grad(adapted);
    if (adapted) {
      weights.push_back(t);
      anchors.push_back(t.detach().clone());
    }
  }
  torch::optim::Adam opt_b({b}, torch::optim::AdamOptions(o.lr_latent));
  std::unique_ptr<torch::optim::Adam> opt_w;
  if (!weights.empty()) opt_w = std::make_unique<torch::optim::Adam>(weights, torch::optim::AdamOptions(o.lr_weights));

  // The encoder's state of the episodes' histories does not change unless the encoder adapts.
  torch::Tensor h_fixed;
  if (o.scope != "policy") {
    torch::NoGradGuard no_grad;
    h_fixed = a.encode_state(history);
  }
  const torch::Tensor last = history.select(1, H - 1), vel = a.last_velocity(history);
  // The memory over each episode's history (or the demonstration); recomputed in every step
  // only for the scope that adapts the query and key maps (policy).
  const torch::Tensor memory_source = info.config.memory_from_demo ? a.demo_tensor(demo) : history;
  auto memory = [&] { return a.memory_of(memory_source, history); };
  const Impl::Memory memory_fixed = o.scope == "policy" ? Impl::Memory{} : memory();
  // The foot-contact term's feet as tensors: the step error of each is
  // base + now g(frame) - before g(frame - 1), g a row of the (N F, D) generated frames.
  // Filled through accessors: indexing a tensor element by element costs a dispatch each.
  const FootContactTerm feet = foot_contact_term(info, demo, rows, H, F, o.foot_contact);
  torch::Tensor foot_base, foot_now, foot_before, foot_at, foot_prev;
  if (!feet.empty()) {
    const long P = static_cast<long>(feet.planted.size()), D = a.dims;
    foot_base = torch::empty({P, 2});
    foot_now = torch::empty({P, 2, D});
    foot_before = torch::empty({P, 2, D});
    foot_at = torch::empty({P}, torch::kLong);
    foot_prev = torch::empty({P}, torch::kLong);
    auto base = foot_base.accessor<float, 2>();
    auto now = foot_now.accessor<float, 3>(), before = foot_before.accessor<float, 3>();
    auto at = foot_at.accessor<long, 1>(), prev = foot_prev.accessor<long, 1>();
    for (long p = 0; p < P; ++p) {
      const PlantedFoot& pf = feet.planted[static_cast<std::size_t>(p)];
      for (int c = 0; c < 2; ++c) {
        base[p][c] = pf.base[c];
        for (long d = 0; d < D; ++d) {
          now[p][c][d] = pf.now(c, d);
          before[p][c][d] = pf.before(c, d);
        }
      }
      at[p] = static_cast<long>(pf.episode) * F + pf.frame;
      prev[p] = static_cast<long>(pf.episode) * F + std::max(0, pf.frame - 1);  // `before` is 0 at frame 0
    }
  }
  auto bc_loss = [&] {
    const torch::Tensor h = h_fixed.defined() ? h_fixed : a.encode_state(history);
    const torch::Tensor gen =
        a.rollout(h, last, vel, b.expand({N, b.size(1)}), rolled, o.scope == "policy" ? memory() : memory_fixed);
    torch::Tensor loss = ((gen.narrow(1, 0, F) - target).abs() / a.std).mean();
    if (foot_base.defined()) {
      const torch::Tensor g = gen.narrow(1, 0, F).reshape({N * F, a.dims});
      const torch::Tensor error = foot_base + torch::bmm(foot_now, g.index_select(0, foot_at).unsqueeze(2)).squeeze(2) -
                                  torch::bmm(foot_before, g.index_select(0, foot_prev).unsqueeze(2)).squeeze(2);
      const double eps = FootContactTerm::kEpsMm;
      loss = loss + feet.weight * ((error.pow(2).sum(1) + eps * eps).sqrt() - eps).mean();
    }
    return loss;
  };
  for (int step = 0; step < o.steps; ++step) {
    if (o.max_seconds > 0 && std::chrono::duration<double>(Clock::now() - start).count() > o.max_seconds) break;
    const bool tune_weights = opt_w && step >= o.latent_steps;
    torch::Tensor loss = bc_loss();
    if (step == 0) out.loss_before = loss.item<double>();
    if (tune_weights && o.pull > 0)
      for (std::size_t i = 0; i < weights.size(); ++i) loss = loss + o.pull * (weights[i] - anchors[i]).pow(2).sum();
    opt_b.zero_grad();
    if (opt_w) opt_w->zero_grad();
    loss.backward();
    opt_b.step();
    if (tune_weights) opt_w->step();
    ++out.steps;
  }
  for (auto& t : a.parameters()) t.set_requires_grad(false);
  {
    torch::NoGradGuard no_grad;
    out.loss_after = bc_loss().item<double>();
    if (out.steps == 0) out.loss_before = out.loss_after;
    const torch::Tensor bf = b.detach().squeeze(0).contiguous();
    out.b = Eigen::Map<const Eigen::VectorXf>(bf.data_ptr<float>(), bf.numel());
  }
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace stylecast::model
