// stylecast eval style: prediction per style and one-shot styled generation judged by the style
// classifier (PROTOCOLS.md §2), on the test split of a BVH directory (../shared/data/bandai2).
//
//   ceiling      the classifier on real test clips (confusion matrix)
//   prediction   1 s of history -> 1 s: MPJPE (mm, FK, world frame) at 100/200/500/1000 ms per
//                style, for the model, the lambda = 0 model and zero-velocity
//   generation   initial frames of a test take of style A, a demonstration from a test take of
//                style B != A (same content), 2 s generated: how often the classifier names B
//                (7 x 7 confusion matrix, rows = demonstrated style), against generating with b
//                from the initial frames (no imitation) and against the lambda = 0 model
//   unseen       the same with the model trained without the held-out styles, B held out
//   naturalness  foot skating (mm a frame while a foot is down), mean joint speed and
//                acceleration against real clips of the demonstrated style: the classifier
//                must not be fooled by motion no real person makes
// Style labels come from file names and are used here only, never in training a generator.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/eval/h36m_eval.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/model/foot_contact.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/render/stick_figure.hpp"
#include "stylecast/model/style_classifier.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
using kinematics::PoseSequence;

struct StyleEvalOptions {
  std::string data_dir, model_dir, classifier_dir, lambda0_dir, unseen_dir;
  std::vector<std::string> unseen_styles = {"elderly", "feminine"};
  std::string split = "test";  // "train": settings are tuned there, never on the test takes
  int initial_frames = 30;  // 1 s at 30 fps
  int frames = 60;          // 2 s generated
  int trials = 4;           // per ordered style pair (A, B)
  int prediction_stride = 15;
  std::uint64_t seed = 7;
  std::string json_path, plot_path;
  // Test-time adaptation to each demonstration (--adapt-*). No time budget by default: the
  // figures must not depend on how fast or loaded the machine is (the time is reported).
  model::AdaptOptions adapt = [] {
    model::AdaptOptions o;
    o.max_seconds = 0;
    return o;
  }();
  bool ablation = false;      // every adaptation scope, on the unseen styles
  double plant_feet_mm = -1;  // >= 0: every model's ModelConfig::foot_planting_mm (else its own)
};

// ---------------------------------------------------------------------------------------
// Naturalness: foot skating and joint-speed statistics

struct Naturalness {
  double skate_mm = 0;     // horizontal foot travel per frame while in contact
  double speed_mm = 0;     // mean joint speed (mm a frame), body relative to the root
  double accel_mm = 0;     // mean joint acceleration magnitude (mm a frame^2), body relative to the root
  double root_speed_mm = 0;
  long frames = 0;
  void add(const Naturalness& o) {
    const double w = frames + o.frames;
    if (w == 0) return;
    auto mix = [&](double a, double b) { return (a * frames + b * o.frames) / w; };
    skate_mm = mix(skate_mm, o.skate_mm);
    speed_mm = mix(speed_mm, o.speed_mm);
    accel_mm = mix(accel_mm, o.accel_mm);
    root_speed_mm = mix(root_speed_mm, o.root_speed_mm);
    frames += o.frames;
  }
};

class NaturalnessMeter {
 public:
  /// Foot joints by name ("foot", "toe"); contact heights from real clips (see calibrate).
  explicit NaturalnessMeter(const kinematics::Skeleton& s)
      : skel_(s), mm_(kinematics::millimetres_per_unit(s.length_unit)), feet_(model::foot_joints(s)) {}
  /// A foot is down when its height is within 3 cm of its 5th percentile over real clips.
  void calibrate(const std::vector<PoseSequence>& real) {
    std::vector<std::vector<double>> heights(feet_.size());
    for (const auto& clip : real)
      for (Eigen::Index f = 0; f < clip.rows(); ++f) {
        const auto p = kinematics::forward_kinematics(skel_, clip.row(f).transpose());
        for (std::size_t k = 0; k < feet_.size(); ++k) heights[k].push_back(p(feet_[k], skel_.up_axis));
      }
    contact_.clear();
    for (auto& h : heights) {
      if (h.empty()) {
        contact_.push_back(-INFINITY);
        continue;
      }
      std::nth_element(h.begin(), h.begin() + h.size() / 20, h.end());
      contact_.push_back(h[h.size() / 20] + 30.0 / mm_);
    }
  }
  Naturalness measure(const PoseSequence& clip) const {
    Naturalness n;
    if (clip.rows() < 3) return n;
    std::vector<kinematics::JointPositions> p;
    for (Eigen::Index f = 0; f < clip.rows(); ++f) p.push_back(kinematics::forward_kinematics(skel_, clip.row(f).transpose()));
    const int up = skel_.up_axis, root = skel_.translation_joint, J = skel_.joint_count();
    double skate = 0, speed = 0, accel = 0, root_speed = 0;
    long contacts = 0;
    for (std::size_t f = 1; f < p.size(); ++f) {
      for (std::size_t k = 0; k < feet_.size(); ++k) {
        const int j = feet_[k];
        if (p[f](j, up) < contact_[k] && p[f - 1](j, up) < contact_[k]) {
          Eigen::RowVector3d d = p[f].row(j) - p[f - 1].row(j);
          d[up] = 0;
          skate += d.norm() * mm_;
          ++contacts;
        }
      }
      root_speed += (p[f].row(root) - p[f - 1].row(root)).norm() * mm_;
      for (int j = 0; j < J; ++j) {
        const Eigen::RowVector3d v = (p[f].row(j) - p[f].row(root)) - (p[f - 1].row(j) - p[f - 1].row(root));
        speed += v.norm() * mm_ / J;
        if (f >= 2) {
          const Eigen::RowVector3d v0 = (p[f - 1].row(j) - p[f - 1].row(root)) - (p[f - 2].row(j) - p[f - 2].row(root));
          accel += (v - v0).norm() * mm_ / J;
        }
      }
    }
    const double F = static_cast<double>(p.size() - 1);
    n.skate_mm = contacts ? skate / contacts : 0.0;
    n.speed_mm = speed / F;
    n.accel_mm = accel / std::max(1.0, F - 1);
    n.root_speed_mm = root_speed / F;
    n.frames = static_cast<long>(F);
    return n;
  }

