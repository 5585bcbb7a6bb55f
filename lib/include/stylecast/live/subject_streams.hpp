#pragma once
// The bus, followed per subject: each subject's latest skeleton, and its poses and predicted
// windows turned into world joint positions (forward kinematics, millimetres). What the live
// consumers of a node share: `stylecast topic score` feeds the positions to eval::LiveScorer,
// `stylecast view` draws them (view/scene.hpp).
//
// A subject's frames are converted only once its skeleton (a latched skeleton/<subject>
// message) has arrived and only while they are of that skeleton; anything else is counted.
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "stylecast/eval/live_score.hpp"
#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/transport/codec.hpp"
#include "stylecast/transport/convert.hpp"

namespace stylecast::live {

/// What is known of one subject's stream.
struct SubjectStream {
  std::optional<kinematics::Skeleton> skeleton;
  transport::PoseLayout layout;
  double mm_per_unit = 1.0;
  double frame_time_s = 0.0;  ///< the skeleton message's
  std::uint64_t poses_without_skeleton = 0;  ///< frames before the skeleton (normal for a late joiner)
  std::uint64_t undecodable = 0;             ///< messages not of its skeleton, or invalid
};

/// What one message changed.
struct StreamUpdate {
  enum class Kind { kNone, kSkeleton, kObserved, kPredicted };
  Kind kind = Kind::kNone;
  std::string subject;
  eval::ObservedFrame observed;        ///< kObserved
  eval::PredictionSample prediction;   ///< kPredicted (style, latencies included)
};

/// A position in millimetres in a skeleton's world frame (up_axis 1: Y up, 2: Z up) -> metres,
/// Z up, the frame of ROS and Foxglove: a Y-up frame is turned +90 degrees about X,
/// (x, y, z) -> (x, -z, y), a proper rotation (no mirror).
Eigen::Vector3d to_z_up_metres(const Eigen::Vector3d& mm, int up_axis);

/// "angry", or what conditioned the window when it has no name: "(history)", "(demo)", "(preset)".
std::string style_label(const msgs::StyleState& style);

class SubjectStreams {
 public:
  /// Follows at most `max_subjects` subjects (>= 1): the messages of further ones change
  /// nothing and are counted (subject ids are chosen by whoever publishes; a flood of them
  /// costs bounded memory).
  explicit SubjectStreams(std::size_t max_subjects = std::numeric_limits<std::size_t>::max());

  /// Takes one decoded message of the bus. Status and style messages change nothing (kNone).
  StreamUpdate add(const transport::Envelope& envelope);

  const std::map<std::string, SubjectStream>& subjects() const { return subjects_; }
  /// Messages of subjects beyond max_subjects.
  std::uint64_t ignored() const { return ignored_; }

 private:
  std::size_t max_subjects_;
  std::map<std::string, SubjectStream> subjects_;
  std::uint64_t ignored_ = 0;
};

}  // namespace stylecast::live
