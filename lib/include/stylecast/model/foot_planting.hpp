#pragma once
// Foot planting (issue 14; docs/MODEL.md, "Planted feet"): where a predicted foot is down and
// barely moving, its leg is turned (two-bone inverse kinematics at hip and knee) so that the
// foot does not move over the ground. A post-process of every rollout, the same in the
// libtorch and the node's Eigen path.
//
// Why: the policy predicts the root's velocity and the legs' rotations separately, and nothing
// ties the two, so a stance foot slides wherever they disagree (adapted generation of the
// held-out styles: 21.8 mm a frame of foot travel near the ground, real motion 14.6). Session
// 16 held the foot by moving the whole body instead; that changed every joint's path and cost
// prediction accuracy, so it could only hold feet stepping under 10 mm a frame. Turning the leg
// leaves the body's path and every joint above the hips as predicted (validation model:
// MPJPE unchanged; foot travel near the ground 15.6 -> 12.9 mm a frame).
//
// A foot joint ("foot", "toe") counts as down between two frames when it is within 3 cm of its
// lowest height in the rollout in both and its horizontal step is shorter than the model's
// ModelConfig::foot_planting_mm (a swinging foot moves 0.1 m a frame and more), both softly
// (over the top centimetre and the top third of the limit). Per leg, of its joints down, the
// one that steps least is the pivot and is held (a soft minimum); the ankle's horizontal
// correction that holds it fades by kCorrectionFade a frame once the leg is off the ground and
// is at most 15 cm. The foot keeps its predicted world orientation. The rollout's first frame is
// kept as predicted.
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
  /// Whether planting applies: the model has legs (a foot joint under a knee under a hip), models the
  /// translation's horizontal motion (one that holds it, drop_global, is left as it is) and
  /// its foot_planting_mm is above 0.
  bool active() const { return active_; }
  /// Plants the feet of `rollout` (world poses, consecutive predicted frames) in place.
  void plant(kinematics::PoseSequence& rollout);

 private:
  struct Leg {
    int hip = -1, knee = -1, ankle = -1;
    std::vector<int> feet;                                 // indices into feet_: the ankle and below
    Eigen::Vector3d correction = Eigen::Vector3d::Zero();  // the ankle's horizontal shift now
  };
  static constexpr double kCorrectionFade = 0.7;  // per frame off the ground
  /// Two-bone IK: turns the knee, then the hip, so that the ankle of `pose` reaches `target`
  /// (world), the foot keeping its world orientation; reads the frame's forward kinematics
  /// from rotation_ / position_.
  void reach(const Leg& leg, const Eigen::Vector3d& target, Eigen::Ref<Eigen::RowVectorXd> pose) const;
  void foot_positions(const Eigen::Ref<const Eigen::RowVectorXd>& pose, Eigen::Ref<Eigen::RowVectorXd> out);

  kinematics::Skeleton skeleton_;
  bool active_ = false;
  double max_step_ = 0, down_margin_ = 0;  // skeleton units
  double height_ramp_ = 0, step_ramp_ = 0;  // skeleton units: how gradually a joint is down, slow
  std::vector<int> feet_, chain_;          // chain_: the feet and their ancestors, parents first
  std::vector<int> slot_;                  // per joint: its index in chain_ (-1: not in it)
  std::vector<Eigen::Matrix3d> rotation_;  // per chain joint: world rotation
  Eigen::Matrix<double, Eigen::Dynamic, 3> position_;  // per chain joint: world position
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> feet_at_;              // per frame: the feet's world positions (x y z per foot)
  std::vector<Leg> legs_;
  double max_correction_ = 0;              // skeleton units
  Eigen::RowVectorXd frame_feet_;          // one frame's feet, the second pass's scratch
  Eigen::VectorXd down_;                   // per foot: the height below which it is down
};

}  // namespace stylecast::model