 private:
  const kinematics::Skeleton& skel_;
  double mm_;
  std::vector<int> feet_;
  std::vector<double> contact_;
};

json naturalness_json(const Naturalness& n, const Naturalness& real) {
  return {{"foot_skate_mm_per_frame", n.skate_mm},
          {"joint_speed_mm_per_frame", n.speed_mm},
          {"joint_accel_mm_per_frame2", n.accel_mm},
          {"root_speed_mm_per_frame", n.root_speed_mm},
          {"joint_speed_ratio_to_real", real.speed_mm > 0 ? n.speed_mm / real.speed_mm : 0.0},
          {"joint_accel_ratio_to_real", real.accel_mm > 0 ? n.accel_mm / real.accel_mm : 0.0}};
}

json confusion_json(const model::ConfusionMatrix& cm) {
  json rows = json::array();
  for (Eigen::Index r = 0; r < cm.counts.rows(); ++r) {
    std::vector<int> row(cm.counts.cols());
    for (Eigen::Index c = 0; c < cm.counts.cols(); ++c) row[c] = cm.counts(r, c);
    rows.push_back(row);
  }
  return {{"labels", cm.labels}, {"rows_true_cols_predicted", rows}, {"accuracy", cm.accuracy()}, {"mean_recall", cm.mean_recall()}};
}

void print_confusion(const std::string& title, const model::ConfusionMatrix& cm, const char* columns = "classifier") {
  std::printf("%s (rows: true/demonstrated style, columns: %s)\n%12s", title.c_str(), columns, "");
  for (const auto& l : cm.labels) std::printf(" %9.9s", l.c_str());
  std::printf("   recall\n");
  for (Eigen::Index r = 0; r < cm.counts.rows(); ++r) {
    const double row = cm.counts.row(r).sum();
    if (row == 0) continue;
    std::printf("%12s", cm.labels[r].c_str());
    for (Eigen::Index c = 0; c < cm.counts.cols(); ++c) std::printf(" %9d", cm.counts(r, c));
    std::printf("   %6.2f\n", cm.counts(r, r) / row);
  }
  std::printf("accuracy %.3f (mean recall %.3f) over %d clips\n\n", cm.accuracy(), cm.mean_recall(), cm.counts.sum());
}

// ---------------------------------------------------------------------------------------
// Test data

struct TestTakes {
  std::vector<data::Take> all;
  std::map<std::string, std::map<std::string, std::vector<data::Take>>> by_style_content;  // style -> content -> takes
  std::map<std::string, PoseSequence> poses;  // by file name (loaded once)
  const PoseSequence& load(const data::Take& t) {
    auto it = poses.find(t.file_name);
    if (it == poses.end()) it = poses.emplace(t.file_name, data::load_take(t).poses).first;
    return it->second;
  }
};

// ---------------------------------------------------------------------------------------
// Prediction per style

constexpr int kPredictionHorizons[] = {3, 6, 15, 30};  // frames at 30 fps: 100, 200, 500, 1000 ms

struct PredictionCurves {
  std::map<std::string, std::vector<double>> sum;  // style -> per-frame MPJPE sum
  std::map<std::string, long> windows;
  std::vector<double> overall() const {
    std::vector<double> out;
    long n = 0;
    for (const auto& [style, s] : sum) {
      if (out.empty()) out.assign(s.size(), 0.0);
      for (std::size_t k = 0; k < s.size(); ++k) out[k] += s[k];
      n += windows.at(style);
    }
    for (auto& v : out) v /= std::max(1L, n);
    return out;
  }
};

/// MPJPE of `predict` over windows of every test take: history `history` frames, future `future`.
template <typename Predict>
PredictionCurves prediction_curves(TestTakes& tt, const kinematics::Skeleton& skel, int history, int future,
                                   int stride, Predict&& predict) {
  PredictionCurves c;
  for (const auto& take : tt.all) {
    const PoseSequence& poses = tt.load(take);
    const std::string style = take.label("style");
    auto& sum = c.sum[style];
    if (sum.empty()) sum.assign(future, 0.0);
    for (Eigen::Index s = 0; s + history + future <= poses.rows(); s += stride) {
      const PoseSequence pred = predict(PoseSequence(poses.middleRows(s, history)), future);
      for (int k = 0; k < future; ++k) sum[k] += eval::mpjpe(skel, pred.row(k).transpose(), poses.row(s + history + k).transpose());
      ++c.windows[style];
    }
  }
  return c;
}

