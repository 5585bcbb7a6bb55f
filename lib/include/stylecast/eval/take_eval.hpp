#pragma once
// Scoring a predictor on a user's own takes (`stylecast eval bvh`): windows of each take, the
// model's history as context, the continuation as truth, errors at a few horizons:
//   - MPJPE (mm): mean over joints of the distance between predicted and true world positions
//     (forward kinematics);
//   - root-relative MPJPE (mm): the same after subtracting each frame's translation-joint
//     position (the error of the posture alone, without the path);
//   - Euler error (rad): the H3.6M metric's form for any skeleton: each joint's local rotation
//     as Euler angles in its own BVH channel order, the L2 norm over the joints of the angle
//     differences, each wrapped to (-pi, pi] (the translation joint's, i.e. global,
//     orientation left out).
// Joints above the translation joint (a fixed origin such as Bandai-Namco's joint_Root) are
// left out of all three: they do not move.
//
// Horizons: h ms is the predicted frame whose lead is h rounded to whole frames (frame k,
// 0-based, is k + 1 frames after the last observed one), as eval/live_score.hpp.
// Windows: `windows` of them drawn uniformly from every (take, start) with a full history and
// the longest horizon after it, reproducibly from `seed`; 0: every start, one every
// `all_stride` frames.
#include <cstdint>
#include <string>
#include <vector>

#include "stylecast/eval/h36m_eval.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::eval {

struct TakeEvalOptions {
  std::vector<double> horizons_ms = {100, 200, 500, 1000};
  int history = 30;       ///< frames of context (the model's history)
  int windows = 8;        ///< 0: all
  int all_stride = 5;     ///< frames between window starts with windows = 0
  std::uint64_t seed = 1234567890;
};

struct HorizonErrors {
  double horizon_ms = 0;  ///< as asked
  int frames = 0;         ///< frames ahead
  double mpjpe_mm = 0, root_relative_mpjpe_mm = 0, euler_rad = 0;
};

struct MethodErrors {
  std::string method;
  std::vector<HorizonErrors> horizons;  ///< in TakeEvalOptions::horizons_ms order
};

struct TakeEvalTable {
  std::size_t takes = 0;    ///< takes long enough for one window
  std::size_t skipped = 0;  ///< takes too short
  std::size_t windows = 0;
  double frame_time_s = 0;
  std::vector<MethodErrors> methods;
};

/// A named predictor.
struct NamedPredictor {
  std::string name;
  Predictor predict;
};

/// Scores every predictor on the same windows. Takes must be on `skeleton` at `frame_time_s`.
/// @throws InputError (source "takes") when no take is long enough for a window, or for a
///         horizon that is not positive; std::invalid_argument for poses of another size.
TakeEvalTable evaluate_takes(const std::vector<kinematics::PoseSequence>& takes, const kinematics::Skeleton& skeleton,
                             double frame_time_s, const std::vector<NamedPredictor>& predictors,
                             const TakeEvalOptions& options);

/// The table as markdown: one row per method, MPJPE / root-relative / Euler at each horizon.
std::string format_markdown(const TakeEvalTable& table);

/// {"takes", "windows", "frame_time_s", "methods": [{"method", "mpjpe_mm": {"100": ...}, ...}]}.
std::string to_json(const TakeEvalTable& table);

}  // namespace stylecast::eval
