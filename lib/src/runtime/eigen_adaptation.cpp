// Test-time adaptation on the Eigen network (eigen_network.hpp), so the node adapts to a
// demonstration without libtorch. The same episodes, loss, optimiser and pull as
// MotionModel::adapt (lib/src/model/torch/adaptation.cpp, the reference a unit test compares
// it with); the gradients are written out by hand.
//
// The rollout being differentiated, per episode (one column each), window j = 0, 1, ...:
//   hd = h_j                                    (h_0: the encoder over the episode's history)
//   m times: x = [(pose - mean) / std * mask ; velocity / velocity_std ; b]
//            hd = GRUCell(x, hd); velocity = (W hd + c) * velocity_std
//            pose = pose + R(pose[heading]) velocity    (R = identity without local motion)
//   h_{j+1} = encoder GRU over the window's frames from h_j (weights fixed)
// and the loss is the mean over episodes, frames < F and dims of |pose - target| / std, plus
// the foot-contact term (foot_contact.hpp), linear in the poses but for its norm.
// b and the decoder (GRUCell, head) are adapted; the encoder's weights never are, but the
// gradient flows back through its feedback of each window into the windows before.
#define EIGEN_USE_BLAS
#include <chrono>
#include <stdexcept>

#include "eigen_network.hpp"
#include "stylecast/model/foot_contact.hpp"

namespace stylecast::runtime {
namespace {

/// torch::optim::Adam's update (betas 0.9, 0.999, eps 1e-8, bias-corrected), in float as torch.
struct Adam {
  MatF m, v;
  int t = 0;
  void step(MatF& p, const MatF& g, float lr) {
    if (m.size() == 0) {
      m = MatF::Zero(p.rows(), p.cols());
      v = MatF::Zero(p.rows(), p.cols());
    }
    ++t;
    constexpr float b1 = 0.9f, b2 = 0.999f, eps = 1e-8f;
    m = b1 * m + (1 - b1) * g;
    v = b2 * v + (1 - b2) * g.cwiseProduct(g);
    const float c1 = 1 - std::pow(b1, static_cast<float>(t)), c2 = std::sqrt(1 - std::pow(b2, static_cast<float>(t)));
    p.array() -= (lr / c1) * m.array() / (v.array().sqrt() / c2 + eps);
  }
};

/// One GRU step's values that its backward pass needs.
struct GruStep {
  MatF x, h_in, r, z, n, gh_n;  // x: the whole input (I x N)
};

/// h <- GRU(x, h), keeping what backward needs.
void gru_forward(const Gru& g, const MatF& x, MatF& h, GruStep& s) {
  const int H = g.hidden;
  s.x = x;
  s.h_in = h;
  MatF gi, gh;
  product(gi, g.w_ih, x);
  gi.colwise() += g.b_ih;
  product(gh, g.w_hh, h);
  gh.colwise() += g.b_hh;
  s.r = (gi.topRows(H) + gh.topRows(H)).array().logistic().matrix();
  s.z = (gi.middleRows(H, H) + gh.middleRows(H, H)).array().logistic().matrix();
  s.gh_n = gh.bottomRows(H);
  s.n = (gi.bottomRows(H).array() + s.r.array() * s.gh_n.array()).tanh().matrix();
  h = ((1.0f - s.z.array()) * s.n.array() + s.z.array() * h.array()).matrix();
}

struct GruGrad {
  MatF w_ih, w_hh;
  VecF b_ih, b_hh;
  void zero(const Gru& g) {
    w_ih = MatF::Zero(g.w_ih.rows(), g.w_ih.cols());
    w_hh = MatF::Zero(g.w_hh.rows(), g.w_hh.cols());
    b_ih = VecF::Zero(g.b_ih.size());
    b_hh = VecF::Zero(g.b_hh.size());
  }
};

/// Backward of one GRU step: dh (in: d h_out, out: d h_in), dx = d x; weight gradients added
/// to `grad` when given.
void gru_backward(const Gru& g, const GruStep& s, MatF& dh, MatF& dx, GruGrad* grad) {
  const int H = g.hidden;
  const auto one_z = 1.0f - s.z.array();
  const MatF dn = (dh.array() * one_z).matrix();
  const MatF dz = (dh.array() * (s.h_in.array() - s.n.array())).matrix();
  MatF dgi(3 * H, dh.cols()), dgh(3 * H, dh.cols());
  const auto da_n = dn.array() * (1.0f - s.n.array().square());
  const auto dr = da_n * s.gh_n.array();
  dgi.topRows(H) = (dr * s.r.array() * (1.0f - s.r.array())).matrix();
  dgi.middleRows(H, H) = (dz.array() * s.z.array() * one_z).matrix();
  dgi.bottomRows(H) = da_n.matrix();
  dgh.topRows(2 * H) = dgi.topRows(2 * H);
  dgh.bottomRows(H) = (da_n * s.r.array()).matrix();
  MatF dh_in = (dh.array() * s.z.array()).matrix();
  dh_in.noalias() += g.w_hh.transpose() * dgh;
  dx.noalias() = g.w_ih.transpose() * dgi;
  if (grad) {
    grad->w_ih.noalias() += dgi * s.x.transpose();
    grad->w_hh.noalias() += dgh * s.h_in.transpose();
    grad->b_ih += dgi.rowwise().sum();
    grad->b_hh += dgh.rowwise().sum();
  }
  dh = std::move(dh_in);
}

class Episodes {
 public:
  Episodes(const EigenNetwork& net, const PoseSequence& demo, const model::AdaptOptions& o) {
    const int T = static_cast<int>(demo.rows());
    H_ = o.history;
    F_ = std::min(o.target, T - o.history);
    const int m = net.info_.config.window;
    frames_ = (F_ + m - 1) / m * m;
    std::vector<MatF> windows;
    std::vector<PoseSequence> rows;
    for (int s = 0; s + H_ + F_ <= T; s += o.stride) {
      rows.push_back(net.model_rows(demo.middleRows(s, H_ + F_), H_ - 1, nullptr));
      windows.push_back(net.modelled_rows(rows.back()));  // D x (H + F)
    }
    feet_ = model::foot_contact_term(net.info_, demo, rows, H_, F_, o.foot_contact);
    N_ = static_cast<int>(windows.size());
    const int D = net.D_;
    target_.assign(F_, MatF(D, N_));
    for (int f = 0; f < F_; ++f)
      for (int i = 0; i < N_; ++i) target_[f].col(i) = windows[i].col(H_ + f);
    // The encoder's state of each history (fixed: the encoder does not adapt), its last pose
    // and last velocity, as MotionModel::Impl::rollout_from starts.
    h0_ = MatF::Zero(net.encoder_.hidden, N_);
    MatF x(2 * D, N_), gi, gh, pose(D, N_), velocity(D, N_);
    for (int t = 0; t < H_; ++t) {
      for (int i = 0; i < N_; ++i) {
        pose.col(i) = windows[i].col(t);
        velocity.col(i) = t > 0 ? net.local_delta(windows[i].col(t - 1), windows[i].col(t)) : VecF::Zero(D);
      }
      net.features_into(pose, velocity, x);
      net.encoder_.step(x, h0_, gi, gh);
    }
    pose0_ = pose;
    velocity0_ = velocity;
    if (net.info_.config.has_memory()) {  // each episode's memory over its own history
      memory_.resize(N_);
      MatF v(D, H_);
      for (int i = 0; i < N_; ++i) {
        v.col(0).setZero();  // frame 0 has no velocity (and no key reads it)
        for (int t = 1; t < H_; ++t) v.col(t) = net.velocity_features(windows[i].col(t - 1), windows[i].col(t));
        net.memory_of(v, memory_[i]);
        tails_.push_back(memory_[i].tail);
      }
    }
  }

