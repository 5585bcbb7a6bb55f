// Per-joint spread of a predicted window (runtime/spread.hpp).
#include "stylecast/runtime/spread.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace stylecast::runtime {

std::vector<Eigen::VectorXf> spread_styles(const Eigen::VectorXf& b, const model::SpreadCalibration& calibration) {
  std::vector<Eigen::VectorXf> out;
  out.reserve(calibration.latent_offsets.size());
  for (const auto& offset : calibration.latent_offsets) {
    if (offset.size() != b.size()) throw std::invalid_argument("spread: a latent offset is not b's size");
    out.push_back(b + offset);
  }
  return out;
}

std::vector<kinematics::JointPositions> window_positions(const kinematics::Skeleton& skeleton,
                                                         const kinematics::PoseSequence& poses) {
  std::vector<kinematics::JointPositions> out;
  out.reserve(static_cast<std::size_t>(poses.rows()));
  for (Eigen::Index f = 0; f < poses.rows(); ++f) out.push_back(kinematics::forward_kinematics(skeleton, poses.row(f).transpose()));
  return out;
}

Eigen::MatrixXd sample_spread(const std::vector<kinematics::JointPositions>& published,
                              const std::vector<std::vector<kinematics::JointPositions>>& samples) {
  if (samples.empty()) throw std::invalid_argument("sample_spread: no sample");
  const auto F = static_cast<Eigen::Index>(published.size());
  const Eigen::Index J = F > 0 ? published[0].rows() : 0;
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(F, J);
  for (const auto& sample : samples) {
    if (static_cast<Eigen::Index>(sample.size()) != F) throw std::invalid_argument("sample_spread: frame counts differ");
    for (Eigen::Index f = 0; f < F; ++f) {
      if (sample[f].rows() != J || published[f].rows() != J) throw std::invalid_argument("sample_spread: joint counts differ");
      sum.row(f) += (sample[f] - published[f]).rowwise().squaredNorm().transpose();
    }
  }
  return (sum / (3.0 * static_cast<double>(samples.size()))).cwiseSqrt();
}

void apply_spread_scale(Eigen::MatrixXd& s, const model::SpreadCalibration& calibration, double frame_time_s) {
  for (Eigen::Index f = 0; f < s.rows(); ++f) s.row(f) *= calibration.scale_at(static_cast<double>(f + 1) * frame_time_s);
}

double coverage_quantile(std::vector<double> values, double coverage) {
  if (values.empty()) return 0;
  const std::size_t n = values.size();
  // The ceil(coverage * n)-th smallest.
  const auto k = static_cast<std::size_t>(std::ceil(coverage * static_cast<double>(n)));
  const std::size_t i = std::min(n, std::max<std::size_t>(k, 1)) - 1;
  std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(i), values.end());
  return values[i];
}

}  // namespace stylecast::runtime
