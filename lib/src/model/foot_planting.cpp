// Foot planting: the root follows a planted foot (foot_planting.hpp).
#include "stylecast/model/foot_planting.hpp"

#include <algorithm>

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
  active_ = moves && !feet_.empty() && info.config.foot_planting_mm > 0;
  if (!active_) return;
  const double mm = kinematics::millimetres_per_unit(s.length_unit);
  max_step_ = info.config.foot_planting_mm / mm;
  down_margin_ = 30.0 / mm;
  std::vector<bool> needed(s.joint_count(), false);
  for (int f : feet_)
    for (int j = f; j >= 0; j = s.parents[j]) needed[j] = true;
  slot_.assign(s.joint_count(), -1);
  for (int j = 0; j < s.joint_count(); ++j)
    if (needed[j]) slot_[j] = static_cast<int>(chain_.size()), chain_.push_back(j);
  rotation_.resize(chain_.size());
  position_.resize(static_cast<Eigen::Index>(chain_.size()), 3);
  down_.resize(static_cast<Eigen::Index>(feet_.size()));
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

void FootPlanter::plant(kinematics::PoseSequence& rollout) {
  if (!active_ || rollout.rows() < 2) return;
  const int up = skeleton_.up_axis, t = kinematics::translation_index();
  const Eigen::Index F = rollout.rows(), K = static_cast<Eigen::Index>(feet_.size());
  // The feet as predicted: shifting the root shifts every joint by the same vector, so one
  // pass of forward kinematics serves every correction below.
  feet_at_.resize(F, 3 * K);
  for (Eigen::Index f = 0; f < F; ++f) foot_positions(rollout.row(f), feet_at_.row(f));
  auto height = [&](Eigen::Index f, Eigen::Index k) { return feet_at_(f, 3 * k + up); };
  for (Eigen::Index k = 0; k < K; ++k) {  // down: within 3 cm of the foot's lowest in the rollout
    down_[k] = height(0, k);
    for (Eigen::Index f = 1; f < F; ++f) down_[k] = std::min(down_[k], height(f, k));
    down_[k] += down_margin_;
  }

  // offset: how far the body has been moved so far (horizontal, skeleton units).
  Eigen::RowVector3d offset = Eigen::RowVector3d::Zero();
  for (Eigen::Index f = 1; f < F; ++f) {
    // The pivot: of the joints down and slow, the one that moves least (a heel lifting off
    // rolls over a toe that stays put; holding the heel as well would hold the body back).
    Eigen::RowVector3d slide = Eigen::RowVector3d::Zero();
    double least = max_step_;
    for (Eigen::Index k = 0; k < K; ++k) {
      if (height(f, k) >= down_[k] || height(f - 1, k) >= down_[k]) continue;
      Eigen::RowVector3d step = feet_at_.row(f).segment<3>(3 * k) - feet_at_.row(f - 1).segment<3>(3 * k);
      step[up] = 0;
      if (const double n = step.norm(); n < least) least = n, slide = step;
    }
    offset -= slide;
    rollout.row(f).segment<3>(t) += offset;
  }
}

}  // namespace stylecast::model
