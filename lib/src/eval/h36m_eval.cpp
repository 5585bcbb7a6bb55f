#include "stylecast/eval/h36m_eval.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::eval {
namespace {

constexpr double kKeepStdThreshold = 1e-4;  // the Martinez et al. threshold
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

void check_h36m_shape(const kinematics::PoseSequence& poses, const char* what) {
  if (poses.cols() != data::kH36mPoseDim)
    throw std::invalid_argument(std::string("h36m_euler_error: ") + what + " has " + std::to_string(poses.cols()) +
                                " columns, expected " + std::to_string(data::kH36mPoseDim));
}

std::string shape(const kinematics::PoseSequence& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

}  // namespace

Predictor zero_velocity_predictor() {
  return [](const kinematics::PoseSequence& history, int frames) {
    if (history.rows() == 0) throw std::invalid_argument("zero-velocity predictor: empty history");
    return kinematics::PoseSequence(history.bottomRows(1).replicate(frames, 1));
  };
}

kinematics::PoseSequence h36m_euler_angles(const kinematics::PoseSequence& expmap_poses) {
  check_h36m_shape(expmap_poses, "input");
  kinematics::PoseSequence euler(expmap_poses.rows(), expmap_poses.cols());
  for (Eigen::Index f = 0; f < expmap_poses.rows(); ++f) {
    // Values 0..5 (global translation and rotation) are not scored: converting the global
    // rotation and then zeroing it, as the reference code does, is the same as zeroing.
    euler.block<1, 6>(f, 0).setZero();
    for (int c = 6; c < data::kH36mPoseDim; c += 3) {
      const Eigen::Vector3d r = expmap_poses.block<1, 3>(f, c).transpose();
      euler.block<1, 3>(f, c) = kinematics::rotmat2euler_martinez(kinematics::expmap_to_matrix(r)).transpose();
    }
  }
  return euler;
}

Eigen::VectorXd h36m_euler_error(const kinematics::PoseSequence& predicted, const kinematics::PoseSequence& ground_truth) {
  check_h36m_shape(predicted, "prediction");
  check_h36m_shape(ground_truth, "ground truth");
  if (predicted.rows() != ground_truth.rows())
    throw std::invalid_argument("h36m_euler_error: prediction is " + shape(predicted) + ", ground truth " +
                                shape(ground_truth));
  const kinematics::PoseSequence pred = h36m_euler_angles(predicted);
  const kinematics::PoseSequence gt = h36m_euler_angles(ground_truth);
  const Eigen::Index n = gt.rows();
  Eigen::VectorXd error = Eigen::VectorXd::Zero(n);
  if (n == 0) return error;
  for (Eigen::Index c = 0; c < gt.cols(); ++c) {
    const double mean = gt.col(c).mean();
    // numpy's np.std: population standard deviation (ddof = 0).
    const double std_dev = std::sqrt((gt.col(c).array() - mean).square().sum() / static_cast<double>(n));
    if (!(std_dev > kKeepStdThreshold)) continue;
    error += (pred.col(c) - gt.col(c)).array().square().matrix();
  }
  return error.array().sqrt();
}

std::array<double, 5> H36mActionResult::at_report_frames() const {
  std::array<double, 5> out{};
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = kH36mReportFrames[i] < mean_error.size() ? mean_error[kH36mReportFrames[i]] : kNaN;
  return out;
}

std::array<double, 5> H36mEvalTable::mean_over_actions() const {
  std::array<double, 5> mean{};
  mean.fill(actions.empty() ? kNaN : 0.0);
  for (const H36mActionResult& a : actions) {
    const auto e = a.at_report_frames();
    for (std::size_t i = 0; i < mean.size(); ++i) mean[i] += e[i] / static_cast<double>(actions.size());
  }
  return mean;
}

const H36mActionResult* H36mEvalTable::find(const std::string& action) const {
  for (const H36mActionResult& a : actions)
    if (a.action == action) return &a;
  return nullptr;
}

H36mEvalTable evaluate_h36m(const std::filesystem::path& data_dir, const Predictor& predictor,
                            const std::vector<std::string>& actions, int windows, const std::string& method,
                            const EvalProgress& progress) {
  if (windows <= 0) throw std::invalid_argument("evaluate_h36m: windows must be positive");
  const std::filesystem::path dir = data::resolve_h36m_dir(data_dir);
  H36mEvalTable table;
  table.method = method;
  table.window_count = windows;
  table.seed = data::srnn_seed_for(windows);

  // Find the available actions first so the progress total is right and the absent ones
  // are reported together.
  std::vector<std::string> wanted;
  for (const std::string& a : actions.empty() ? data::h36m_actions() : actions)
    if (std::find(wanted.begin(), wanted.end(), a) == wanted.end()) wanted.push_back(a);
  const data::H36mLoadReport test = data::load_h36m_test(dir, wanted);
  for (const data::H36mTake& t : test.missing) table.missing_files.push_back(t.name());
  std::vector<std::string> available;
  for (const std::string& action : wanted) {
    const data::H36mSequence* sub[2] = {nullptr, nullptr};
    for (const data::H36mSequence& s : test.sequences)
      if (s.take.action == action && (s.take.subaction == 1 || s.take.subaction == 2)) sub[s.take.subaction - 1] = &s;
    if (sub[0] && sub[1])
      available.push_back(action);
    else
      table.missing_actions.push_back(action);
  }

  int done = 0;
  for (const std::string& action : available) {
    const data::H36mSequence* sub[2] = {nullptr, nullptr};
    for (const data::H36mSequence& s : test.sequences)
      if (s.take.action == action) sub[s.take.subaction - 1] = &s;
    const auto cut = data::srnn_windows(sub[0]->poses, sub[1]->poses, table.seed, windows);
    H36mActionResult result;
    result.action = action;
    result.window_count = static_cast<int>(cut.size());
    result.mean_error = Eigen::VectorXd::Zero(data::kSrnnFutureFrames);
    for (std::size_t i = 0; i < cut.size(); ++i) {
      const kinematics::PoseSequence prediction = predictor(cut[i].history, data::kSrnnFutureFrames);
      if (prediction.rows() != data::kSrnnFutureFrames || prediction.cols() != data::kH36mPoseDim)
        throw InputError(method, "predictor returned " + shape(prediction) + " for " + action + " window " +
                                     std::to_string(i) + ", expected " + std::to_string(data::kSrnnFutureFrames) +
                                     " x " + std::to_string(data::kH36mPoseDim));
      if (!prediction.allFinite())
        throw InputError(method, "predictor returned non-finite values for " + action + " window " + std::to_string(i));
      result.mean_error += h36m_euler_error(prediction, cut[i].ground_truth);
    }
    result.mean_error /= static_cast<double>(cut.size());
    table.actions.push_back(std::move(result));
    if (progress) progress(action, ++done, static_cast<int>(available.size()));
  }
  return table;
}

double mpjpe(const kinematics::Skeleton& skeleton, const Eigen::Ref<const Eigen::VectorXd>& predicted_pose,
             const Eigen::Ref<const Eigen::VectorXd>& ground_truth_pose) {
  double to_mm = 0.0;
  if (skeleton.length_unit == "mm")
    to_mm = 1.0;
  else if (skeleton.length_unit == "cm")
    to_mm = 10.0;
  else if (skeleton.length_unit == "m")
    to_mm = 1000.0;
  else
    throw std::invalid_argument("mpjpe: unknown length unit '" + skeleton.length_unit + "'");
  const kinematics::JointPositions p = kinematics::forward_kinematics(skeleton, predicted_pose);
  const kinematics::JointPositions q = kinematics::forward_kinematics(skeleton, ground_truth_pose);
  if (p.rows() == 0) return 0.0;
  return to_mm * (p - q).rowwise().norm().mean();
}

}  // namespace stylecast::eval