json prediction_json(const PredictionCurves& c) {
  json per_style = json::object();
  for (const auto& [style, s] : c.sum) {
    std::vector<double> at;
    for (int h : kPredictionHorizons) at.push_back(s[h - 1] / std::max(1L, c.windows.at(style)));
    per_style[style] = at;
  }
  std::vector<double> mean;
  const auto all = c.overall();
  for (int h : kPredictionHorizons) mean.push_back(all[h - 1]);
  long n = 0;
  for (const auto& [s, w] : c.windows) n += w;
  return {{"horizons_ms", {100, 200, 500, 1000}}, {"per_style_mm", per_style}, {"mean_mm", mean}, {"windows", n}};
}

// ---------------------------------------------------------------------------------------
// One-shot generation trials

struct Trial {
  std::string a, b;     // initial style, demonstrated style
  std::string content;  // shared by both takes
  std::string demo_take;  // file name of the demonstration's take (the judge's reference avoids it)
  PoseSequence initial, demo;
};

std::vector<Trial> make_trials(TestTakes& tt, const std::vector<std::string>& demo_styles,
                               const std::vector<std::string>& all_styles, int trials, int initial_frames,
                               int demo_frames, std::mt19937_64& rng) {
  std::vector<Trial> out;
  auto pick = [&](const std::vector<data::Take>& v) -> const data::Take& {
    return v[std::uniform_int_distribution<std::size_t>(0, v.size() - 1)(rng)];
  };
  auto clip = [&](const PoseSequence& p, int n) {
    const int s = std::uniform_int_distribution<int>(0, static_cast<int>(p.rows()) - n)(rng);
    return PoseSequence(p.middleRows(s, n));
  };
  for (const auto& b : demo_styles)
    for (const auto& a : all_styles) {
      if (a == b) continue;
      std::vector<std::string> contents;
      for (const auto& [content, takes] : tt.by_style_content[a])
        if (tt.by_style_content[b].count(content)) contents.push_back(content);
      if (contents.empty()) continue;
      for (int t = 0; t < trials; ++t) {
        const auto& content = contents[std::uniform_int_distribution<std::size_t>(0, contents.size() - 1)(rng)];
        const PoseSequence& init = tt.load(pick(tt.by_style_content[a][content]));
        const data::Take& demo_take = pick(tt.by_style_content[b][content]);
        const PoseSequence& demo = tt.load(demo_take);
        if (init.rows() < initial_frames || demo.rows() < demo_frames) continue;
        out.push_back({a, b, content, demo_take.file_name, clip(init, initial_frames), clip(demo, demo_frames)});
      }
    }
  return out;
}

struct GenerationScore {
  model::ConfusionMatrix cm;
  model::ConfusionMatrix judge_cm;  // the same trials as the position-statistic judge names them
  Naturalness natural;
  int nearer_demo = 0, trials = 0;  // style statistic nearer the demo's than the initial clip's
  int nearer_than_baseline = 0, baseline_trials = 0;  // nearer style B than generation without a demo
  std::vector<Eigen::VectorXd> judge_statistics;      // per trial, for the next method's comparison
  double adapt_seconds = 0;  // total adaptation wall time over the trials
  int adapted = 0;
};

/// Joint positions (mm) relative to the translation joint, in the heading frame of frame 0.
std::vector<kinematics::JointPositions> body_positions(const kinematics::Skeleton& skel, const PoseSequence& poses) {
  const PoseSequence canon = kinematics::canonicalise(skel, poses, kinematics::canonical_frame(skel, poses.row(0)));
  const double mm = kinematics::millimetres_per_unit(skel.length_unit);
  std::vector<kinematics::JointPositions> out;
  for (Eigen::Index f = 0; f < canon.rows(); ++f) {
    kinematics::JointPositions p = kinematics::forward_kinematics(skel, canon.row(f).transpose());
    const Eigen::RowVector3d root = p.row(skel.translation_joint);
    for (Eigen::Index j = 0; j < p.rows(); ++j) p.row(j) -= root;
    out.push_back(p * mm);
  }
  return out;
}

/// Statistics of a clip's body positions (mm): per joint the mean and spread over time, and,
/// `with_speed`, the mean speed (mm a frame).
Eigen::VectorXd position_statistics(const kinematics::Skeleton& skel, const PoseSequence& poses, bool with_speed) {
  const auto seq = body_positions(skel, poses);
  const Eigen::Index J = seq.front().rows();
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(3 * J), sq = Eigen::VectorXd::Zero(3 * J), speed = Eigen::VectorXd::Zero(J);
  for (std::size_t f = 0; f < seq.size(); ++f) {
    const Eigen::Map<const Eigen::VectorXd> v(seq[f].data(), 3 * J);
    mean += v;
    sq += v.cwiseAbs2();
    if (with_speed && f > 0) speed += (seq[f] - seq[f - 1]).rowwise().norm();
  }
  const double n = static_cast<double>(seq.size());
  mean /= n;
  const Eigen::VectorXd sd = (sq / n - mean.cwiseAbs2()).cwiseMax(0.0).cwiseSqrt();
  Eigen::VectorXd out((with_speed ? 7 : 6) * J);
  if (with_speed)
    out << mean, sd, speed / std::max(1.0, n - 1);
  else
    out << mean, sd;
  return out;
}