  int count() const { return N_; }

  /// The loss (mean |gen - target| / std) of the network under b; with `grad_b` (and
  /// `grad`, the decoder and head) its gradients.
  double loss(const EigenNetwork& net, const VecF& b, VecF* grad_b, GruGrad* grad_dec, MatF* grad_head_w,
              VecF* grad_head_b) {
    forward(net, b);
    const int D = net.D_;
    const double scale = 1.0 / (static_cast<double>(N_) * F_ * D);
    double total = 0;
    for (int f = 0; f < F_; ++f)
      total += ((pose_[f + 1] - target_[f]).array().abs().colwise() / net.std_.array()).sum();
    const double feet = foot_loss(nullptr);
    if (grad_b) backward(net, static_cast<float>(scale), *grad_b, grad_dec, grad_head_w, grad_head_b);
    return total * scale + feet;
  }

 private:
  void forward(const EigenNetwork& net, const VecF& b) {
    const int m = net.info_.config.window, D = net.D_;
    const int W = frames_ / m;
    pose_.assign(frames_ + 1, MatF());
    velocity_.assign(frames_ + 1, MatF());
    dec_.assign(frames_, GruStep());
    enc_.assign(W > 1 ? (W - 1) * m : 0, GruStep());
    rotated_.assign(frames_, MatF());
    pose_[0] = pose0_;
    velocity_[0] = velocity0_;
    const MatF bs = b.replicate(1, N_);
    const int Z = net.info_.config.latent;
    const bool memory = !memory_.empty();
    MatF h = h0_, x(2 * D + Z + (memory ? D : 0), N_), head;
    for (int i = 0; memory && i < N_; ++i) memory_[i].tail = tails_[i];  // every pass starts from the history
    for (int j = 0; j < W; ++j) {
      MatF hd = h;
      for (auto& mem : memory_)
        if (!mem.empty()) net.attend(mem);
      for (int k = 0; k < m; ++k) {
        const int t = j * m + k;
        net.features_into(pose_[t], velocity_[t], x);
        x.middleRows(2 * D, Z) = bs;
        for (int i = 0; memory && i < N_; ++i) {  // constant in the backward pass (the query reads no gradient)
          if (memory_[i].empty()) x.col(i).tail(D).setZero();
          else x.col(i).tail(D) = memory_[i].attended.col(k);
        }
        gru_forward(net.decoder_, x, hd, dec_[t]);
        product(head, net.head_w_, hd);
        head.colwise() += net.head_b_;
        // The memory's direct path (ModelConfig::memory_residual) adds a constant of the
        // backward pass: the gate is not adapted.
        if (memory && net.memory_gate_.size())
          head += (x.bottomRows(D).array().colwise() * net.memory_gate_.array()).matrix();
        velocity_[t + 1] = head.array().colwise() * net.vstd_.array();
        MatF step = velocity_[t + 1];
        if (net.local()) net.rotate_horizontal(step, VecF(pose_[t].row(net.th_).transpose()));
        rotated_[t] = step;
        pose_[t + 1] = pose_[t] + step;
      }
      if (j + 1 < W) {  // the window fed back into the encoder
        MatF xe(2 * D, N_);
        MatF generated(D, m * N_);  // velocity features of the window, episode i's at columns i m ..
        for (int k = 0; k < m; ++k) {
          const int t = j * m + k;
          net.features_into(pose_[t + 1], feedback_velocity(net, t), xe);
          gru_forward(net.encoder_, xe, h, enc_[j * m + k]);
          for (int i = 0; memory && i < N_; ++i) generated.col(static_cast<Eigen::Index>(i) * m + k) = xe.col(i).segment(D, D);
        }
        for (int i = 0; memory && i < N_; ++i)
          if (!memory_[i].empty()) net.advance_tail(memory_[i], generated.middleCols(static_cast<Eigen::Index>(i) * m, m));
      }
    }
  }

