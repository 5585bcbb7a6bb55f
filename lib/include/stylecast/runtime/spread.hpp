#pragma once
// The per-joint spread of a predicted window (node --spread; model/spread_calibration.hpp has
// the rule and the file): the window rolled out again under K nearby styles, the samples'
// distance from the published positions, scaled per horizon by the calibration.
#include <Eigen/Core>
#include <vector>

#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/model/spread_calibration.hpp"

namespace stylecast::runtime {

/// The K styles of the samples: b + offset_k.
std::vector<Eigen::VectorXf> spread_styles(const Eigen::VectorXf& b, const model::SpreadCalibration& calibration);

/// World positions of every frame of `poses` (frames x pose_dim) on `skeleton`.
std::vector<kinematics::JointPositions> window_positions(const kinematics::Skeleton& skeleton,
                                                         const kinematics::PoseSequence& poses);

/// s(f, j) (frames x joints): the RMS over the samples of joint j's distance at frame f from
/// its published position, divided by sqrt(3). Every sample has the published frame count and
/// joint count. @throws std::invalid_argument when they differ or there is no sample.
Eigen::MatrixXd sample_spread(const std::vector<kinematics::JointPositions>& published,
                              const std::vector<std::vector<kinematics::JointPositions>>& samples);

/// sigma(f, j) = scale_at((f + 1) frame_time_s) * s(f, j), in place.
void apply_spread_scale(Eigen::MatrixXd& s, const model::SpreadCalibration& calibration, double frame_time_s);

/// The smallest of `values` with at least `coverage` of them at or below it (0 for none). Of
/// the ratios error / (2 s) of one horizon's (window, joint) pairs: the scale whose 2-sigma
/// ball holds `coverage` of the errors (a ratio with s = 0 counts as infinite unless its error
/// is 0 too). Of the errors themselves: a fixed radius that holds as many. @pre 0 < coverage < 1.
double coverage_quantile(std::vector<double> values, double coverage);

}  // namespace stylecast::runtime
