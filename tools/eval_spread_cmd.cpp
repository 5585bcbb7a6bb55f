// stylecast eval spread: the node's per-joint spread (node --spread, runtime/spread.hpp),
// fitted on the training split's validation takes and measured on the test takes.
//
// Each window is what the node computes: the take's frames before `start` observed one by one,
// b inferred from the last demo_length of them (the HISTORY style), the window rolled out under
// b and under the K styles b + offset_k, all through the node's Eigen network. The offsets are
// the encoder's posterior standard deviation (averaged over the validation windows) times K
// normal draws of --seed; scale[f] makes the 2-sigma ball hold --coverage of the validation
// errors at frame f. The test takes only report: the coverage reached, and how wide the balls
// are against the baseline of a fixed radius per (frame, joint), the --coverage quantile of the
// same validation errors (a table that knows the joint but not the window).
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/model/parameters.hpp"
#include "stylecast/model/spread_calibration.hpp"
#include "stylecast/runtime/eigen_policy.hpp"
#include "stylecast/runtime/spread.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

struct EvalSpreadOptions {
  std::string data_dir, model_dir;
  int samples = 8;
  int frames = 30;       ///< predicted frames calibrated (30 at 30 fps: 1 s)
  int window_stride = 10;  ///< frames between window starts in a take (10: ~640 validation windows)
  double coverage = 0.95;
  double val_fraction = 0.1;  ///< the trainer's default (train/trainer.hpp)
  std::vector<double> horizons_ms = {100, 200, 500, 1000};
  std::uint64_t seed = 20261223;
  bool write = false;
  std::string json_path;
  bool quiet = false;
};

/// One window's errors and sample spread at every (frame, moving joint).
struct WindowFigures {
  Eigen::MatrixXd error, spread;  // frames x joints
};

struct TakeSet {
  std::string name;
  std::vector<kinematics::PoseSequence> takes;
  std::size_t windows = 0;
};

class SpreadRunner {
 public:
  SpreadRunner(const runtime::Predictor& predictor, const EvalSpreadOptions& opt)
      : predictor_(predictor), opt_(opt), joints_(predictor.skeleton().moving_joints()),
        context_(std::max(predictor.history(), predictor.demo_length())) {}

  /// Window starts of a take: a full context before, opt.frames after.
  std::vector<Eigen::Index> starts(const kinematics::PoseSequence& take) const {
    std::vector<Eigen::Index> out;
    for (Eigen::Index t = context_; t + opt_.frames <= take.rows(); t += opt_.window_stride) out.push_back(t);
    return out;
  }

  /// The node's state after the context and its HISTORY style.
  std::unique_ptr<runtime::PredictorState> observe(const kinematics::PoseSequence& take, Eigen::Index start) const {
    auto state = predictor_.new_state();
    for (Eigen::Index t = start - context_; t < start; ++t) predictor_.observe(*state, take.row(t).transpose());
    return state;
  }
  kinematics::PoseSequence style_clip(const kinematics::PoseSequence& take, Eigen::Index start) const {
    const Eigen::Index L = std::min<Eigen::Index>(predictor_.demo_length(), start);
    return take.middleRows(start - L, L);
  }

  /// Mean posterior standard deviation of b over every window of `set`.
  Eigen::VectorXf mean_posterior_std(const TakeSet& set) const {
    Eigen::VectorXf sum = Eigen::VectorXf::Zero(predictor_.latent());
    std::size_t n = 0;
    for (const auto& take : set.takes)
      for (Eigen::Index start : starts(take)) {
        sum += predictor_.encode_posterior(style_clip(take, start)).stddev;
        ++n;
      }
    if (n == 0) throw InputError(opt_.data_dir, "no " + set.name + " take is long enough for a window");
    return sum / static_cast<float>(n);
  }

