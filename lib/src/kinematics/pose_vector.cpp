#include "stylecast/kinematics/pose_vector.hpp"

#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>
#include <string>

namespace stylecast::kinematics {
namespace {

void check_pose_size(const Skeleton& skeleton, Eigen::Index size) {
  if (size != pose_dim(skeleton.joint_count()))
    throw std::invalid_argument("pose has " + std::to_string(size) + " values, skeleton needs " +
                                std::to_string(pose_dim(skeleton.joint_count())));
}

Eigen::Matrix3d rotation_about_up(const Skeleton& skeleton, double angle_rad) {
  return Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::Unit(skeleton.up_axis)).toRotationMatrix();
}

}  // namespace

JointPositions forward_kinematics(const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& translations_local,
                                  const std::vector<Eigen::Matrix3d>& rotations_local) {
  const int n = skeleton.joint_count();
  if (static_cast<int>(translations_local.size()) != n || static_cast<int>(rotations_local.size()) != n)
    throw std::invalid_argument("forward_kinematics: expected one translation and rotation per joint");
  JointPositions p_W(n, 3);
  std::vector<Eigen::Matrix3d> R_W(n);
  for (int j = 0; j < n; ++j) {
    const int parent = skeleton.parents[j];
    if (parent < 0) {
      R_W[j] = rotations_local[j];
      p_W.row(j) = translations_local[j].transpose();
    } else {
      R_W[j] = R_W[parent] * rotations_local[j];
      p_W.row(j) = p_W.row(parent) + (R_W[parent] * translations_local[j]).transpose();
    }
  }
  return p_W;
}

JointPositions forward_kinematics(const Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& pose) {
  check_pose_size(skeleton, pose.size());
  const int n = skeleton.joint_count();
  std::vector<Eigen::Vector3d> translations(skeleton.offsets.begin(), skeleton.offsets.end());
  translations[skeleton.translation_joint] = pose.segment<3>(translation_index());
  std::vector<Eigen::Matrix3d> rotations(n);
  for (int j = 0; j < n; ++j) rotations[j] = expmap_to_matrix(pose.segment<3>(rotation_index(j)));
  return forward_kinematics(skeleton, translations, rotations);
}

double heading_rad(const Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& pose) {
  check_pose_size(skeleton, pose.size());
  // World orientation of the translation joint (its ancestors are static, see header).
  Eigen::Matrix3d R_W = Eigen::Matrix3d::Identity();
  for (int j = skeleton.translation_joint; j >= 0; j = skeleton.parents[j])
    R_W = expmap_to_matrix(pose.segment<3>(rotation_index(j))) * R_W;
  // A rotation about `up` by theta maps `forward` to cos(theta) forward + sin(theta) side.
  const int up = skeleton.up_axis, forward = (up + 1) % 3, side = (up + 2) % 3;
  Eigen::Vector3d v = R_W.col(forward);
  if (std::hypot(v[forward], v[side]) < 1e-6) {
    // The forward axis points straight up or down (lying body): use the side axis instead.
    v = R_W.col(side);
    return std::atan2(v[side], v[forward]) - M_PI / 2.0;
  }
  return std::atan2(v[side], v[forward]);
}

CanonicalFrame canonical_frame(const Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& reference_pose) {
  CanonicalFrame frame;
  frame.origin = reference_pose.segment<3>(translation_index());
  frame.origin[skeleton.up_axis] = 0.0;
  frame.heading_rad = heading_rad(skeleton, reference_pose);
  return frame;
}

