// stylecast eval style: does a model's generation follow the demonstration? (PROTOCOLS.md §2)
//
// For initial clips from test takes and demonstrations from test takes of every style, the
// model generates the next frames under each demonstration. Reported, in millimetres after
// forward kinematics, body poses relative to the hips and the clip's own heading (so that the
// numbers measure the body's motion, not where it walks):
//   spread     mean pairwise distance between the style statistics (per-joint mean and spread
//              of the body positions over the clip) of the generations of one initial clip
//              under demonstrations of different styles (0 = the demonstration is ignored);
//   real       the same between the demonstrations themselves (the spread of real styles);
//   accuracy   how often a generation's statistics are nearest its own demonstration's among
//              all demonstrations (chance 1 / styles), and the same for the no-demo prediction
//              (the no-imitation baseline);
//   frame-by-frame distance between the generations (mm), for scale.
// Style labels come from file names and are used here only, never in training.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/motion_model.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;
using kinematics::PoseSequence;

double unit_to_mm(const std::string& unit) {
  if (unit == "mm") return 1.0;
  if (unit == "cm") return 10.0;
  if (unit == "m") return 1000.0;
  throw std::invalid_argument("unknown length unit " + unit);
}

/// Joint positions (mm) relative to the translation joint, in the heading frame of frame 0.
std::vector<kinematics::JointPositions> body_positions(const kinematics::Skeleton& skel, const PoseSequence& poses) {
  const PoseSequence canon = kinematics::canonicalise(skel, poses, kinematics::canonical_frame(skel, poses.row(0)));
  const double mm = unit_to_mm(skel.length_unit);
  std::vector<kinematics::JointPositions> out;
  for (Eigen::Index f = 0; f < canon.rows(); ++f) {
    kinematics::JointPositions p = kinematics::forward_kinematics(skel, canon.row(f).transpose());
    const Eigen::RowVector3d root = p.row(skel.translation_joint);
    for (Eigen::Index j = 0; j < p.rows(); ++j) p.row(j) -= root;
    out.push_back(p * mm);
  }
  return out;
}

double distance_mm(const std::vector<kinematics::JointPositions>& a, const std::vector<kinematics::JointPositions>& b) {
  const std::size_t n = std::min(a.size(), b.size());
  double sum = 0;
  long count = 0;
  for (std::size_t f = 0; f < n; ++f)
    for (Eigen::Index j = 0; j < a[f].rows(); ++j) {
      sum += (a[f].row(j) - b[f].row(j)).norm();
      ++count;
    }
  return count ? sum / count : 0.0;
}

/// Style statistics of a clip: per-joint mean and standard deviation of the body positions
/// over its frames (mm), scaled by 1/sqrt(joints) so distances read as mm per joint.
Eigen::VectorXd style_statistics(const std::vector<kinematics::JointPositions>& seq) {
  const Eigen::Index J = seq.front().rows();
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(3 * J), sq = Eigen::VectorXd::Zero(3 * J);
  for (const auto& p : seq) {
    const Eigen::Map<const Eigen::VectorXd> v(p.data(), 3 * J);
    mean += v;
    sq += v.cwiseAbs2();
  }
  mean /= static_cast<double>(seq.size());
  const Eigen::VectorXd sd = (sq / static_cast<double>(seq.size()) - mean.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
  Eigen::VectorXd out(6 * J);
  out << mean, sd;
  return out / std::sqrt(static_cast<double>(J));
}

double mean_pairwise_stats(const std::vector<Eigen::VectorXd>& stats) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < stats.size(); ++i)
    for (std::size_t j = i + 1; j < stats.size(); ++j, ++n) sum += (stats[i] - stats[j]).norm();
  return n ? sum / n : 0.0;
}

std::size_t nearest(const Eigen::VectorXd& x, const std::vector<Eigen::VectorXd>& candidates) {
  std::size_t best = 0;
  for (std::size_t i = 1; i < candidates.size(); ++i)
    if ((x - candidates[i]).norm() < (x - candidates[best]).norm()) best = i;
  return best;
}

double mean_pairwise(const std::vector<std::vector<kinematics::JointPositions>>& seqs) {
  double sum = 0;
  int n = 0;
  for (std::size_t i = 0; i < seqs.size(); ++i)
    for (std::size_t j = i + 1; j < seqs.size(); ++j) {
      sum += distance_mm(seqs[i], seqs[j]);
      ++n;
    }
  return n ? sum / n : 0.0;
}

struct StyleEvalOptions {
  std::string data_dir;
  std::vector<std::string> model_dirs;
  std::string content = "walk";
  int contexts_per_style = 1;
  int frames = 60;
  std::string json_path;
};

