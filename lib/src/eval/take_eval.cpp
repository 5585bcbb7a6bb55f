#include "stylecast/eval/take_eval.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "stylecast/common/error.hpp"
#include "stylecast/eval/live_score.hpp"
#include "stylecast/kinematics/rotation.hpp"

namespace stylecast::eval {
namespace {

using kinematics::PoseSequence;

struct Window {
  std::size_t take;
  int start;  // first predicted frame
};

struct Errors {
  double world = 0, relative = 0, euler = 0;
};

Errors frame_errors(const kinematics::Skeleton& s, const std::vector<int>& joints, double mm_per_unit,
                    const Eigen::Ref<const Eigen::VectorXd>& predicted, const Eigen::Ref<const Eigen::VectorXd>& truth) {
  const kinematics::JointPositions p = kinematics::forward_kinematics(s, predicted) * mm_per_unit;
  const kinematics::JointPositions t = kinematics::forward_kinematics(s, truth) * mm_per_unit;
  const Eigen::RowVector3d p_root = p.row(s.translation_joint), t_root = t.row(s.translation_joint);
  Errors e;
  double squared_angles = 0;
  for (int j : joints) {
    e.world += (p.row(j) - t.row(j)).norm();
    e.relative += ((p.row(j) - p_root) - (t.row(j) - t_root)).norm();
    if (j == s.translation_joint) continue;  // global orientation: not scored (as in H3.6M)
    const Eigen::Vector3d rp = predicted.segment<3>(3 + 3 * j), rt = truth.segment<3>(3 + 3 * j);
    const Eigen::Vector3d ap = kinematics::matrix_to_euler(kinematics::expmap_to_matrix(rp), s.rotation_orders[j]);
    const Eigen::Vector3d at = kinematics::matrix_to_euler(kinematics::expmap_to_matrix(rt), s.rotation_orders[j]);
    // Wrapped to (-pi, pi]: BVH angles near +-180 degrees (a turned torso, a foot) would
    // otherwise count a tiny rotation as a full turn. (The H3.6M benchmark does not wrap; its
    // angles stay far from the wrap.)
    for (int a = 0; a < 3; ++a) {
      const double d = std::remainder(ap[a] - at[a], 2.0 * M_PI);
      squared_angles += d * d;
    }
  }
  e.world /= joints.size();
  e.relative /= joints.size();
  e.euler = std::sqrt(squared_angles);
  return e;
}

std::string ms_key(double ms) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", ms);
  return text;
}

}  // namespace

