#pragma once
// The options of test-time adaptation to a style demonstration, shared by both
// implementations of it (MotionModel::adapt in libtorch, the node's Eigen path) and the tools.
#include <algorithm>
#include <string>

namespace stylecast::model {

/// Test-time adaptation to one demonstration (docs/MODEL.md, "Adaptation to the
/// demonstration"): the demonstration is cut into episodes (`history` frames as the policy's
/// history, the next `target` frames as the behaviour-cloning target, one every `stride`
/// frames) and a few gradient steps fit the model to them: first b alone, from q_phi's mean,
/// then b and the weights in `scope` with an L2 pull back to the trained ones. The trained
/// model is never changed: adaptation returns an adapted copy.
struct AdaptOptions {
  int steps = 60;             ///< gradient steps in all (0: no adaptation, b = q_phi's mean); 60: chosen on the validation model (README)
  int latent_steps = 10;      ///< of which the first adapt b alone
  double lr_latent = 0.05;    ///< Adam's step on b
  double lr_weights = 2e-3;   ///< Adam's step on the weights
  double pull = 1e-2;         ///< weight of || w - w_trained ||^2 (sum over the adapted weights)
  /// Weight of the foot-contact term (foot_contact.hpp): how far, in mm a frame, the generated
  /// feet step from the demonstration's where its feet are down (mean). 0: none. 0.003: chosen
  /// on the validation model (README, session 15), from 0, 0.003, 0.01 and 0.03.
  double foot_contact = 0.003;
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

}  // namespace stylecast::model
