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

namespace {
void rotations_relative(const ModelInfo& info, PoseSequence& rows,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions, bool inverse) {
  if (reference_quaternions) kinematics::relative_to_references(rows, *reference_quaternions, inverse);
  else if (!info.normalisation.rotation_references.empty())
    kinematics::relative_to_references(rows, info.normalisation.rotation_references, inverse);
}
}  // namespace

void model_rows(const ModelInfo& info, const PoseSequence& poses, Eigen::Index reference,
                kinematics::CanonicalFrame* frame, const std::vector<Eigen::Quaterniond>* reference_quaternions,
                PoseSequence& out) {
  if (info.config.canonicalise) kinematics::to_local(info.skeleton, poses, reference, frame, out);
  else if (&out != &poses) out = poses;
  rotations_relative(info, out, reference_quaternions, false);
}

PoseSequence model_rows(const ModelInfo& info, const PoseSequence& poses, Eigen::Index reference,
                        kinematics::CanonicalFrame* frame, const std::vector<Eigen::Quaterniond>* reference_quaternions) {
  PoseSequence rows;
  model_rows(info, poses, reference, frame, reference_quaternions, rows);
  return rows;
}

void world_rows_in_place(const ModelInfo& info, PoseSequence& rows, const kinematics::CanonicalFrame& frame,
                         const std::vector<Eigen::Quaterniond>* reference_quaternions, PoseSequence& out) {
  rotations_relative(info, rows, reference_quaternions, true);
  if (info.config.canonicalise) kinematics::from_local(info.skeleton, rows, frame, out);
  else out = rows;
}

PoseSequence world_rows(const ModelInfo& info, PoseSequence rows, const kinematics::CanonicalFrame& frame,
                        const std::vector<Eigen::Quaterniond>* reference_quaternions) {
  PoseSequence out;
  world_rows_in_place(info, rows, frame, reference_quaternions, out);
  return out;
}

}  // namespace stylecast::model
