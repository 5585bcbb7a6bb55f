#pragma once
// THE canonical pose layout of stylecast. Every dataset, model, message and tool converts
// to and from this one layout.
//
//   pose = [ t_x t_y t_z | r_0 | r_1 | ... | r_{J-1} ]        size 3 + 3 J
//
//   t    local position of Skeleton::translation_joint (in its parent's frame, skeleton units)
//   r_j  local rotation of joint j in its parent's frame, as an exponential map (radians)
//
// The Human3.6M exponential-map files have this memory layout (J = 32: 99 values, r_0 the
// global root rotation) but the transposed rotation convention (Martinez's code multiplies
// row vectors): a stored r is our -r. data::h36m_to_canonical / h36m_from_canonical convert;
// the Euler benchmark alone works on the raw file values. Everything else (FK, messages,
// models, BVH export) uses this header's convention. Bandai-Namco takes give J = 22: 69 values.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <vector>

#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::kinematics {

/// One pose per row: frames x (3 + 3 J).
using PoseSequence = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
/// World positions of the joints of one frame: J x 3 (skeleton units).
using JointPositions = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

constexpr int pose_dim(int joint_count) { return 3 + 3 * joint_count; }
constexpr int translation_index() { return 0; }
constexpr int rotation_index(int joint) { return 3 + 3 * joint; }

/// A motion in the canonical layout with its skeleton and frame rate.
struct PoseClip {
  Skeleton skeleton;
  double frame_time_s = 1.0 / 30.0;
  PoseSequence poses;

  int frame_count() const { return static_cast<int>(poses.rows()); }
};

/// World positions of every joint for one pose (row vector or column vector of 3 + 3 J).
/// @pre pose.size() == pose_dim(skeleton.joint_count())
JointPositions forward_kinematics(const Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& pose);

/// General FK on local transforms: translations_local[j] is the local position of joint j
/// (the offset, or a channel value that replaces it), rotations_local[j] its local rotation.
JointPositions forward_kinematics(const Skeleton& skeleton, const std::vector<Eigen::Vector3d>& translations_local,
                                  const std::vector<Eigen::Matrix3d>& rotations_local);

/// Heading (rotation about skeleton.up_axis, radians) of the translation joint's world
/// orientation for one pose: the yaw of its forward direction.
double heading_rad(const Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& pose);

/// Canonicalisation (PROTOCOLS.md §2): expresses every pose of `poses` in the frame of
/// poses.row(reference): translation relative to the reference frame's horizontal position
/// (vertical kept) and heading relative to the reference's heading. Inverse: decanonicalise.
/// Both act on the translation joint's local position and rotation.
/// @pre the ancestors of translation_joint are static with identity rotation (true for
///      H3.6M, where it is the root, and for Bandai-Namco, whose joint_Root is all zeros).
struct CanonicalFrame {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // reference translation, vertical component zero
  double heading_rad = 0.0;                          // reference heading
};
CanonicalFrame canonical_frame(const Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& reference_pose);
PoseSequence canonicalise(const Skeleton& skeleton, const PoseSequence& poses, const CanonicalFrame& frame);
PoseSequence decanonicalise(const Skeleton& skeleton, const PoseSequence& poses, const CanonicalFrame& frame);

/// The local-motion layout of canonicalising models (lib/model): a frame-invariant view of a
/// motion, so that a recurrent encoder can advance one frame at a time whatever frame the
/// newest pose defines.
///
///   local = [ pose with the translation joint's rotation made heading-free | heading h ]
///           size pose_dim + 1
///
/// The translation is canonicalised to a reference frame (its horizontal components are the
/// trajectory in that frame), the translation joint's rotation R becomes R' = Rup(-h) R (its
/// heading removed: tilt only), and h is the heading relative to the reference, unwrapped
/// along the sequence and exactly 0 at the reference row. The trajectory dims (the two
/// horizontal translation components and h) depend on the reference; everything else does
/// not. Their frame-invariant velocity is local_velocity's.
constexpr int local_dim(int joint_count) { return pose_dim(joint_count) + 1; }

/// Indices in the local layout of the trajectory: horizontal axes `forward` = (up+1) % 3 and
/// `side` = (up+2) % 3 of the translation, and the heading.
struct TrajectoryDims {
  int forward = 0, side = 0, heading = 0;
};
TrajectoryDims trajectory_dims(const Skeleton& skeleton);

/// Local layout of `poses` relative to poses.row(reference); `frame` (optional) receives the
/// reference's canonical frame for from_local. @pre 0 <= reference < poses.rows()
PoseSequence to_local(const Skeleton& skeleton, const PoseSequence& poses, Eigen::Index reference,
                      CanonicalFrame* frame = nullptr);
/// The same into `out` (not `poses`), which allocates nothing when it has the size already:
/// the node's steady state (runtime/eigen_policy.cpp).
void to_local(const Skeleton& skeleton, const PoseSequence& poses, Eigen::Index reference, CanonicalFrame* frame,
              PoseSequence& out);
/// Inverse of to_local: local rows (local_dim wide) back to poses in the world frame.
PoseSequence from_local(const Skeleton& skeleton, const PoseSequence& local, const CanonicalFrame& frame);
/// The same into `out` (not `local`).
void from_local(const Skeleton& skeleton, const PoseSequence& local, const CanonicalFrame& frame, PoseSequence& out);

/// Exponential maps are discontinuous where a rotation angle crosses pi (the map jumps to the
/// opposite axis), and joints whose rest orientation is far from their parent's (Bandai-Namco
/// bones lie along local +X, so a leg pointing down is turned by nearly pi) cross it while
/// walking: a frame-to-frame velocity of almost 2 pi. Expressing each joint's rotation relative
/// to a fixed reference R_j near its typical value, log(R_j^T R), keeps the angles small.
/// The chordal mean of each joint's rotation over all rows (pose or local layout), as exp maps.
std::vector<Eigen::Vector3d> mean_joint_rotations(const std::vector<PoseSequence>& sequences, int joint_count);
/// r_j -> log(exp(ref_j)^T exp(r_j)) for every joint j of every row, or back with `inverse`.
void relative_to_references(PoseSequence& rows, const std::vector<Eigen::Vector3d>& references, bool inverse);
/// The same with the references as unit quaternions (converted once by a caller on a hot path):
/// a quaternion product per joint, cheaper than building and taking the log of a matrix.
void relative_to_references(PoseSequence& rows, const std::vector<Eigen::Quaterniond>& references, bool inverse);

/// Frame-invariant velocity of local row `cur` after row `prev` (same reference): cur - prev
/// with the horizontal displacement rotated into prev's heading frame, i.e.
/// (d_forward, d_side) -> Rup(-h_prev) (d_forward, d_side). Row 0 of a sequence has none.
Eigen::VectorXd local_velocity(const TrajectoryDims& dims, const Eigen::Ref<const Eigen::VectorXd>& prev,
                               const Eigen::Ref<const Eigen::VectorXd>& cur);

}  // namespace stylecast::kinematics