  /// The foot-contact term of the last forward pass; with dP, its gradient added (dP[t]: pose_[t],
  /// generated frame t - 1).
  double foot_loss(std::vector<MatF>* dP) const {
    if (feet_.empty()) return 0;
    const float eps = static_cast<float>(model::FootContactTerm::kEpsMm);
    const float c = static_cast<float>(feet_.weight / static_cast<double>(feet_.planted.size()));
    double total = 0;
    for (const model::PlantedFoot& pf : feet_.planted) {
      Eigen::Vector2f error = pf.base + pf.now * pose_[pf.frame + 1].col(pf.episode);
      if (pf.frame > 0) error -= pf.before * pose_[pf.frame].col(pf.episode);
      const float norm = std::sqrt(error.squaredNorm() + eps * eps);
      total += norm - eps;
      if (!dP) continue;
      const Eigen::Vector2f u = error * (c / norm);
      (*dP)[pf.frame + 1].col(pf.episode).noalias() += pf.now.transpose() * u;
      if (pf.frame > 0) (*dP)[pf.frame].col(pf.episode).noalias() -= pf.before.transpose() * u;
    }
    return total * c;
  }

  /// The velocity the encoder reads for generated frame t (pose_[t + 1] after pose_[t]).
  MatF feedback_velocity(const EigenNetwork& net, int t) const {
    MatF v = pose_[t + 1] - pose_[t];
    if (net.local()) net.rotate_horizontal(v, VecF(-pose_[t].row(net.th_).transpose()));
    return v;
  }

  /// d/d(angle) of R(angle) u, given the rotated result ru and the gradient g on it, per column.
  static VecF angle_gradient(const EigenNetwork& net, const MatF& ru, const MatF& g) {
    return (g.row(net.tf_).array() * -ru.row(net.ts_).array() + g.row(net.ts_).array() * ru.row(net.tf_).array())
        .matrix()
        .transpose();
  }