  std::vector<WindowFigures> run(const TakeSet& set, const std::vector<Eigen::VectorXf>& offsets) const {
    std::vector<WindowFigures> out;
    const kinematics::Skeleton& skeleton = predictor_.skeleton();
    std::size_t done = 0, total = 0;
    for (const auto& take : set.takes) total += starts(take).size();
    for (const auto& take : set.takes) {
      for (Eigen::Index start : starts(take)) {
        const auto state = observe(take, start);
        const Eigen::VectorXf b = predictor_.encode_behavior(style_clip(take, start));
        std::vector<Eigen::VectorXf> styles{b};
        for (const auto& o : offsets) styles.push_back(b + o);
        std::vector<const runtime::PredictorState*> states(styles.size(), state.get());
        std::vector<const Eigen::VectorXf*> style_ptrs;
        for (const auto& s : styles) style_ptrs.push_back(&s);
        std::vector<kinematics::PoseSequence> rollouts;
        predictor_.rollout_batch(states, style_ptrs, opt_.frames, rollouts);
        const auto published = runtime::window_positions(skeleton, rollouts[0]);
        std::vector<std::vector<kinematics::JointPositions>> samples;
        for (std::size_t k = 1; k < rollouts.size(); ++k) samples.push_back(runtime::window_positions(skeleton, rollouts[k]));
        const Eigen::MatrixXd s = runtime::sample_spread(published, samples);
        const auto truth = runtime::window_positions(skeleton, take.middleRows(start, opt_.frames));
        WindowFigures w;
        w.error.resize(opt_.frames, static_cast<Eigen::Index>(joints_.size()));
        w.spread.resize(w.error.rows(), w.error.cols());
        for (int f = 0; f < opt_.frames; ++f)
          for (std::size_t i = 0; i < joints_.size(); ++i) {
            w.error(f, static_cast<Eigen::Index>(i)) = (published[f].row(joints_[i]) - truth[f].row(joints_[i])).norm();
            w.spread(f, static_cast<Eigen::Index>(i)) = s(f, joints_[i]);
          }
        out.push_back(std::move(w));
        if (!opt_.quiet && ++done % 200 == 0)
          std::cerr << "eval spread: " << set.name << " " << done << "/" << total << " windows\n";
      }
    }
    if (out.empty()) throw InputError(opt_.data_dir, "no " + set.name + " take is long enough for a window");
    return out;
  }

 private:
  const runtime::Predictor& predictor_;
  const EvalSpreadOptions& opt_;
  std::vector<int> joints_;
  Eigen::Index context_;
};

struct HorizonReport {
  double horizon_ms = 0;
  int frame = 0;
  double validation_coverage = 0, test_coverage = 0;
  double mean_sigma = 0, mean_error = 0;
  double constant_radius = 0, constant_test_coverage = 0;  ///< the baseline: one radius per joint, whatever the window
  double rank_correlation = 0;  ///< Spearman, sigma against the error, test (window, joint) pairs
};

