#pragma once
// What reaches the runtime from the wire, and what it says back, in the runtime's own terms:
// no generated message types. The node's wire edge (node/wire.hpp) converts decoded messages
// into these and the tracker's results into messages.
#include <Eigen/Core>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "stylecast/common/result.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::runtime {

/// Why a message was not used. The values are msgs::RejectReason's (status.proto), so the edge
/// converts by value.
enum class RejectReason {
  kUnspecified = 0,
  kFrameCount = 1,
  kBadTopic = 2,
  kUnknownType = 3,
  kWrongType = 4,
  kOversize = 5,
  kUnparsable = 6,
  kMissingField = 7,
  kSizeMismatch = 8,
  kNonFinite = 9,
  kOutOfRange = 10,
  kInconsistent = 11,
  kUnknownSkeleton = 20,
  kOutOfOrder = 21,
  kUnknownPreset = 22,
  kSkeletonMismatch = 23,
  kDuplicate = 24,
  kDemoTooShort = 25,
  kDemoSkeleton = 26,
  kSubjectLimit = 27,
};

/// "unknown_skeleton", "non_finite", ...: the log key and the status's name without its prefix.
std::string_view to_string(RejectReason reason);

/// Where a subject's style comes from. The values are msgs::StyleSource's.
enum class StyleSource { kUnspecified = 0, kHistory = 1, kDemonstration = 2, kPreset = 3 };

/// "STYLE_SOURCE_HISTORY", ...: as the log has always named them.
std::string_view to_string(StyleSource source);

/// A message that cannot be used, with a sentence for the log.
struct Rejection {
  RejectReason reason = RejectReason::kUnspecified;
  std::string message;
};

/// Who sent a message about whom: Header.subject_id, publisher_id and sequence.
struct Origin {
  std::string subject;
  std::string publisher;
  std::uint64_t sequence = 0;
};

/// skeleton/<subject>: the skeleton, or why it could not be read.
struct SkeletonInput {
  Origin origin;
  std::uint64_t stable_id = 0;  ///< as the message declares it
  double frame_time_s = 0;
  Result<kinematics::Skeleton, Rejection> skeleton = Failure{Rejection{}};
};

/// pose/<subject>: one frame, its values decoded in the message's own joint count; the tracker
/// checks them against the subject's skeleton.
struct PoseInput {
  Origin origin;
  std::uint64_t frame_index = 0;
  std::uint64_t skeleton_id = 0;
  std::uint32_t joint_count = 0;
  Result<Eigen::VectorXd, Rejection> pose = Failure{Rejection{}};  ///< pose_dim(joint_count) values
  std::chrono::system_clock::time_point capture_time{};
  std::size_t wire_bytes = 0;  ///< the message's size, for the budget of messages held for a skeleton
};

/// style/<subject>: a demonstration, a preset or a return to the history's own style.
struct StyleInput {
  enum class Request { kDemonstration, kPreset, kClear };
  Origin origin;
  std::string style_name;
  Request request = Request::kClear;
  std::string preset;
  /// kDemonstration: the clip's skeleton and joint count as declared, and its poses (or why
  /// they could not be read).
  std::uint64_t skeleton_id = 0;
  std::uint32_t joint_count = 0;
  Result<kinematics::PoseSequence, Rejection> demonstration = Failure{Rejection{}};
  std::size_t wire_bytes = 0;
};

/// status/<node> of another node: its place in a shard group.
struct PeerStatus {
  std::uint32_t shard_index = 0;
  std::uint32_t shard_count = 1;
};

}  // namespace stylecast::runtime
