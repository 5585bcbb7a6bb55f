#pragma once
// The Human3.6M Euler-angle benchmark (PROTOCOLS.md §1), the predictor interface every
// method implements to be measured by it, and MPJPE for position-based evaluation.
//
// Units: poses are canonical pose vectors (kinematics/pose_vector.hpp) with raw H3.6M
// values (translation in mm, exponential maps in radians), 25 fps. Euler errors are in
// radians (the L2 norm over the kept Euler-angle dimensions), as in every published table.
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "stylecast/data/h36m.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::eval {

/// A motion predictor: from `history` (frames x pose_dim, oldest first; 50 x 99 for the
/// H3.6M benchmark, raw values, 25 fps) return the next `frames` poses (frames x pose_dim).
/// Called once per window; must not keep state between calls that changes its answers.
using Predictor = std::function<kinematics::PoseSequence(const kinematics::PoseSequence& history, int frames)>;

/// The zero-velocity baseline: repeats the last history frame.
Predictor zero_velocity_predictor();

/// Prediction frames reported (0-based, of the 25 predicted) and their times at 25 fps.
inline constexpr std::array<int, 5> kH36mReportFrames = {1, 3, 7, 9, 24};
inline constexpr std::array<int, 5> kH36mReportMs = {80, 160, 320, 400, 1000};

/// The metric's representation of pose vectors of 99 values: every triple 3..96 (an
/// exponential map) -> rotation matrix -> kinematics::rotmat2euler_martinez; values 0..5
/// (global translation and rotation) set to zero. Same shape as the input.
kinematics::PoseSequence h36m_euler_angles(const kinematics::PoseSequence& expmap_poses);

/// Per-frame Euler error of one window (PROTOCOLS.md §1.3): both sequences converted with
/// h36m_euler_angles; kept are the dimensions whose (population) standard deviation over
/// the ground-truth frames exceeds 1e-4; per frame, the L2 norm of the difference over them.
/// @throws std::invalid_argument when the shapes differ or are not n x 99.
Eigen::VectorXd h36m_euler_error(const kinematics::PoseSequence& predicted, const kinematics::PoseSequence& ground_truth);

/// One action's result: the per-frame error averaged over the windows (radians).
struct H36mActionResult {
  std::string action;
  int window_count = 0;
  Eigen::VectorXd mean_error;  // kSrnnFutureFrames values, frame 0 = 40 ms

  /// mean_error at kH36mReportFrames (80, 160, 320, 400, 1000 ms).
  std::array<double, 5> at_report_frames() const;
};

/// A benchmark table: one method, one window set.
struct H36mEvalTable {
  std::string method;                // e.g. "zero-velocity"
  int window_count = data::kSrnnWindowCount;
  std::uint32_t seed = data::kSrnnSeed;
  std::vector<H36mActionResult> actions;     // in h36m_actions() order
  std::vector<std::string> missing_actions;  // asked for (or default) but S5 files absent
  std::vector<std::string> missing_files;    // e.g. "S5/discussion_1"
  /// Printed under the table, e.g. "trained leak-free: dropped S8/smoking_1 (= S5/smoking_1) ...".
  std::string note;

  /// Mean of at_report_frames() over the evaluated actions (NaN when there are none).
  std::array<double, 5> mean_over_actions() const;
  /// The action's result, or nullptr.
  const H36mActionResult* find(const std::string& action) const;
};

/// Called after each action: (action, actions done, actions to do).
using EvalProgress = std::function<void(const std::string& action, int done, int total)>;

/// Runs the benchmark. `data_dir`: the h36m folder or the data root holding it.
/// `actions`: empty means every action whose two S5 files exist (walking, eating, smoking
/// and the rest; actions with absent files are listed in missing_actions, not an error).
/// `windows`: 8 (the SRNN windows, seed data::kSrnnSeed) or any other count (seed
/// data::kSrnn256Seed, see data::srnn_seed_for).
/// @throws InputError when data_dir holds no H3.6M data, for unknown action names, for a
///         malformed file, or when the predictor returns the wrong shape.
H36mEvalTable evaluate_h36m(const std::filesystem::path& data_dir, const Predictor& predictor,
                            const std::vector<std::string>& actions = {}, int windows = data::kSrnnWindowCount,
                            const std::string& method = "predictor", const EvalProgress& progress = {});

/// Markdown: one row per action (80/160/320/400/1000 ms), a mean row, and with
/// `with_reference` the PROTOCOLS.md reference rows (8-window figures) under walking,
/// eating, smoking and discussion; then the missing actions and the note in one line each.
std::string format_markdown(const H36mEvalTable& table, bool with_reference = true);

/// JSON of one or more tables: {"benchmark": "h36m-euler", "horizons_ms": [...],
/// "tables": [{"method", "windows", "seed", "actions": {name: {"80": e, ...,
/// "per_frame": [...]}}, "mean": {...}, "missing_actions", "missing_files", "note"}]}.
std::string to_json(const std::vector<H36mEvalTable>& tables);

/// A published reference row (PROTOCOLS.md §1), errors at the five report frames; NaN
/// where the paper gives none.
struct H36mReferenceRow {
  std::string method;
  std::string action;
  std::array<double, 5> error;
};
/// The reference rows for walking, eating, smoking and discussion (8 SRNN windows).
const std::vector<H36mReferenceRow>& h36m_reference_rows();

/// Mean per-joint position error between two poses, in millimetres: forward kinematics of
/// both (kinematics::forward_kinematics), mean over the joints of the Euclidean distance,
/// scaled from skeleton.length_unit ("mm", "cm" or "m") to mm. Poses in the canonical
/// layout: H3.6M file values go through data::h36m_to_canonical first.
/// @throws std::invalid_argument for a wrong pose size or an unknown length unit.
double mpjpe(const kinematics::Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& predicted_pose,
             const Eigen::Ref<const Eigen::VectorXd>& ground_truth_pose);

}  // namespace stylecast::eval