/// Style statistics of a clip ("nearer the demo"): per-joint mean and spread of the body positions.
Eigen::VectorXd style_statistics(const kinematics::Skeleton& skel, const PoseSequence& poses) {
  return position_statistics(skel, poses, false);
}

// ---------------------------------------------------------------------------------------
// The position-statistic judge: shares nothing with the classifier or any training loss.
// A clip's statistic is, per joint, the mean and spread of its position relative to the hips in
// the heading frame of its first frame, and its mean speed (mm a frame); features are scaled by
// a clip's spread about its style and content (below). The reference of style s is the mean statistic of the
// test takes of s with the trial's content, never the demonstration's own take.

class StyleJudge {
 public:
  /// Per test take, the mean statistic of its `frames`-frame clips every frames/2 frames.
  StyleJudge(TestTakes& tt, const kinematics::Skeleton& skel, int frames) : skel_(skel) {
    std::vector<std::vector<Eigen::VectorXd>> clips;  // per reference take
    for (const auto& t : tt.all) {
      const PoseSequence& p = tt.load(t);
      if (p.rows() < frames) continue;
      clips.emplace_back();
      Eigen::VectorXd sum;
      for (Eigen::Index s = 0; s + frames <= p.rows(); s += std::max(1, frames / 2)) {
        clips.back().push_back(position_statistics(skel, p.middleRows(s, frames), true));
        sum = clips.back().size() == 1 ? clips.back().back() : Eigen::VectorXd(sum + clips.back().back());
      }
      takes_.push_back({t.label("style"), t.label("content"), t.file_name, sum / static_cast<double>(clips.back().size())});
    }
    if (takes_.empty()) throw std::invalid_argument("judge: no test take is long enough");
    // Each feature is scaled by how far one clip's value strays from the mean over the takes of
    // its style and content: the noise a judged clip carries. (Scaling by the spread over all
    // takes instead weighed features that vary within a style as much as ones that separate
    // styles: on copied real demonstrations of the training takes, 0.88 against 0.95 of 504.)
    std::map<std::pair<std::string, std::string>, std::pair<Eigen::VectorXd, int>> group;
    for (const auto& r : takes_) {
      auto& [sum, n] = group[{r.style, r.content}];
      sum = n++ == 0 ? r.statistic : Eigen::VectorXd(sum + r.statistic);
    }
    Eigen::VectorXd var = Eigen::VectorXd::Zero(takes_.front().statistic.size());
    long n = 0;
    for (std::size_t i = 0; i < takes_.size(); ++i) {
      const auto& [sum, count] = group.at({takes_[i].style, takes_[i].content});
      const Eigen::VectorXd mean = sum / count;
      for (const auto& c : clips[i]) var += (c - mean).cwiseAbs2(), ++n;
    }
    scale_ = (var / static_cast<double>(n)).cwiseSqrt().cwiseMax(1e-3);
  }
  Eigen::VectorXd statistic(const PoseSequence& clip) const { return position_statistics(skel_, clip, true); }
  /// Scaled distance of `stat` to the reference of `style` for a trial (content, demo take).
  double distance(const Eigen::VectorXd& stat, const std::string& style, const Trial& t) const {
    Eigen::VectorXd sum;
    int n = 0;
    for (int pass = 0; pass < 2 && n == 0; ++pass)  // other contents only when the content has no other take
      for (const auto& r : takes_)
        if (r.style == style && r.file != t.demo_take && (pass == 1 || r.content == t.content)) {
          sum = n == 0 ? r.statistic : Eigen::VectorXd(sum + r.statistic);
          ++n;
        }
    if (n == 0) return INFINITY;
    return ((stat - sum / n).cwiseQuotient(scale_)).norm();
  }
  std::string nearest(const Eigen::VectorXd& stat, const std::vector<std::string>& styles, const Trial& t) const {
    std::string best;
    double bd = INFINITY;
    for (const auto& s : styles)
      if (const double d = distance(stat, s, t); d < bd) bd = d, best = s;
    return best;
  }

 private:
  struct Reference {
    std::string style, content, file;
    Eigen::VectorXd statistic;
  };
  const kinematics::Skeleton& skel_;
  std::vector<Reference> takes_;
  Eigen::VectorXd scale_;
};

template <typename Generate>
GenerationScore score_generation(const std::vector<Trial>& trials, const model::StyleClassifier& cls,
                                 const NaturalnessMeter& meter, const kinematics::Skeleton& skel, const StyleJudge& judge,
                                 const std::vector<std::string>& styles, const GenerationScore* baseline,
                                 Generate&& generate) {
  GenerationScore g;
  g.cm.labels = cls.labels();
  const int n = static_cast<int>(g.cm.labels.size());
  g.cm.counts = Eigen::MatrixXi::Zero(n, n);
  g.judge_cm = g.cm;
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const Trial& t = trials[i];
    const PoseSequence gen = generate(t, g);
    const auto it = std::find(g.cm.labels.begin(), g.cm.labels.end(), t.b);
    if (it == g.cm.labels.end()) throw InputError(t.b, "style not known to the classifier");
    const auto row = it - g.cm.labels.begin();
    ++g.cm.counts(row, cls.classify(gen));
    g.natural.add(meter.measure(gen));
    const Eigen::VectorXd s = style_statistics(skel, gen);
    g.nearer_demo += (s - style_statistics(skel, t.demo)).norm() < (s - style_statistics(skel, t.initial)).norm();
    const Eigen::VectorXd js = judge.statistic(gen);
    const std::string named = judge.nearest(js, styles, t);
    if (const auto col = std::find(g.cm.labels.begin(), g.cm.labels.end(), named); col != g.cm.labels.end())
      ++g.judge_cm.counts(row, col - g.cm.labels.begin());
    if (baseline && i < baseline->judge_statistics.size()) {
      g.nearer_than_baseline += judge.distance(js, t.b, t) < judge.distance(baseline->judge_statistics[i], t.b, t);
      ++g.baseline_trials;
    }
    g.judge_statistics.push_back(js);
    ++g.trials;
  }
  return g;
}

