// Foot planting: a planted foot is held by turning its leg (foot_planting.hpp).
#include "stylecast/model/foot_planting.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "stylecast/kinematics/rotation.hpp"
#include "stylecast/model/foot_contact.hpp"

namespace stylecast::model {

FootPlanter::FootPlanter(const ModelInfo& info) : skeleton_(info.skeleton), feet_(foot_joints(info.skeleton)) {
  const auto& s = skeleton_;
  const int up = s.up_axis, t = kinematics::translation_index();
  const auto& dims = info.normalisation.dims;
  bool moves = true;
  for (int a = 0; a < 3; ++a)
    if (a != up && !std::binary_search(dims.begin(), dims.end(), t + a)) moves = false;

  // Legs: a foot joint whose parent is not one (the ankle), that parent (the knee) and its
  // parent (the hip, which must itself hang from a joint); the leg's foot joints are the
  // ankle and those below it.
  for (std::size_t k = 0; k < feet_.size(); ++k) {
    const int ankle = feet_[k], knee = s.parents[ankle];
    if (knee < 0 || std::find(feet_.begin(), feet_.end(), knee) != feet_.end()) continue;
    const int hip = s.parents[knee];
    if (hip < 0 || s.parents[hip] < 0) continue;
    Leg leg;
    leg.hip = hip, leg.knee = knee, leg.ankle = ankle;
    for (std::size_t m = 0; m < feet_.size(); ++m)
      for (int j = feet_[m]; j >= 0; j = s.parents[j])
        if (j == ankle) {
          leg.feet.push_back(static_cast<int>(m));
          break;
        }
    legs_.push_back(std::move(leg));
  }
  active_ = moves && !legs_.empty() && info.config.foot_planting_mm > 0;
  if (!active_) return;
  const double mm = kinematics::millimetres_per_unit(s.length_unit);
  max_step_ = info.config.foot_planting_mm / mm;
  down_margin_ = 30.0 / mm;
  height_ramp_ = 10.0 / mm;
  step_ramp_ = max_step_ / 3;
  max_correction_ = 150.0 / mm;
  std::vector<bool> needed(s.joint_count(), false);
  for (int f : feet_)
    for (int j = f; j >= 0; j = s.parents[j]) needed[j] = true;
  slot_.assign(s.joint_count(), -1);
  for (int j = 0; j < s.joint_count(); ++j)
    if (needed[j]) slot_[j] = static_cast<int>(chain_.size()), chain_.push_back(j);
  rotation_.resize(chain_.size());
  position_.resize(static_cast<Eigen::Index>(chain_.size()), 3);
  down_.resize(static_cast<Eigen::Index>(feet_.size()));
  frame_feet_.resize(static_cast<Eigen::Index>(3 * feet_.size()));
}

void FootPlanter::foot_positions(const Eigen::Ref<const Eigen::RowVectorXd>& pose, Eigen::Ref<Eigen::RowVectorXd> out) {
  const auto& s = skeleton_;
  for (std::size_t c = 0; c < chain_.size(); ++c) {
    const int j = chain_[c], parent = s.parents[j];
    const Eigen::Matrix3d local = kinematics::expmap_to_matrix(pose.segment<3>(kinematics::rotation_index(j)).transpose());
    const Eigen::Vector3d offset =
        j == s.translation_joint ? Eigen::Vector3d(pose.segment<3>(kinematics::translation_index()).transpose()) : s.offsets[j];
    if (parent < 0) {
      rotation_[c] = local;
      position_.row(c) = offset.transpose();
    } else {
      const int p = slot_[parent];
      rotation_[c] = rotation_[p] * local;
      position_.row(c) = position_.row(p) + (rotation_[p] * offset).transpose();
    }
  }
  for (std::size_t k = 0; k < feet_.size(); ++k) out.segment<3>(3 * k) = position_.row(slot_[feet_[k]]);
}

void FootPlanter::reach(const Leg& leg, const Eigen::Vector3d& target, Eigen::Ref<Eigen::RowVectorXd> pose) const {
  const int h = slot_[leg.hip], k = slot_[leg.knee], a = slot_[leg.ankle], p = slot_[skeleton_.parents[leg.hip]];
  const Eigen::Vector3d H = position_.row(h).transpose(), K = position_.row(k).transpose(), A = position_.row(a).transpose();
  const Eigen::Vector3d thigh = K - H, shin = A - K;
  const double l1 = thigh.norm(), l2 = shin.norm();
  Eigen::Vector3d axis = thigh.cross(shin);
  const double bend_sine = axis.norm();  // |thigh| |shin| sin(the knee's bend)
  // A straight (or zero-length) leg has no bend axis to turn about: it keeps the predicted pose.
  if (l1 <= 0 || l2 <= 0 || bend_sine < 1e-6 * l1 * l2) return;
  axis /= bend_sine;
  // The knee angle that puts the ankle at the target's distance from the hip (law of
  // cosines; out of reach, as near as the leg gets), by turning the shin about the bend axis...
  const double d = std::clamp((target - H).norm(), std::abs(l1 - l2) * 1.0001 + 1e-9, (l1 + l2) * 0.9999);
  // atan2, not acos of a cosine: a nearly straight knee (cosine near -1) would magnify the
  // rounding of its input (the two paths' float differences) a hundredfold.
  const double inner = std::atan2(bend_sine, -thigh.dot(shin));
  const double c = l1 * l1 + l2 * l2 - d * d, s2 = 4 * l1 * l1 * l2 * l2 - c * c;
  const double wanted = std::atan2(std::sqrt(std::max(0.0, s2)), c);
  const Eigen::Matrix3d bend = Eigen::AngleAxisd(inner - wanted, axis).toRotationMatrix();
  const Eigen::Vector3d ankle = K + bend * shin;
  // ...then the whole leg about the hip, by the least rotation that points it at the target.
  const Eigen::Matrix3d swing = Eigen::Quaterniond::FromTwoVectors(ankle - H, target - H).toRotationMatrix();
  const Eigen::Matrix3d hip_world = swing * rotation_[h], knee_world = swing * bend * rotation_[k];
  // The foot keeps its world orientation, so the toes move with the ankle.
  using kinematics::matrix_to_expmap, kinematics::rotation_index;
  pose.segment<3>(rotation_index(leg.hip)) = matrix_to_expmap(rotation_[p].transpose() * hip_world).transpose();
  pose.segment<3>(rotation_index(leg.knee)) = matrix_to_expmap(hip_world.transpose() * knee_world).transpose();
  pose.segment<3>(rotation_index(leg.ankle)) = matrix_to_expmap(knee_world.transpose() * rotation_[a]).transpose();
}

void FootPlanter::plant(kinematics::PoseSequence& rollout) {
  if (!active_ || rollout.rows() < 2) return;
  const int up = skeleton_.up_axis;
  const Eigen::Index F = rollout.rows(), K = static_cast<Eigen::Index>(feet_.size());
  // The feet as predicted (the contact rule reads the whole rollout's lowest heights).
  feet_at_.resize(F, 3 * K);
  for (Eigen::Index f = 0; f < F; ++f) foot_positions(rollout.row(f), feet_at_.row(f));
  auto height = [&](Eigen::Index f, Eigen::Index k) { return feet_at_(f, 3 * k + up); };
  for (Eigen::Index k = 0; k < K; ++k) {  // down: within 3 cm of the foot's lowest in the rollout
    down_[k] = height(0, k);
    for (Eigen::Index f = 1; f < F; ++f) down_[k] = std::min(down_[k], height(f, k));
    down_[k] += down_margin_;
  }

  for (auto& leg : legs_) leg.correction.setZero();
  for (Eigen::Index f = 1; f < F; ++f) {
    bool frame_kinematics = false;  // forward kinematics of frame f, once, for every leg
    for (auto& leg : legs_) {
      // How firmly each foot joint of the leg is down and slow (0..1, ramps of 1 cm in height
      // and a third of the step limit), and the pivot among them: the slowest, softly (a heel
      // lifting off rolls over a toe that stays put). The correction takes the pivot's step
      // back, so the pivot stays where it was a frame before; off the ground it fades, and
      // the swinging foot (0.1 m a frame) takes it up unseen. Every weight is continuous in
      // the prediction, so the node's Eigen path and libtorch, which differ by float rounding,
      // plant alike, and consecutive windows do not jump where a hard threshold would flip.
      double hold = 0, pivot_weight = 0;
      Eigen::Vector3d slide = Eigen::Vector3d::Zero();
      for (int k : leg.feet) {
        Eigen::Vector3d step = (feet_at_.row(f).segment<3>(3 * k) - feet_at_.row(f - 1).segment<3>(3 * k)).transpose();
        step[up] = 0;
        const double n = step.norm();
        const double low = std::clamp((down_[k] - std::max(height(f, k), height(f - 1, k))) / height_ramp_, 0.0, 1.0);
        const double slow = std::clamp((max_step_ - n) / step_ramp_, 0.0, 1.0);
        const double w = low * slow;
        if (w <= 0) continue;
        hold = std::max(hold, w);
        const double p = w * std::exp(-n / step_ramp_);
        pivot_weight += p;
        slide += p * step;
      }
      if (pivot_weight > 0) slide *= hold / pivot_weight;
      leg.correction = (leg.correction - slide) * (hold + (1 - hold) * kCorrectionFade);
      if (const double n = leg.correction.norm(); n > max_correction_) leg.correction *= max_correction_ / n;
      if (leg.correction.squaredNorm() < 1e-18) continue;
      if (!frame_kinematics) foot_positions(rollout.row(f), frame_feet_), frame_kinematics = true;
      reach(leg, position_.row(slot_[leg.ankle]).transpose() + leg.correction, rollout.row(f));
    }
  }
}

}  // namespace stylecast::model