namespace {
/// One row (pose_dim wide) in place: the translation and the translation joint's rotation
/// into `frame` (or back with `inverse`). R: the rotation about up by the frame's heading.
void apply_frame_row(const Skeleton& skeleton, Eigen::Ref<Eigen::RowVectorXd> row, const CanonicalFrame& frame,
                     const Eigen::Matrix3d& R, bool inverse) {
  const int r = rotation_index(skeleton.translation_joint);
  const Eigen::Vector3d t = row.segment<3>(translation_index()).transpose();
  const Eigen::Vector3d t_out = inverse ? Eigen::Vector3d(R * t + frame.origin) : Eigen::Vector3d(R * (t - frame.origin));
  row.segment<3>(translation_index()) = t_out.transpose();
  const Eigen::Matrix3d rot = R * expmap_to_matrix(row.segment<3>(r).transpose());
  row.segment<3>(r) = matrix_to_expmap(rot).transpose();
}

void apply_frame(const Skeleton& skeleton, const PoseSequence& poses, const CanonicalFrame& frame, bool inverse,
                 PoseSequence& out) {
  if (poses.cols() != pose_dim(skeleton.joint_count()))
    throw std::invalid_argument("canonicalise: pose width does not match the skeleton");
  const Eigen::Matrix3d R = rotation_about_up(skeleton, inverse ? frame.heading_rad : -frame.heading_rad);
  if (&out != &poses) out = poses;  // the same size: no allocation
  for (Eigen::Index f = 0; f < out.rows(); ++f) apply_frame_row(skeleton, out.row(f), frame, R, inverse);
}
}  // namespace

PoseSequence canonicalise(const Skeleton& skeleton, const PoseSequence& poses, const CanonicalFrame& frame) {
  PoseSequence out;
  apply_frame(skeleton, poses, frame, false, out);
  return out;
}

PoseSequence decanonicalise(const Skeleton& skeleton, const PoseSequence& poses, const CanonicalFrame& frame) {
  PoseSequence out;
  apply_frame(skeleton, poses, frame, true, out);
  return out;
}

TrajectoryDims trajectory_dims(const Skeleton& skeleton) {
  TrajectoryDims d;
  d.forward = translation_index() + (skeleton.up_axis + 1) % 3;
  d.side = translation_index() + (skeleton.up_axis + 2) % 3;
  d.heading = pose_dim(skeleton.joint_count());
  return d;
}

namespace {
double wrap_angle(double a) { return std::remainder(a, 2.0 * M_PI); }
}  // namespace

void to_local(const Skeleton& skeleton, const PoseSequence& poses, Eigen::Index reference, CanonicalFrame* frame_out,
              PoseSequence& out) {
  if (reference < 0 || reference >= poses.rows())
    throw std::invalid_argument("to_local: reference row " + std::to_string(reference) + " outside " +
                                std::to_string(poses.rows()) + " frames");
  const int P = pose_dim(skeleton.joint_count()), r = rotation_index(skeleton.translation_joint);
  if (poses.cols() != P) throw std::invalid_argument("canonicalise: pose width does not match the skeleton");
  if (&out == &poses) throw std::invalid_argument("to_local: the output cannot be the input");
  const CanonicalFrame frame = canonical_frame(skeleton, poses.row(reference));
  if (frame_out) *frame_out = frame;
  const Eigen::Matrix3d R = rotation_about_up(skeleton, -frame.heading_rad);
  out.resize(poses.rows(), P + 1);  // no allocation when it has this size already
  for (Eigen::Index f = 0; f < poses.rows(); ++f) {
    out.row(f).head(P) = poses.row(f);
    apply_frame_row(skeleton, out.row(f).head(P), frame, R, false);
    out(f, P) = heading_rad(skeleton, out.row(f).head(P).transpose());  // raw, unwrapped below
  }
  // Unwrap outwards from the reference row, whose heading is 0 by construction.
  const double raw_reference = out(reference, P);
  out(reference, P) = wrap_angle(raw_reference);
  double previous = raw_reference;
  for (Eigen::Index f = reference + 1; f < out.rows(); ++f) {
    const double raw = out(f, P);
    out(f, P) = out(f - 1, P) + wrap_angle(raw - previous);
    previous = raw;
  }
  previous = raw_reference;
  for (Eigen::Index f = reference - 1; f >= 0; --f) {
    const double raw = out(f, P);
    out(f, P) = out(f + 1, P) + wrap_angle(raw - previous);
    previous = raw;
  }
  for (Eigen::Index f = 0; f < out.rows(); ++f) {
    const Eigen::Matrix3d Rh =
        rotation_about_up(skeleton, -out(f, P)) * expmap_to_matrix(out.row(f).segment<3>(r).transpose());
    out.row(f).segment<3>(r) = matrix_to_expmap(Rh).transpose();
  }
}