double fraction(int n, int of) { return of ? static_cast<double>(n) / of : 0.0; }

json generation_json(const GenerationScore& g, const Naturalness& real) {
  json j{{"accuracy", g.cm.accuracy()},
         {"trials", g.trials},
         {"confusion", confusion_json(g.cm)},
         {"statistic_nearer_demo_than_initial", fraction(g.nearer_demo, g.trials)},
         {"judge_accuracy", g.judge_cm.accuracy()},
         {"judge_confusion", confusion_json(g.judge_cm)},
         {"naturalness", naturalness_json(g.natural, real)}};
  if (g.baseline_trials) j["judge_nearer_than_without_demo"] = fraction(g.nearer_than_baseline, g.baseline_trials);
  if (g.adapted) j["adapt_seconds_mean"] = g.adapt_seconds / g.adapted;
  return j;
}

void print_generation(const std::string& name, const GenerationScore& g, const Naturalness& real) {
  char nearer[16] = "  -  ";
  if (g.baseline_trials) std::snprintf(nearer, sizeof nearer, "%.3f", fraction(g.nearer_than_baseline, g.baseline_trials));
  std::printf("%-48s classifier %.3f  judge %.3f  nearer than no demo %s  (%3d trials); foot skate %.2f mm/frame, "
              "joint speed x%.2f, accel x%.2f of real",
              name.c_str(), g.cm.accuracy(), g.judge_cm.accuracy(), nearer, g.trials, g.natural.skate_mm, real.speed_mm > 0 ? g.natural.speed_mm / real.speed_mm : 0.0,
              real.accel_mm > 0 ? g.natural.accel_mm / real.accel_mm : 0.0);
  if (g.adapted) std::printf("; adapting %.2f s a demo", g.adapt_seconds / g.adapted);
  std::printf("\n");
  std::fflush(stdout);
}

