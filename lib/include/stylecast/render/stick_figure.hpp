#pragma once
// Pictures for people: stick figures of motions over time (one row per motion, frames left
// to right, observed and generated frames in different colours, as in Fig. 3 of Sun,
// Tomizuka and Zhan) and line plots of error curves. Written as PNG files with cairo, a
// private dependency of this area: no cairo type appears here.
//
// What the stick-figure picture shows, so that someone who never saw the data can read it:
//   - each figure in its own column: the translation joint's horizontal position is removed
//     (figures neither overlap nor walk out of the picture), its vertical motion kept;
//   - a side view: the skeleton's up axis vertical, the viewer perpendicular to the mean
//     walking direction (principal axis of the horizontal root track), the walk going right;
//     a motion that does not travel is seen from its right side (from the left/right joints);
//   - bones on the person's left lighter than the centre, on the right darker, nearer
//     bones drawn over farther ones; a head disc; a floor line per row at the row's lowest point;
//   - a legend ("observed", "generated"), the time of each column in seconds, row labels.
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::render {

/// A colour, components in [0, 1].
struct Rgb {
  double r = 0.0, g = 0.0, b = 0.0;
};

inline constexpr Rgb kObservedColour{0.30, 0.42, 0.56};   // grey-blue: observed (real) frames
inline constexpr Rgb kGeneratedColour{0.86, 0.30, 0.12};  // orange-red: generated frames
inline constexpr Rgb kBackgroundColour{1.0, 1.0, 1.0};

/// Which side of the body a joint is on, from its name: "Left..."/"L_..."/"..._L" (any case)
/// is left, the same with R/Right is right, anything else centre.
enum class BodySide { kCentre, kLeft, kRight };
BodySide body_side(std::string_view joint_name);

/// The colour a bone ending at a joint of `side` is drawn in: the centre (spine, head) in
/// `colour` itself, the left side mixed 35% toward white, the right side 25% toward black.
Rgb side_shade(Rgb colour, BodySide side);

/// One row of the picture: the world position of every joint in every frame of one motion.
struct StickMotion {
  std::string label;  // row label, e.g. the file stem
  /// Parents (bones), joint names (sides, head), up_axis, length_unit ("mm", "cm" or "m";
  /// anything else is taken as metres) and translation_joint (whose strict ancestors, like
  /// the Bandai-Namco files' fixed joint_Root, are not drawn).
  kinematics::Skeleton skeleton;
  double frame_time_s = 1.0 / 30.0;
  std::vector<kinematics::JointPositions> positions;  // per frame: J x 3, world frame, skeleton units
  /// Frames [0, observed_frames) are observed (real), the rest generated; -1: all observed.
  int observed_frames = -1;

  int frame_count() const { return static_cast<int>(positions.size()); }
  bool is_observed(int frame) const { return observed_frames < 0 || frame < observed_frames; }
};

/// Every frame of a BVH motion (bvh::joint_positions).
StickMotion stick_motion(const bvh::Motion& motion, std::string label);
/// Every frame of canonical pose vectors (kinematics::forward_kinematics). H3.6M file values
/// go through data::h36m_to_canonical first.
/// @throws InputError (source `label`) when the poses do not fit the skeleton.
StickMotion stick_motion(const kinematics::PoseClip& clip, std::string label);

struct StickFigureOptions {
  /// The columns: frame indices drawn in every row, increasing. Empty: at most 12 frames
  /// over the shortest motion, 0, s, 2 s, ... with the smallest step s that fits.
  std::vector<int> frames;
  std::string title;                // above the picture; empty: none
  double figure_height_px = 150.0;  // height of the tallest figure (floor to top of the head)
};

/// Where one figure was drawn (pixels, y down), for callers that annotate the picture and for tests.
struct StickFigureCell {
  int row = 0;
  int column = 0;
  int frame = 0;
  bool observed = true;
  double x = 0.0, y = 0.0, width = 0.0, height = 0.0;  // the cell; the root is at x + width / 2
  double floor_y = 0.0;                                // the row's floor line
};

struct StickFigureLayout {
  int width_px = 0;
  int height_px = 0;
  double pixels_per_metre = 0.0;       // the same for every row
  std::vector<StickFigureCell> cells;  // row-major
};

/// The picture's layout without drawing it (same as render_stick_figures returns).
/// @throws InputError as render_stick_figures.
StickFigureLayout stick_figure_layout(const std::vector<StickMotion>& motions, const StickFigureOptions& options);

/// Draws the picture and writes it to `png_path`.
/// @throws InputError with source "render" when there are no motions or the frame list is
///         not increasing; with the row's label when a frame is out of its range, a motion
///         has no frames, or positions are not finite or of the wrong shape; with the path
///         when the PNG cannot be written.
StickFigureLayout render_stick_figures(const std::vector<StickMotion>& motions, const StickFigureOptions& options,
                                       const std::filesystem::path& png_path);

// ---------------------------------------------------------------------------------------
// Line plots

/// One curve: y against x (same length, at least one point). Non-finite y values leave a gap.
struct PlotSeries {
  std::string name;  // legend entry
  std::vector<double> x;
  std::vector<double> y;
};

struct PlotOptions {
  std::string title;
  std::string x_label;  // e.g. "horizon (ms)"
  std::string y_label;  // e.g. "mean Euler error (rad)"
  int width_px = 720;
  int height_px = 440;
  bool y_from_zero = true;  // the y axis starts at 0 unless data go below it
};

/// Error curves (e.g. error against prediction horizon for a model and its baselines): one
/// line with point markers per series, distinct colours, a legend, axis ticks at round values.
/// @throws InputError with source "plot" for no series, a series without points, x and y of
///         different lengths or no finite value at all; with the path when it cannot be written.
void plot_error_curves(const std::vector<PlotSeries>& series, const PlotOptions& options,
                       const std::filesystem::path& png_path);

}  // namespace stylecast::render