PoseSequence to_local(const Skeleton& skeleton, const PoseSequence& poses, Eigen::Index reference,
                      CanonicalFrame* frame_out) {
  PoseSequence out;
  to_local(skeleton, poses, reference, frame_out, out);
  return out;
}

void from_local(const Skeleton& skeleton, const PoseSequence& local, const CanonicalFrame& frame, PoseSequence& out) {
  const int P = pose_dim(skeleton.joint_count()), r = rotation_index(skeleton.translation_joint);
  if (local.cols() != P + 1) throw std::invalid_argument("from_local: row width does not match the skeleton");
  if (&out == &local) throw std::invalid_argument("from_local: the output cannot be the input");
  out.resize(local.rows(), P);
  const Eigen::Matrix3d R = rotation_about_up(skeleton, frame.heading_rad);
  for (Eigen::Index f = 0; f < local.rows(); ++f) {
    out.row(f) = local.row(f).head(P);
    const Eigen::Matrix3d Rh =
        rotation_about_up(skeleton, local(f, P)) * expmap_to_matrix(local.row(f).segment<3>(r).transpose());
    out.row(f).segment<3>(r) = matrix_to_expmap(Rh).transpose();
    apply_frame_row(skeleton, out.row(f), frame, R, true);
  }
}

PoseSequence from_local(const Skeleton& skeleton, const PoseSequence& local, const CanonicalFrame& frame) {
  PoseSequence out;
  from_local(skeleton, local, frame, out);
  return out;
}

std::vector<Eigen::Vector3d> mean_joint_rotations(const std::vector<PoseSequence>& sequences, int joint_count) {
  std::vector<Eigen::Matrix3d> sum(joint_count, Eigen::Matrix3d::Zero());
  for (const auto& rows : sequences)
    for (Eigen::Index f = 0; f < rows.rows(); ++f)
      for (int j = 0; j < joint_count; ++j) sum[j] += expmap_to_matrix(rows.row(f).segment<3>(rotation_index(j)).transpose());
  std::vector<Eigen::Vector3d> out(joint_count, Eigen::Vector3d::Zero());
  for (int j = 0; j < joint_count; ++j) {
    // The rotation nearest the summed matrices (orthogonal Procrustes): U V^T, det +1.
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(sum[j], Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
    if (sum[j].norm() > 0) out[j] = matrix_to_expmap(svd.matrixU() * D * svd.matrixV().transpose());
  }
  return out;
}

void relative_to_references(PoseSequence& rows, const std::vector<Eigen::Vector3d>& references, bool inverse) {
  std::vector<Eigen::Quaterniond> q(references.size());
  for (std::size_t j = 0; j < references.size(); ++j) q[j] = expmap_to_quaternion(references[j]);
  relative_to_references(rows, q, inverse);
}

void relative_to_references(PoseSequence& rows, const std::vector<Eigen::Quaterniond>& references, bool inverse) {
  for (Eigen::Index f = 0; f < rows.rows(); ++f)
    for (std::size_t j = 0; j < references.size(); ++j) {
      auto r = rows.row(f).segment<3>(rotation_index(static_cast<int>(j)));
      const Eigen::Quaterniond q = expmap_to_quaternion(r.transpose());
      // R_j^T R is the conjugate's product (unit quaternions); R_j R back.
      r = quaternion_to_expmap(inverse ? references[j] * q : references[j].conjugate() * q).transpose();
    }
}

Eigen::VectorXd local_velocity(const TrajectoryDims& dims, const Eigen::Ref<const Eigen::VectorXd>& prev,
                               const Eigen::Ref<const Eigen::VectorXd>& cur) {
  Eigen::VectorXd v = cur - prev;
  const double c = std::cos(prev[dims.heading]), s = std::sin(prev[dims.heading]);
  const double df = v[dims.forward], ds = v[dims.side];
  v[dims.forward] = c * df + s * ds;  // Rup(-h): the inverse of cos/sin in heading_rad's sense
  v[dims.side] = -s * df + c * ds;
  return v;
}

}  // namespace stylecast::kinematics
