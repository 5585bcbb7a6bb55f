#pragma once
// Adaptation's foot-contact term (AdaptOptions::foot_contact; docs/MODEL.md, "Adaptation to the
// demonstration"): where a foot of the demonstration is down, the generated foot moves over the
// ground as the demonstration's does (where it is planted: not at all).
//
// Why: fitting the decoder to a demonstration's joint angles alone lets the root and the stance
// leg drift apart, and adapted generation skated more than generation without a demonstration
// (23.8 against 18.3 mm a frame on the held-out styles). Forward kinematics is not
// differentiable in the node's Eigen path, so the term is linearised once per adaptation
// around the demonstration's own frames (the episodes' targets): the foot's horizontal position
// of a generated frame g is taken as p(y) + J (g - y), with y the target frame and J the
// Jacobian of p at y by central differences, so the generated foot's step differs from the
// demonstration's by J (g - y) - J' (g' - y') (' : the frame before). Both adaptation paths
// (libtorch and Eigen) read the same terms, so they minimise the same loss.
//
// Not the slide itself: a foot near the ground may still be swinging (the contact rule below
// also takes the toes of a low swing, 0.1 m a frame in a normal walk), and pulling those to zero
// would fight the behaviour-cloning loss that asks for the demonstration's motion.
#include <vector>

#include <Eigen/Core>

#include "stylecast/model/model_info.hpp"

namespace stylecast::model {

/// One foot down at one target frame of one episode: the foot is down in the target frame and
/// in the frame before (the history's last frame for the first). How far its horizontal step in
/// the generation is from the demonstration's, in millimetres:
///   error = base + now * g(episode, frame) - before * g(episode, frame - 1)
/// (g: the generated frame's modelled dims; base = -now y + before y'; `before` is zero at frame
/// 0, whose previous frame is the history's, not generated).
struct PlantedFoot {
  int episode = 0, frame = 0;
  Eigen::Vector2f base;
  Eigen::Matrix<float, 2, Eigen::Dynamic> now, before;  // 2 x D, mm per modelled unit
};

struct FootContactTerm {
  std::vector<PlantedFoot> planted;
  /// The term: weight x mean over `planted` of sqrt(|error|^2 + eps^2) - eps (mm).
  double weight = 0;
  static constexpr double kEpsMm = 1.0;
  bool empty() const { return planted.empty() || weight <= 0; }
};

/// The joints that count as feet: those named "foot" or "toe" (any case). The foot-skate measure
/// of `eval style` reads the same.
std::vector<int> foot_joints(const kinematics::Skeleton& skeleton);

/// The planted feet of the episodes (each `rows`: history + target model rows, pose_dim + 1
/// wide as model_rows gives them; the target's first frame at row `history`, `frames` of them).
/// Feet: the joints named "foot" or "toe"; a foot is down where its height is within 3 cm of its
/// 5th percentile over `demo` (world poses). No foot joint, or weight 0: an empty term.
FootContactTerm foot_contact_term(const ModelInfo& info, const PoseSequence& demo,
                                  const std::vector<PoseSequence>& rows, int history, int frames, double weight);

}  // namespace stylecast::model