  void backward(const EigenNetwork& net, float scale, VecF& grad_b, GruGrad* grad_dec, MatF* grad_head_w,
                VecF* grad_head_b) {
    const int m = net.info_.config.window, D = net.D_, Z = net.info_.config.latent;
    const int W = frames_ / m;
    std::vector<MatF> dP(frames_ + 1, MatF::Zero(D, N_)), dV(frames_ + 1, MatF::Zero(D, N_));
    for (int f = 0; f < F_; ++f) {
      const MatF diff = pose_[f + 1] - target_[f];
      dP[f + 1] = (diff.array().sign().colwise() / net.std_.array()).matrix() * scale;
    }
    foot_loss(&dP);
    const VecF pose_scale = net.mask_.cwiseQuotient(net.std_);
    const VecF vel_scale = net.vstd_.cwiseInverse();
    grad_b = VecF::Zero(Z);
    MatF dh_next;  // d h_{j+1}
    MatF dx;
    for (int j = W - 1; j >= 0; --j) {
      MatF dh_enc;  // d h_j through the encoder's feedback of window j
      if (j + 1 < W) {
        MatF dh = dh_next;
        for (int k = m - 1; k >= 0; --k) {
          const int t = j * m + k;
          gru_backward(net.encoder_, enc_[t], dh, dx, nullptr);
          // xe = [(pose_{t+1} - mean) / std * mask ; R(-pose_t[heading]) (pose_{t+1} - pose_t) / vstd]
          dP[t + 1] += (dx.topRows(D).array().colwise() * pose_scale.array()).matrix();
          MatF dv = (dx.middleRows(D, D).array().colwise() * vel_scale.array()).matrix();
          if (net.local()) {
            const MatF rv = feedback_velocity(net, t);
            const VecF da = angle_gradient(net, rv, dv);  // d/d(-heading)
            dP[t].row(net.th_) -= da.transpose();
            net.rotate_horizontal(dv, VecF(pose_[t].row(net.th_).transpose()));  // R^T = R(+heading)
          }
          dP[t + 1] += dv;
          dP[t] -= dv;
        }
        dh_enc = std::move(dh);
      }
      MatF dhd = MatF::Zero(net.decoder_.hidden, N_);
      for (int k = m - 1; k >= 0; --k) {
        const int t = j * m + k;
        // pose_{t+1} = pose_t + R(pose_t[heading]) velocity_{t+1}
        const MatF& g = dP[t + 1];
        dP[t] += g;
        MatF dvel = g;
        if (net.local()) {
          const VecF da = angle_gradient(net, rotated_[t], g);
          dP[t].row(net.th_) += da.transpose();
          net.rotate_horizontal(dvel, VecF(-pose_[t].row(net.th_).transpose()));  // R^T
        }
        dV[t + 1] += dvel;
        // velocity_{t+1} = (W hd + c) * vstd
        const MatF du = (dV[t + 1].array().colwise() * net.vstd_.array()).matrix();
        const MatF& hd_out = t + 1 < static_cast<int>(dec_.size()) && k + 1 < m ? dec_[t + 1].h_in : hd_after(net, t);
        if (grad_head_w) {
          grad_head_w->noalias() += du * hd_out.transpose();
          *grad_head_b += du.rowwise().sum();
        }
        dhd.noalias() += net.head_w_.transpose() * du;
        gru_backward(net.decoder_, dec_[t], dhd, dx, grad_dec);
        dP[t] += (dx.topRows(D).array().colwise() * pose_scale.array()).matrix();
        dV[t] += (dx.middleRows(D, D).array().colwise() * vel_scale.array()).matrix();
        grad_b += dx.middleRows(2 * D, Z).rowwise().sum();
      }
      dh_next = j + 1 < W ? MatF(dhd + dh_enc) : dhd;
    }
  }

  /// The decoder's hidden state after step t (the last of its window: not kept as a next
  /// step's input), recomputed from the kept gates.
  MatF hd_after(const EigenNetwork&, int t) const {
    const GruStep& s = dec_[t];
    return ((1.0f - s.z.array()) * s.n.array() + s.z.array() * s.h_in.array()).matrix();
  }