void run_style_eval(const StyleEvalOptions& opt) {
  const auto cls = model::StyleClassifier::load(opt.classifier_dir);
  auto model = model::MotionModel::load(opt.model_dir);
  std::optional<model::MotionModel> lambda0, unseen;
  if (!opt.lambda0_dir.empty()) lambda0.emplace(model::MotionModel::load(opt.lambda0_dir));
  if (!opt.unseen_dir.empty()) unseen.emplace(model::MotionModel::load(opt.unseen_dir));
  if (opt.plant_feet_mm >= 0)
    for (model::MotionModel* m : {&model, lambda0 ? &*lambda0 : nullptr, unseen ? &*unseen : nullptr})
      if (m) m->set_foot_planting(opt.plant_feet_mm);
  const auto& skel = model.info().skeleton;
  if (model::skeleton_signature(cls.skeleton()) != model::skeleton_signature(skel))
    throw InputError(opt.classifier_dir, "the classifier's skeleton is not the model's");
  if (unseen) {  // the held-out styles must be the ones the unseen model never saw
    const std::string summary = unseen->info().training_json;
    for (const auto& s : opt.unseen_styles)
      if (summary.find("styles held out:") == std::string::npos || summary.find(" " + s) == std::string::npos)
        throw InputError(opt.unseen_dir, "its training summary does not say style '" + s + "' was held out");
  }

  TestTakes tt;
  {
    const data::TakeSplit split = data::split_takes(data::list_takes(opt.data_dir));
    tt.all = opt.split == "train" ? split.train : split.test;
  }
  for (const auto& t : tt.all) tt.by_style_content[t.label("style")][t.label("content")].push_back(t);
  if (tt.by_style_content.size() < 2) throw InputError(opt.data_dir, "fewer than two styles among the test takes");
  std::vector<std::string> styles;
  for (const auto& [s, c] : tt.by_style_content) styles.push_back(s);
  model.check_skeleton(data::load_take(tt.all.front()).skeleton, tt.all.front().path.string());
  json report{{"data", opt.data_dir},
              {"model", opt.model_dir},
              {"classifier", opt.classifier_dir},
              {"lambda0_model", opt.lambda0_dir},
              {"unseen_model", opt.unseen_dir},
              {"unseen_styles", opt.unseen_styles},
              {"split", opt.split},
              {"test_takes", tt.all.size()},
              {"initial_frames", opt.initial_frames},
              {"generated_frames", opt.frames},
              {"trials_per_pair", opt.trials},
              {"seed", opt.seed},
              {"foot_planting_mm", model.info().config.foot_planting_mm}};

  // Ceiling: the classifier on real test clips of the generation's length.
  const auto ceiling = model::evaluate_classifier(cls, tt.all, "style", cls.clip_frames() / 2);
  print_confusion("style classifier on real test clips of " + std::to_string(cls.clip_frames()) + " frames (the ceiling)", ceiling);
  report["classifier_ceiling"] = confusion_json(ceiling);

  // Prediction per style.
  const int history = model.info().config.history, future = 30;
  std::printf("prediction, 1 s (%d frames) of history -> 1 s, MPJPE (mm) at 100 / 200 / 500 / 1000 ms, windows every %d frames\n",
              history, opt.prediction_stride);
  std::vector<std::pair<std::string, PredictionCurves>> curves;
  curves.emplace_back("zero-velocity", prediction_curves(tt, skel, history, future, opt.prediction_stride,
                                                         [](const PoseSequence& h, int n) {
                                                           PoseSequence p(n, h.cols());
                                                           for (int k = 0; k < n; ++k) p.row(k) = h.row(h.rows() - 1);
                                                           return p;
                                                         }));
  auto model_curve = [&](const model::MotionModel& m) {
    return prediction_curves(tt, skel, history, future, opt.prediction_stride,
                             [&](const PoseSequence& h, int n) { return m.predict(h, n); });
  };
  curves.emplace_back(fs::path(opt.model_dir).filename().string(), model_curve(model));
  if (lambda0) curves.emplace_back(fs::path(opt.lambda0_dir).filename().string(), model_curve(*lambda0));
  if (unseen) curves.emplace_back(fs::path(opt.unseen_dir).filename().string(), model_curve(*unseen));
  std::printf("%-30s", "style");
  for (const auto& [name, c] : curves) std::printf(" | %-27.27s", name.c_str());
  std::printf("\n");
  for (const auto& s : styles) {
    std::printf("%-30s", s.c_str());
    for (const auto& [name, c] : curves) {
      std::printf(" |");
      for (int h : kPredictionHorizons) std::printf(" %6.1f", c.sum.at(s)[h - 1] / std::max(1L, c.windows.at(s)));
    }
    std::printf("\n");
  }
  std::printf("%-30s", "mean");
  for (const auto& [name, c] : curves) {
    std::printf(" |");
    const auto all = c.overall();
    for (int h : kPredictionHorizons) std::printf(" %6.1f", all[h - 1]);
  }
  std::printf("\n\n");
  json pred = json::object();
  for (const auto& [name, c] : curves) pred[name] = prediction_json(c);
  report["prediction"] = pred;

  // Naturalness of real motion, the reference level.
  NaturalnessMeter meter(skel);
  {
    std::vector<PoseSequence> real;
    for (const auto& t : tt.all) real.push_back(tt.load(t));
    meter.calibrate(real);
  }
  std::mt19937_64 rng(opt.seed);
  const int L = model.info().config.demo_length;
  const auto trials = make_trials(tt, styles, styles, opt.trials, opt.initial_frames, L, rng);
  // The reference level: the trials' real demonstrations, as long as a generation.
  Naturalness real;
  for (const auto& t : trials) real.add(meter.measure(t.demo.topRows(std::min<Eigen::Index>(t.demo.rows(), opt.frames))));
  report["real_naturalness"] = naturalness_json(real, real);
  std::printf("one-shot styled generation: %d frames of style A, a %d-frame demonstration of style B != A (same content), %d frames generated; %zu trials\n",
              opt.initial_frames, L, opt.frames, trials.size());
  std::printf("real demonstrations: foot skate %.2f mm/frame, joint speed %.2f mm/frame, accel %.2f mm/frame^2\n",
              real.skate_mm, real.speed_mm, real.accel_mm);
  const StyleJudge judge(tt, skel, opt.frames);
  const std::string model_name = fs::path(opt.model_dir).filename().string();
  auto with_demo = [&](const model::MotionModel& m) {
    return [&m, &opt](const Trial& t, GenerationScore&) { return m.generate(t.initial, t.demo, opt.frames); };
  };
  auto without_demo = [&](const model::MotionModel& m) {
    return [&m, &opt](const Trial& t, GenerationScore&) { return m.generate(t.initial, t.initial, opt.frames); };
  };
  auto adapted = [&](const model::MotionModel& m, const model::AdaptOptions& ao) {
    return [&m, ao, &opt](const Trial& t, GenerationScore& g) {
      const auto a = m.adapt(t.demo, ao);
      g.adapt_seconds += a.seconds;
      ++g.adapted;
      return a.model.rollout_with_demo(t.initial, a.b, opt.frames, &t.demo);
    };
  };
  // "Copy the demonstration, ignore the context": the judge's and the classifier's easy case.
  auto copy_demo = [&opt](const Trial& t, GenerationScore&) {
    return PoseSequence(t.demo.topRows(std::min<Eigen::Index>(t.demo.rows(), opt.frames)));
  };
  auto adapt_label = [](const model::AdaptOptions& ao) {
    return " + demo, adapted (" + ao.scope + ", " + std::to_string(ao.steps) + " steps)";
  };
  const bool adapting = opt.adapt.steps > 0;

  json gen = json::object();
  auto run = [&](const std::string& key, const std::string& label, const std::vector<Trial>& tr,
                 const GenerationScore* baseline, auto&& generate) {
    auto g = score_generation(tr, cls, meter, skel, judge, styles, baseline, generate);
    print_generation(label, g, real);
    gen[key] = generation_json(g, real);
    return g;
  };
  const auto no_imitation = run("no_imitation", model_name + ", b from the initial frames", trials, nullptr, without_demo(model));
  const auto imitation = run("model", model_name + " + demonstration", trials, &no_imitation, with_demo(model));
  std::optional<GenerationScore> adapted_seen;
  if (adapting) adapted_seen = run("model_adapted", model_name + adapt_label(opt.adapt), trials, &no_imitation, adapted(model, opt.adapt));
  run("copy_demo", "copy the demonstration (ignores the context)", trials, &no_imitation, copy_demo);
  if (lambda0)
    run("lambda0", fs::path(opt.lambda0_dir).filename().string() + " + demonstration", trials, &no_imitation, with_demo(*lambda0));
  std::printf("chance %.3f\n\n", 1.0 / styles.size());
  print_confusion("styled generation by " + model_name, imitation.cm);
  if (adapted_seen) {
    print_confusion("styled generation by " + model_name + adapt_label(opt.adapt), adapted_seen->cm);
    // Where the judge and the classifier disagree on seen styles: which styles the judge takes
    // for which (the judge trails the classifier there, issue 14).
    print_confusion("the position-statistic judge on " + model_name + adapt_label(opt.adapt), adapted_seen->judge_cm, "judge");
  }
  report["generation"] = gen;
  report["adaptation"] = {{"steps", opt.adapt.steps},         {"latent_steps", opt.adapt.latent_steps},
                          {"lr_latent", opt.adapt.lr_latent}, {"lr_weights", opt.adapt.lr_weights},
                          {"pull", opt.adapt.pull},           {"history", opt.adapt.history},
                          {"target", opt.adapt.target},       {"stride", opt.adapt.stride},
                          {"scope", opt.adapt.scope},         {"max_seconds", opt.adapt.max_seconds},
                          {"foot_contact", opt.adapt.foot_contact}};

  if (unseen) {
    std::vector<std::string> held;
    for (const auto& s : opt.unseen_styles)
      if (tt.by_style_content.count(s)) held.push_back(s);
    std::mt19937_64 r3(opt.seed + 2);
    const auto unseen_trials = make_trials(tt, held, styles, 3 * opt.trials, opt.initial_frames, L, r3);
    const std::string unseen_name = fs::path(opt.unseen_dir).filename().string();
    std::printf("unseen styles (held out of %s's training):", unseen_name.c_str());
    for (const auto& s : held) std::printf(" %s", s.c_str());
    std::printf("; %zu trials, demonstrations of those styles only\n", unseen_trials.size());
    // Joint speed and acceleration against the real motion of the demonstrated styles: these
    // trials' demonstrations (a slow style's imitation should be slow), beside the seen trials'
    // level the figures were once given against.
    Naturalness real_held;
    for (const auto& t : unseen_trials)
      real_held.add(meter.measure(t.demo.topRows(std::min<Eigen::Index>(t.demo.rows(), opt.frames))));
    std::printf("real demonstrations of the held-out styles: foot skate %.2f mm/frame, joint speed %.2f mm/frame "
                "(x%.2f of all styles'), accel %.2f mm/frame^2 (x%.2f)\n",
                real_held.skate_mm, real_held.speed_mm, real.speed_mm > 0 ? real_held.speed_mm / real.speed_mm : 0.0,
                real_held.accel_mm, real.accel_mm > 0 ? real_held.accel_mm / real.accel_mm : 0.0);
    json un = json::object();
    un["real_naturalness"] = naturalness_json(real_held, real);
    auto run_unseen = [&](const std::string& key, const std::string& label, const GenerationScore* baseline, auto&& generate) {
      auto g = score_generation(unseen_trials, cls, meter, skel, judge, styles, baseline, generate);
      print_generation(label, g, real_held);
      un[key] = generation_json(g, real_held);
      un[key]["naturalness_against_all_styles"] = naturalness_json(g.natural, real);
      return g;
    };
    const auto base = run_unseen("unseen_no_imitation", unseen_name + ", b from the initial frames", nullptr, without_demo(*unseen));
    const auto u = run_unseen("unseen_model", unseen_name + " + demonstration", &base, with_demo(*unseen));
    std::optional<GenerationScore> ua;
    if (adapting) {
      std::vector<std::string> scopes{opt.adapt.scope};
      if (opt.ablation) scopes = {"latent", "decoder", "policy"};
      for (const auto& scope : scopes) {
        model::AdaptOptions ao = opt.adapt;
        ao.scope = scope;
        auto g = run_unseen("unseen_model_adapted_" + scope, unseen_name + adapt_label(ao), &base, adapted(*unseen, ao));
        if (scope == opt.adapt.scope) ua = std::move(g);
      }
    }
    run_unseen("copy_demo", "copy the demonstration (ignores the context)", &base, copy_demo);
    run_unseen("seen_model", model_name + " (saw them) + demonstration", &base, with_demo(model));
    if (lambda0) run_unseen("lambda0", fs::path(opt.lambda0_dir).filename().string() + " + demonstration", &base, with_demo(*lambda0));
    std::printf("\n");
    print_confusion("unseen-style generation by " + unseen_name, u.cm);
    if (ua) print_confusion("unseen-style generation by " + unseen_name + adapt_label(opt.adapt), ua->cm);
    report["unseen"] = un;
  }

  if (!opt.plot_path.empty()) {
    std::vector<render::PlotSeries> series;
    for (const auto& [name, c] : curves) {
      render::PlotSeries s;
      s.name = name;
      const auto all = c.overall();
      for (int k = 0; k < future; ++k) {
        s.x.push_back(1000.0 * model.info().frame_time_s * (k + 1));
        s.y.push_back(all[k]);
      }
      series.push_back(std::move(s));
    }
    render::PlotOptions po;
    po.title = "Bandai-Namco test takes: prediction error against horizon (mean over styles)";
    po.x_label = "horizon (ms)";
    po.y_label = "MPJPE (mm)";
    render::plot_error_curves(series, po, opt.plot_path);
    std::printf("plot: %s\n", opt.plot_path.c_str());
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
      "Prediction per style and one-shot styled generation judged by a style classifier\n"
      "(PROTOCOLS.md §2) on the test split of a BVH directory. Reports the classifier's accuracy on\n"
      "real clips (the ceiling), MPJPE per style against zero-velocity, the classifier's accuracy in\n"
      "naming the demonstrated style of 2-s generations (7x7 confusion) against no imitation and\n"
      "the lambda = 0 model, the same for styles held out of --unseen-model, and naturalness\n"
      "(foot skating, joint speed and acceleration against real motion). Exit codes: 0 done, 1 bad input.");
  cmd->add_option("--data", opt->data_dir, "BVH directory, e.g. ../shared/data/bandai2")->required();
  cmd->add_option("--model", opt->model_dir, "the model directory (e.g. models/bandai-locomotion)")->required();
  cmd->add_option("--classifier", opt->classifier_dir, "style classifier directory (stylecast train-classifier)")->required();
  cmd->add_option("--lambda0-model", opt->lambda0_dir, "the lambda = 0 ablation, a baseline (e.g. models/bandai-locomotion-lambda0)");
  cmd->add_option("--unseen-model", opt->unseen_dir, "a model trained without --unseen-styles (e.g. models/bandai-locomotion-unseen)");
  cmd->add_option("--unseen-styles", opt->unseen_styles, "the styles held out of --unseen-model")->delimiter(',')->capture_default_str();
  cmd->add_option("--split", opt->split,
                  "the takes: test (the report), or train, where adaptation settings are tuned on a model whose "
                  "--unseen-styles were held out (never on test takes)")
      ->capture_default_str()
      ->check(CLI::IsMember({"test", "train"}));
  cmd->add_option("--initial-frames", opt->initial_frames, "frames of style A before generation")->capture_default_str()->check(stylecast::cli::in_range(2, 10000));
  cmd->add_option("--frames", opt->frames, "frames to generate")->capture_default_str()->check(stylecast::cli::in_range(2, 10000));
  cmd->add_option("--trials", opt->trials, "trials per ordered style pair (A, B)")->capture_default_str()->check(stylecast::cli::positive());
  cmd->add_option("--prediction-stride", opt->prediction_stride, "frames between prediction windows")->capture_default_str()->check(stylecast::cli::positive());
  cmd->add_option("--seed", opt->seed, "seed of the trial draw")->capture_default_str();
  cmd->add_option("--adapt-steps", opt->adapt.steps, "test-time adaptation to each demonstration: gradient steps (0: b only, no adaptation)")
      ->capture_default_str()->check(stylecast::cli::in_range(0, 10000));
  cmd->add_option("--adapt-scope", opt->adapt.scope, "what adaptation tunes besides b: latent, decoder, policy")
      ->capture_default_str()->check(CLI::IsMember({"latent", "decoder", "policy"}));
  cmd->add_option("--adapt-latent-steps", opt->adapt.latent_steps, "steps that tune b alone first")->capture_default_str()->check(stylecast::cli::in_range(0, 10000));
  cmd->add_option("--adapt-lr", opt->adapt.lr_weights, "Adam step on the weights")->capture_default_str()->check(stylecast::cli::in_range(0.0, 1.0));
  cmd->add_option("--adapt-pull", opt->adapt.pull, "L2 pull to the trained weights")->capture_default_str()->check(stylecast::cli::in_range(0.0, 1e6));
  cmd->add_option("--adapt-foot", opt->adapt.foot_contact,
                  "weight of the foot-contact term: how far (mm a frame) the generated feet step from the "
                  "demonstration's where its feet are down")
      ->capture_default_str()->check(stylecast::cli::in_range(0.0, 1e3));
  cmd->add_option("--adapt-max-seconds", opt->adapt.max_seconds, "time budget of one adaptation (0: none, every step taken)")
      ->capture_default_str()->check(stylecast::cli::in_range(0.0, 3600.0));
  cmd->add_option("--plant-feet", opt->plant_feet_mm,
                  "foot planting of every model's rollouts (model.foot_planting_mm, docs/MODEL.md): a foot near "
                  "the ground stepping less than MM a frame is held in place; 0: off (default: each model's own)")
      ->check(stylecast::cli::in_range(0.0, 1e4));
  cmd->add_flag("--ablation", opt->ablation, "on the unseen styles, every adaptation scope (latent, decoder, policy)");
  cmd->add_option("--json", opt->json_path, "also write every number as JSON to FILE");
  cmd->add_option("--plot", opt->plot_path, "error against horizon for the models and zero-velocity, PNG");
  cmd->callback([opt] {
    model::set_inference_threads(1);
    run_style_eval(*opt);
  });
}

}  // namespace stylecast::tools