std::vector<double> ranks(const std::vector<double>& v) {
  std::vector<std::size_t> order(v.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < order.size();) {  // ties share their mean rank
    std::size_t j = i;
    while (j + 1 < order.size() && v[order[j + 1]] == v[order[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) r[order[k]] = 0.5 * static_cast<double>(i + j);
    i = j + 1;
  }
  return r;
}

double spearman(const std::vector<double>& a, const std::vector<double>& b) {
  const auto ra = ranks(a), rb = ranks(b);
  const double n = static_cast<double>(ra.size());
  if (n < 2) return 0;
  double ma = 0, mb = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) ma += ra[i], mb += rb[i];
  ma /= n, mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    sab += (ra[i] - ma) * (rb[i] - mb);
    saa += (ra[i] - ma) * (ra[i] - ma);
    sbb += (rb[i] - mb) * (rb[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0;
}

TakeSet load_set(const std::string& name, const std::vector<data::Take>& takes, const runtime::Predictor& predictor) {
  TakeSet set;
  set.name = name;
  for (const data::Take& t : takes) {
    kinematics::PoseClip clip = data::load_take(t);
    predictor.check_skeleton(clip.skeleton, t.path.string());
    if (std::abs(clip.frame_time_s - predictor.frame_time_s()) > 1e-6)
      throw InputError(t.path.string(), "frame time differs from the model's");
    set.takes.push_back(std::move(clip.poses));
  }
  return set;
}

void run_eval_spread(const EvalSpreadOptions& opt) {
  const auto predictor = runtime::make_eigen_predictor(model::load_model_parameters(opt.model_dir),
                                                       runtime::model_id_for(opt.model_dir));
  const data::TakeSplit split = data::split_takes(data::list_takes(opt.data_dir));
  std::vector<data::Take> validation_takes;
  for (const auto& t : split.train)
    if (data::is_validation_take(t.file_name, opt.val_fraction)) validation_takes.push_back(t);
  if (validation_takes.empty()) throw InputError(opt.data_dir, "no validation take in the train split");
  const TakeSet validation = load_set("validation", validation_takes, *predictor);
  const TakeSet test = load_set("test", split.test, *predictor);
  if (!opt.quiet)
    std::cerr << "eval spread: " << validation.takes.size() << " validation takes (fit), " << test.takes.size()
              << " test takes (report), model " << opt.model_dir << ", K = " << opt.samples << std::endl;

  SpreadRunner runner(*predictor, opt);
  // The offsets: the mean posterior std times K fixed normal draws (std::mt19937_64 of --seed;
  // stored in spread.json, so the node never draws).
  const Eigen::VectorXf posterior_std = runner.mean_posterior_std(validation);
  std::mt19937_64 rng(opt.seed);
  std::normal_distribution<float> normal(0.0f, 1.0f);
  model::SpreadCalibration cal;
  for (int k = 0; k < opt.samples; ++k) {
    Eigen::VectorXf eps(posterior_std.size());
    for (Eigen::Index i = 0; i < eps.size(); ++i) eps[i] = normal(rng);
    cal.latent_offsets.push_back(posterior_std.cwiseProduct(eps));
  }
  cal.coverage = opt.coverage;
  cal.frame_time_s = predictor->frame_time_s();

  const std::vector<WindowFigures> val = runner.run(validation, cal.latent_offsets);
  const Eigen::Index J = val[0].error.cols();
  Eigen::MatrixXd constant_radius(opt.frames, J);  // the baseline: a radius per (frame, joint)
  for (int f = 0; f < opt.frames; ++f) {
    std::vector<double> ratios;
    for (Eigen::Index j = 0; j < J; ++j) {
      std::vector<double> errors;
      for (const auto& w : val) {
        const double e = w.error(f, j), s = w.spread(f, j);
        errors.push_back(e);
        if (e == 0 && s == 0) continue;
        ratios.push_back(s > 0 ? e / (2 * s) : INFINITY);
      }
      constant_radius(f, j) = runtime::coverage_quantile(errors, opt.coverage);
    }
    const double scale = runtime::coverage_quantile(ratios, opt.coverage);
    if (!std::isfinite(scale))
      throw InputError(opt.model_dir, "the samples do not spread at frame " + std::to_string(f) +
                                          " (the latent offsets move no joint): more samples or another model");
    cal.scale.push_back(scale);
  }
  std::ostringstream fitted;
  fitted << validation.takes.size() << " validation takes of " << fs::path(opt.data_dir).filename().string() << " ("
         << val.size() << " windows, a window every " << opt.window_stride << " frames), K = " << opt.samples
         << ", seed " << opt.seed;
  cal.fitted_on = fitted.str();

  const std::vector<WindowFigures> tst = runner.run(test, cal.latent_offsets);
  std::vector<HorizonReport> report;
  const double dt = predictor->frame_time_s();
  for (double h : opt.horizons_ms) {
    HorizonReport r;
    r.horizon_ms = h;
    r.frame = std::clamp(static_cast<int>(std::lround(h / 1000.0 / dt)) - 1, 0, opt.frames - 1);
    const int f = r.frame;
    const double scale = cal.scale[f];
    std::size_t inside = 0, n = 0, const_inside = 0, vin = 0, vn = 0;
    std::vector<double> sig, err;
    for (const auto& w : val)
      for (Eigen::Index j = 0; j < w.error.cols(); ++j, ++vn) vin += w.error(f, j) <= 2 * scale * w.spread(f, j);
    for (const auto& w : tst)
      for (Eigen::Index j = 0; j < w.error.cols(); ++j, ++n) {
        const double sigma = scale * w.spread(f, j), e = w.error(f, j);
        inside += e <= 2 * sigma;
        const_inside += e <= constant_radius(f, j);
        r.constant_radius += constant_radius(f, j);
        r.mean_sigma += sigma;
        r.mean_error += e;
        sig.push_back(sigma);
        err.push_back(e);
      }
    r.validation_coverage = static_cast<double>(vin) / static_cast<double>(vn);
    r.test_coverage = static_cast<double>(inside) / static_cast<double>(n);
    r.constant_test_coverage = static_cast<double>(const_inside) / static_cast<double>(n);
    r.mean_sigma /= static_cast<double>(n);
    r.mean_error /= static_cast<double>(n);
    r.constant_radius /= static_cast<double>(n);
    r.rank_correlation = spearman(sig, err);
    report.push_back(r);
  }

  const std::string unit = predictor->skeleton().length_unit.empty() ? "units" : predictor->skeleton().length_unit;
  std::cout << "Spread of " << opt.model_dir << " (K = " << opt.samples << "), fitted on " << cal.fitted_on
            << "; reported on " << test.takes.size() << " test takes (" << tst.size() << " windows), " << unit << ":\n\n"
            << "| horizon | 2-sigma ball holds the truth, validation | test | mean sigma | mean error | mean 2-sigma radius "
               "| a fixed radius per joint (mean) | its test coverage | Spearman(sigma, error), test |\n"
            << "|---|---|---|---|---|---|---|---|---|\n"
            << std::fixed;
  for (const auto& r : report)
    std::cout << "| " << std::setprecision(0) << r.horizon_ms << " ms | " << std::setprecision(3) << r.validation_coverage
              << " | **" << r.test_coverage << "** | " << std::setprecision(2) << r.mean_sigma << " | " << r.mean_error
              << " | " << 2 * r.mean_sigma << " | " << r.constant_radius << " | " << std::setprecision(3)
              << r.constant_test_coverage << " | " << r.rank_correlation << " |\n";

  if (!opt.json_path.empty()) {
    nlohmann::json j = {{"model", opt.model_dir}, {"data", opt.data_dir}, {"samples", opt.samples},
                        {"fitted_on", cal.fitted_on}, {"test_takes", test.takes.size()}, {"test_windows", tst.size()},
                        {"unit", unit}, {"scale", cal.scale}, {"horizons", nlohmann::json::array()}};
    for (const auto& r : report)
      j["horizons"].push_back({{"horizon_ms", r.horizon_ms}, {"frame", r.frame},
                               {"validation_coverage", r.validation_coverage}, {"test_coverage", r.test_coverage},
                               {"mean_sigma", r.mean_sigma}, {"mean_error", r.mean_error},
                               {"constant_radius", r.constant_radius}, {"constant_test_coverage", r.constant_test_coverage},
                               {"spearman_sigma_error", r.rank_correlation}});
    write_file_atomically(opt.json_path, j.dump(2) + "\n");
  }
  if (opt.write) {
    model::write_spread_calibration(opt.model_dir, cal);
    if (!opt.quiet) std::cerr << "eval spread: wrote " << (fs::path(opt.model_dir) / model::kSpreadFile).string() << std::endl;
  }
}

}  // namespace

void add_eval_spread_command(CLI::App& app) {
  CLI::App* eval = app.get_subcommand("eval");  // added by add_eval_commands
  auto opt = std::make_shared<EvalSpreadOptions>();
  CLI::App* cmd = eval->add_subcommand(
      "spread",
      "The node's per-joint spread (stylecast-node --spread): each window rolled out again under K\n"
      "styles near its b, the samples' distance from the published positions scaled per horizon so\n"
      "that the 2-sigma ball holds --coverage of the truth on the training split's validation takes;\n"
      "measured on the test takes (the coverage reached, against a fixed radius per joint and horizon).\n"
      "--write stores the calibration as spread.json in the model directory (what --spread reads).");
  cmd->add_option("--data", opt->data_dir, "BVH directory of the model's takes, e.g. ../shared/data/bandai2")->required();
  cmd->add_option("--model", opt->model_dir, "the model directory (e.g. models/bandai-locomotion)")->required();
  cmd->add_option("--samples", opt->samples, "K: styles sampled per window")->capture_default_str()->check(cli::in_range(1, 64));
  cmd->add_option("--frames", opt->frames, "predicted frames calibrated (beyond, the node uses the last frame's scale)")
      ->capture_default_str()->check(cli::in_range(1, 1000));
  cmd->add_option("--window-stride", opt->window_stride, "frames between window starts in a take")
      ->capture_default_str()->check(cli::in_range(1, 100000));
  cmd->add_option("--coverage", opt->coverage, "share of true positions the 2-sigma ball should hold")
      ->capture_default_str()->check(cli::in_range(0.5, 0.999));
  cmd->add_option("--val-fraction", opt->val_fraction, "the trainer's validation share of the train split (its val_takes_fraction)")
      ->capture_default_str()->check(cli::in_range(0.01, 0.9));
  cmd->add_option("--horizons", opt->horizons_ms, "horizons reported (ms)")->delimiter(',')->capture_default_str();
  cmd->add_option("--seed", opt->seed, "seed of the K normal draws")->capture_default_str();
  cmd->add_flag("--write", opt->write, "write spread.json into the model directory");
  cmd->add_option("--json", opt->json_path, "also write the figures as JSON to FILE");
  cmd->add_flag("-q,--quiet", opt->quiet, "no progress on stderr");
  cmd->callback([opt] { run_eval_spread(*opt); });
}

}  // namespace stylecast::tools