  int H_ = 0, F_ = 0, N_ = 0, frames_ = 0;
  std::vector<MatF> target_;  // F frames of D x N
  MatF h0_, pose0_, velocity0_;
  // The last forward pass: poses and velocities 0..frames (0: the history's last), the
  // decoder's and the encoder's steps, the rotated velocity added at each step.
  std::vector<MatF> pose_, velocity_, rotated_;
  std::vector<GruStep> dec_, enc_;
  // A history memory: each episode's, and its query input from the history (forward() starts
  // every pass from it).
  std::vector<EigenNetwork::Memory> memory_;
  std::vector<VecF> tails_;
  model::FootContactTerm feet_;  // empty without AdaptOptions::foot_contact
};

void check(const EigenNetwork& net, const PoseSequence& demo, const model::AdaptOptions& o) {
  if (o.steps < 0 || o.latent_steps < 0 || o.history < 2 || o.target < 1 || o.stride < 1 || !(o.lr_latent >= 0) ||
      !(o.lr_weights >= 0) || !(o.pull >= 0) || !(o.max_seconds >= 0) || !(o.foot_contact >= 0))
    throw std::invalid_argument("adapt: options out of range (steps, latent_steps >= 0; history >= 2; target, stride >= 1)");
  if (o.scope != "latent" && o.scope != "decoder")
    throw std::invalid_argument("adapt: the node's scope must be latent or decoder, not '" + o.scope +
                                "' (the encoder the subjects' states share does not adapt)");
  const int min_frames = o.min_demo_frames(net.info_.config.window);
  if (demo.cols() != net.info_.pose_dim())
    throw std::invalid_argument("adapt: poses have " + std::to_string(demo.cols()) + " values, the model's skeleton needs " +
                                std::to_string(net.info_.pose_dim()));
  if (demo.rows() < min_frames)
    throw std::invalid_argument("adapt: needs at least " + std::to_string(min_frames) + " frames, got " +
                                std::to_string(demo.rows()));
  if (!demo.allFinite()) throw std::invalid_argument("adapt: poses are not finite");
}

}  // namespace

NetworkAdaptation adapt_network(const EigenNetwork& network, const PoseSequence& demo, const model::AdaptOptions& o) {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  check(network, demo, o);
  NetworkAdaptation out{network, VecF(), 0, 0, 0, 0, 0};
  EigenNetwork& net = out.network;
  Episodes episodes(net, demo, o);
  out.episodes = episodes.count();
  VecF b = net.encode_behavior(demo);
  const bool decoder = o.scope == "decoder";
  // The trained weights the pull keeps the adapted ones near.
  const Gru dec0 = net.decoder_;
  const MatF head_w0 = net.head_w_;
  const VecF head_b0 = net.head_b_;
  Adam adam_b, adam_wih, adam_whh, adam_bih, adam_bhh, adam_hw, adam_hb;
  GruGrad gd;
  MatF g_hw;
  VecF g_b, g_hb;
  const float pull2 = static_cast<float>(2 * o.pull);
  for (int step = 0; step < o.steps; ++step) {
    if (o.max_seconds > 0 && std::chrono::duration<double>(Clock::now() - start).count() > o.max_seconds) break;
    const bool tune_weights = decoder && step >= o.latent_steps;
    if (tune_weights) {
      gd.zero(net.decoder_);
      g_hw = MatF::Zero(net.head_w_.rows(), net.head_w_.cols());
      g_hb = VecF::Zero(net.head_b_.size());
    }
    const double loss = episodes.loss(net, b, &g_b, tune_weights ? &gd : nullptr, tune_weights ? &g_hw : nullptr,
                                      tune_weights ? &g_hb : nullptr);
    if (step == 0) out.loss_before = loss;
    MatF bm = b;
    adam_b.step(bm, g_b, static_cast<float>(o.lr_latent));
    b = bm.col(0);
    if (tune_weights) {
      const float lr = static_cast<float>(o.lr_weights);
      Gru& d = net.decoder_;
      adam_wih.step(d.w_ih, gd.w_ih + pull2 * (d.w_ih - dec0.w_ih), lr);
      adam_whh.step(d.w_hh, gd.w_hh + pull2 * (d.w_hh - dec0.w_hh), lr);
      MatF bih = d.b_ih, bhh = d.b_hh, hb = net.head_b_;
      adam_bih.step(bih, gd.b_ih + pull2 * (d.b_ih - dec0.b_ih), lr);
      adam_bhh.step(bhh, gd.b_hh + pull2 * (d.b_hh - dec0.b_hh), lr);
      adam_hw.step(net.head_w_, g_hw + pull2 * (net.head_w_ - head_w0), lr);
      adam_hb.step(hb, g_hb + pull2 * (net.head_b_ - head_b0), lr);
      d.b_ih = bih.col(0);
      d.b_hh = bhh.col(0);
      net.head_b_ = hb.col(0);
      net.split_decoder_input();
    }
    ++out.steps;
  }
  out.loss_after = episodes.loss(net, b, nullptr, nullptr, nullptr, nullptr);
  if (out.steps == 0) out.loss_before = out.loss_after;
  out.b = b;
  out.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return out;
}

}  // namespace stylecast::runtime
