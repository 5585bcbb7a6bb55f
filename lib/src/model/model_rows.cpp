// World poses <-> the rows the networks read, and a skeleton's identity for a model
// (model_info.hpp). Shared by the trainer, the libtorch path and the node's Eigen path.
#include "stylecast/model/model_info.hpp"

namespace stylecast::model {

std::uint64_t skeleton_signature(const kinematics::Skeleton& skeleton) {
  kinematics::Skeleton s = skeleton;
  if (s.translation_joint >= 0 && s.translation_joint < s.joint_count())
    s.offsets[s.translation_joint] = Eigen::Vector3d::Zero();
  return s.stable_id();
}

PoseSequence model_rows(const ModelInfo& info, const PoseSequence& poses, Eigen::Index reference,
                        kinematics::CanonicalFrame* frame, const std::vector<Eigen::Quaterniond>* reference_quaternions) {
  PoseSequence rows = info.config.canonicalise ? kinematics::to_local(info.skeleton, poses, reference, frame) : poses;
  if (reference_quaternions) kinematics::relative_to_references(rows, *reference_quaternions, false);
  else if (!info.normalisation.rotation_references.empty())
    kinematics::relative_to_references(rows, info.normalisation.rotation_references, false);
  return rows;
}

PoseSequence world_rows(const ModelInfo& info, PoseSequence rows, const kinematics::CanonicalFrame& frame,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions) {
  if (reference_quaternions) kinematics::relative_to_references(rows, *reference_quaternions, true);
  else if (!info.normalisation.rotation_references.empty())
    kinematics::relative_to_references(rows, info.normalisation.rotation_references, true);
  return info.config.canonicalise ? kinematics::from_local(info.skeleton, rows, frame) : rows;
}

}  // namespace stylecast::model