TakeEvalTable evaluate_takes(const std::vector<PoseSequence>& takes, const kinematics::Skeleton& skeleton,
                             double frame_time_s, const std::vector<NamedPredictor>& predictors,
                             const TakeEvalOptions& options) {
  for (double h : options.horizons_ms)
    if (!(h > 0)) throw InputError("takes", "a horizon must be positive (ms), got " + std::to_string(h));
  if (options.horizons_ms.empty()) throw InputError("takes", "no horizon to score");
  std::vector<int> ahead;
  for (double h : options.horizons_ms) ahead.push_back(frames_ahead(h, frame_time_s));
  const int longest = *std::max_element(ahead.begin(), ahead.end());
  const int h = options.history;

  TakeEvalTable table;
  table.frame_time_s = frame_time_s;
  std::vector<Window> candidates;
  for (std::size_t i = 0; i < takes.size(); ++i) {
    const int n = static_cast<int>(takes[i].rows());
    if (n < h + longest) {
      ++table.skipped;
      continue;
    }
    ++table.takes;
    const int stride = options.windows == 0 ? std::max(1, options.all_stride) : 1;
    for (int start = h; start + longest <= n; start += stride) candidates.push_back({i, start});
  }
  if (candidates.empty())
    throw InputError("takes", "no take has the " + std::to_string(h + longest) + " frames one window needs (" +
                                  std::to_string(h) + " of history, " + std::to_string(longest) + " ahead)");
  std::vector<Window> windows = candidates;
  if (options.windows > 0) {
    std::mt19937_64 rng(options.seed);
    std::uniform_int_distribution<std::size_t> pick(0, candidates.size() - 1);
    windows.clear();
    for (int w = 0; w < options.windows; ++w) windows.push_back(candidates[pick(rng)]);
  }
  table.windows = windows.size();

  const std::vector<int> joints = skeleton.moving_joints();
  const double mm = kinematics::millimetres_per_unit(skeleton.length_unit);
  for (const NamedPredictor& predictor : predictors) {
    MethodErrors method{predictor.name, {}};
    for (std::size_t k = 0; k < ahead.size(); ++k) method.horizons.push_back({options.horizons_ms[k], ahead[k], 0, 0, 0});
    for (const Window& w : windows) {
      const PoseSequence& take = takes[w.take];
      const PoseSequence history = take.middleRows(w.start - h, h);
      const PoseSequence predicted = predictor.predict(history, longest);
      if (predicted.rows() < longest || predicted.cols() != take.cols())
        throw std::invalid_argument("predictor " + predictor.name + " returned " + std::to_string(predicted.rows()) +
                                    " x " + std::to_string(predicted.cols()) + " poses");
      for (std::size_t k = 0; k < ahead.size(); ++k) {
        const int f = ahead[k] - 1;
        const Errors e = frame_errors(skeleton, joints, mm, predicted.row(f).transpose(), take.row(w.start + f).transpose());
        method.horizons[k].mpjpe_mm += e.world / windows.size();
        method.horizons[k].root_relative_mpjpe_mm += e.relative / windows.size();
        method.horizons[k].euler_rad += e.euler / windows.size();
      }
    }
    table.methods.push_back(std::move(method));
  }
  return table;
}

std::string format_markdown(const TakeEvalTable& table) {
  std::string out;
  auto cell = [](const char* f, double v) {
    char text[32];
    std::snprintf(text, sizeof text, f, v);
    return std::string(text);
  };
  std::string horizons;
  for (const HorizonErrors& e : table.methods.front().horizons)
    horizons += (horizons.empty() ? "" : " / ") + cell("%.0f", e.frames * table.frame_time_s * 1000.0);
  out += "| method | MPJPE (mm), " + horizons + " ms | root-relative MPJPE (mm) | Euler error (rad) |\n";
  out += "|---|---|---|---|\n";
  for (const MethodErrors& m : table.methods) {
    std::string world, relative, euler;
    for (const HorizonErrors& e : m.horizons) {
      world += (world.empty() ? "" : " ") + cell("%.1f", e.mpjpe_mm);
      relative += (relative.empty() ? "" : " ") + cell("%.1f", e.root_relative_mpjpe_mm);
      euler += (euler.empty() ? "" : " ") + cell("%.3f", e.euler_rad);
    }
    out += "| " + m.method + " | " + world + " | " + relative + " | " + euler + " |\n";
  }
  return out;
}

std::string to_json(const TakeEvalTable& table) {
  nlohmann::json j;
  j["takes"] = table.takes;
  j["takes_too_short"] = table.skipped;
  j["windows"] = table.windows;
  j["frame_time_s"] = table.frame_time_s;
  j["methods"] = nlohmann::json::array();
  for (const MethodErrors& m : table.methods) {
    nlohmann::json method{{"method", m.method}};
    for (const HorizonErrors& e : m.horizons) {
      const std::string key = ms_key(e.horizon_ms);
      method["mpjpe_mm"][key] = e.mpjpe_mm;
      method["root_relative_mpjpe_mm"][key] = e.root_relative_mpjpe_mm;
      method["euler_rad"][key] = e.euler_rad;
      method["frames_ahead"][key] = e.frames;
    }
    j["methods"].push_back(std::move(method));
  }
  return j.dump(2);
}

}  // namespace stylecast::eval
