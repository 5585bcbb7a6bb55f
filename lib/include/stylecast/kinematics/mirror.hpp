#pragma once
// Left-right mirroring of motion: the same motion as performed by the subject's mirror image
// (a left-handed eater, a limp on the other leg). Used to augment training data.
//
// For a skeleton whose rest pose is symmetric about a vertical plane (joint frames are the
// world's in the rest pose, as in BVH and in this project's H3.6M skeleton), reflecting the
// world by M (the lateral axis negated) maps every joint's world rotation R to M R M, so a
// joint's local rotation becomes M R_c M with c its counterpart (left <-> right; centre joints
// are their own), and the translation t becomes M t. On exponential maps, M exp(r) M =
// exp(-M r): the lateral component is kept and the other two are negated.
#include <string>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::kinematics {

struct MirrorMap {
  std::vector<int> counterpart;  ///< per joint: its left/right counterpart, or itself
  int lateral_axis = 0;          ///< the axis the reflection negates (never the up axis)
};

/// The counterpart of a sided joint name ("LeftArm" <-> "RightArm", "UpperLeg_L" <-> "UpperLeg_R",
/// "L_Wrist_End", "thigh.L", OptiTrack's "LThigh"), or "" for a name with no side.
std::string counterpart_name(const std::string& name);

/// Pairs the joints by name and picks the lateral axis as the horizontal axis under which the
/// pairs' offsets are most nearly each other's reflection.
/// @throws std::invalid_argument when no joint has a side, or a sided joint's counterpart is
/// missing (naming it).
MirrorMap mirror_map(const Skeleton& skeleton);

/// Every pose of `poses` (canonical layout) mirrored. Mirroring twice gives the input back.
PoseSequence mirrored(const MirrorMap& map, const PoseSequence& poses);

}  // namespace stylecast::kinematics