void run_style_eval(const StyleEvalOptions& opt) {
  const auto split = data::split_takes(data::list_takes(opt.data_dir));
  // Test takes of the chosen content, by style.
  std::map<std::string, std::vector<data::Take>> by_style;
  for (const auto& t : split.test)
    if (t.label("content") == opt.content) by_style[t.label("style")].push_back(t);
  if (by_style.size() < 2) throw InputError(opt.data_dir, "fewer than two styles among the test takes of " + opt.content);

  nlohmann::json report{{"content", opt.content}, {"frames", opt.frames}, {"models", nlohmann::json::array()}};
  for (const auto& model_dir : opt.model_dirs) {
    const auto model = model::MotionModel::load(model_dir);
    const auto& cfg = model.info().config;
    const auto& skel = model.info().skeleton;
    // One demonstration per style (its first test take), contexts from the other takes.
    std::vector<std::string> styles;
    std::vector<PoseSequence> demos;
    std::vector<std::vector<kinematics::JointPositions>> demo_body;
    std::vector<PoseSequence> contexts;
    for (const auto& [style, takes] : by_style) {
      const auto clip = data::load_take(takes.front());
      model.check_skeleton(clip.skeleton, takes.front().path.string());
      const int L = std::min<int>(cfg.demo_length, clip.frame_count());
      styles.push_back(style);
      demos.push_back(clip.poses.topRows(L));
      demo_body.push_back(body_positions(skel, clip.poses.topRows(std::min<int>(opt.frames, clip.frame_count()))));
      for (int i = 1; i <= opt.contexts_per_style && i < static_cast<int>(takes.size()); ++i) {
        const auto ctx = data::load_take(takes[i]);
        if (ctx.frame_count() >= cfg.history) contexts.push_back(ctx.poses.topRows(cfg.history));
      }
    }
    if (contexts.empty()) throw InputError(opt.data_dir, "no test takes left for initial clips");
    std::vector<Eigen::VectorXf> bs;
    for (const auto& d : demos) bs.push_back(model.encode_behavior(d));

    std::vector<Eigen::VectorXd> demo_stats;
    for (const auto& d : demo_body) demo_stats.push_back(style_statistics(d));
    double spread = 0, frame_spread = 0, to_prediction = 0;
    int hits = 0, baseline_hits = 0, trials = 0;
    for (const auto& ctx : contexts) {
      std::vector<std::vector<kinematics::JointPositions>> gens;
      std::vector<Eigen::VectorXd> gen_stats;
      for (const auto& b : bs) {
        gens.push_back(body_positions(skel, model.rollout(ctx, b, opt.frames)));
        gen_stats.push_back(style_statistics(gens.back()));
      }
      spread += mean_pairwise_stats(gen_stats);
      frame_spread += mean_pairwise(gens);
      const auto pred = body_positions(skel, model.predict(ctx, opt.frames));
      const std::size_t pred_nearest = nearest(style_statistics(pred), demo_stats);
      for (std::size_t s = 0; s < gens.size(); ++s, ++trials) {
        to_prediction += (gen_stats[s] - style_statistics(pred)).norm() / gens.size();
        hits += nearest(gen_stats[s], demo_stats) == s;
        baseline_hits += pred_nearest == s;
      }
    }
    spread /= contexts.size();
    frame_spread /= contexts.size();
    to_prediction /= contexts.size();
    const double real = mean_pairwise_stats(demo_stats);
    double latent_spread = 0;
    int pairs = 0;
    for (std::size_t i = 0; i < bs.size(); ++i)
      for (std::size_t j = i + 1; j < bs.size(); ++j, ++pairs) latent_spread += (bs[i] - bs[j]).norm();
    latent_spread /= std::max(1, pairs);
    const double accuracy = static_cast<double>(hits) / trials, baseline = static_cast<double>(baseline_hits) / trials;

    char line[640];
    std::snprintf(line, sizeof line,
                  "%s: %zu contexts x %zu styles, %d frames: style-statistic spread %.1f mm (real styles %.1f mm, "
                  "ratio %.2f); nearest-demo accuracy %.2f (no-demo prediction %.2f, chance %.2f); frame-by-frame "
                  "spread %.1f mm; statistic distance to the no-demo prediction %.1f mm; mean latent distance %.2f\n",
                  model_dir.c_str(), contexts.size(), styles.size(), opt.frames, spread, real, spread / real, accuracy,
                  baseline, 1.0 / styles.size(), frame_spread, to_prediction, latent_spread);
    std::cout << line;
    report["models"].push_back({{"model", model_dir},
                                {"contexts", contexts.size()},
                                {"styles", styles},
                                {"statistic_spread_mm", spread},
                                {"real_statistic_spread_mm", real},
                                {"nearest_demo_accuracy", accuracy},
                                {"no_demo_accuracy", baseline},
                                {"frame_spread_mm", frame_spread},
                                {"statistic_distance_to_prediction_mm", to_prediction},
                                {"latent_distance", latent_spread}});
  }
  if (!opt.json_path.empty()) {
    std::FILE* f = std::fopen(opt.json_path.c_str(), "wb");
    const std::string text = report.dump(2) + "\n";
    if (!f || std::fwrite(text.data(), 1, text.size(), f) != text.size() || std::fclose(f) != 0)
      throw InputError(opt.json_path, "cannot write the JSON report");
  }
}

}  // namespace

void add_style_eval_commands(CLI::App& app) {
  CLI::App* eval = app.get_subcommand("eval");  // added by add_eval_commands
  auto opt = std::make_shared<StyleEvalOptions>();
  CLI::App* cmd = eval->add_subcommand(
      "style",
      "Style sensitivity of one-shot generation (PROTOCOLS.md §2) on a BVH directory's test split: for\n"
      "initial clips of every style, generate under a demonstration of each style and report the spread\n"
      "of the generations (mm, body relative to the hips, after FK) against the spread of the real styles.\n"
      "Give several --model to compare (e.g. the lambda = 0 ablation). Exit codes: 0 done, 1 bad input.");
  cmd->add_option("--data", opt->data_dir, "BVH directory, e.g. ../shared/data/bandai2")->required();
  cmd->add_option("--model", opt->model_dirs, "Model directory (repeatable)")->required();
  cmd->add_option("--content", opt->content, "Content label of the takes used (default walk)");
  cmd->add_option("--contexts-per-style", opt->contexts_per_style, "Initial clips per style (default 1)");
  cmd->add_option("--frames", opt->frames, "Frames to generate (default 60: 2 s at 30 fps)");
  cmd->add_option("--json", opt->json_path, "Also write the numbers as JSON to FILE");
  cmd->callback([opt] {
    model::set_inference_threads(1);
    run_style_eval(*opt);
  });
}

}  // namespace stylecast::tools
