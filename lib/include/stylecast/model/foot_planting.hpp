#pragma once
// Foot planting (issue 14; docs/MODEL.md, "Planted feet"): where a predicted foot is down and
// barely moving, the whole body is shifted so that the foot does not move over the ground at
// all. A post-process of every rollout, the same in the libtorch and the node's Eigen path.
//
// Why: the policy predicts the root's velocity and the legs' rotations separately, and nothing
// ties the two, so a stance foot slides wherever they disagree (adapted generation of the
// held-out styles: 21.8 mm a frame of foot travel near the ground, real motion 14.2). Holding
// the foot by moving the root leaves every joint angle, and so the body's motion relative to
// its root, as predicted; only the path over the ground changes (by a few per cent).
//
// A foot joint ("foot", "toe") counts as down between two frames when it is within 3 cm of its
// lowest height in the rollout in both and its horizontal step is shorter than the model's
// ModelConfig::foot_planting_mm (a swinging foot moves 0.1 m a frame and more). Of the joints
// down, the one that steps least is the pivot and is held in place; the step of the rollout's
// first frame from the observed history is kept as predicted.
#include <vector>

#include <Eigen/Core>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/model_info.hpp"

namespace stylecast::model {

/// Plants the feet of rollouts of one model. Keeps its buffers: after the first rollout of a
/// length, planting another of that length allocates nothing (the node's steady state), which
/// is why it runs its own forward kinematics over the legs' chains rather than
/// kinematics::forward_kinematics (a matrix and two vectors per call).
class FootPlanter {
 public:
  explicit FootPlanter(const ModelInfo& info);
  /// Whether planting applies: the model has foot joints ("foot", "toe"), models the
  /// translation's horizontal motion (one that holds it, drop_global, is left as it is) and
  /// its foot_planting_mm is above 0.
  bool active() const { return active_; }
  /// Plants the feet of `rollout` (world poses, consecutive predicted frames) in place.
  void plant(kinematics::PoseSequence& rollout);

 private:
  void foot_positions(const Eigen::Ref<const Eigen::RowVectorXd>& pose, Eigen::Ref<Eigen::RowVectorXd> out);

  kinematics::Skeleton skeleton_;
  bool active_ = false;
  double max_step_ = 0, down_margin_ = 0;  // skeleton units
  std::vector<int> feet_, chain_;          // chain_: the feet and their ancestors, parents first
  std::vector<int> slot_;                  // per joint: its index in chain_ (-1: not in it)
  std::vector<Eigen::Matrix3d> rotation_;  // per chain joint: world rotation
  Eigen::Matrix<double, Eigen::Dynamic, 3> position_;  // per chain joint: world position
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> feet_at_;              // per frame: the feet's world positions (x y z per foot)
  Eigen::VectorXd down_;                   // per foot: the height below which it is down
};

}  // namespace stylecast::model
