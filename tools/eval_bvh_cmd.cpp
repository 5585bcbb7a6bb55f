// stylecast eval bvh: a model scored on the user's own BVH takes (eval/take_eval.hpp): MPJPE,
// root-relative MPJPE and Euler error at 100 / 200 / 500 / 1000 ms, zero-velocity beside.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "rig_options.hpp"
#include "stylecast/common/atomic_file.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/motion_file.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/eval/take_eval.hpp"
#include "stylecast/kinematics/retarget.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/render/stick_figure.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

struct EvalBvhOptions {
  std::vector<std::string> inputs;
  std::string model_dir;
  std::string windows = "8";
  std::uint64_t seed = eval::TakeEvalOptions{}.seed;
  std::vector<double> horizons_ms = eval::TakeEvalOptions{}.horizons_ms;
  std::string json_path, plot_path;
  std::string split;  // "test" or "train": that part of a take directory's split (data/takes.hpp)
  RigOptions rig;
  double test_fraction = data::TakeSplitOptions{}.test_fraction;
  bool quiet = false;
};

/// The files named: a directory gives its *.bvh (sorted), a file itself. With a split, each
/// directory gives only that part of its split by take (the one the models are trained with).
std::vector<fs::path> bvh_files(const std::vector<std::string>& inputs, const std::string& split, double test_fraction) {
  std::vector<fs::path> files;
  if (!split.empty()) {
    for (const std::string& input : inputs) {
      std::error_code ec;
      if (!fs::is_directory(input, ec)) throw InputError(input, "--split takes directories of takes only");
      data::TakeSplitOptions options;
      options.test_fraction = test_fraction;
      const data::TakeSplit parts = data::split_takes(data::list_takes(input), options);
      for (const data::Take& t : split == "test" ? parts.test : parts.train) files.push_back(t.path);
    }
    return files;
  }
  for (const std::string& input : inputs) {
    std::error_code ec;
    if (fs::is_directory(input, ec)) {
      const std::vector<data::Take> takes = data::list_takes(input);  // every *.bvh, sorted
      if (takes.empty()) throw InputError(input, "no .bvh file in this directory");
      for (const data::Take& t : takes) files.push_back(t.path);
    } else if (fs::is_regular_file(input, ec)) {
      files.push_back(input);
    } else {
      throw InputError(input, "neither a BVH file nor a directory");
    }
  }
  return files;
}

void run_eval_bvh(const EvalBvhOptions& opt) {
  const model::MotionModel model = model::MotionModel::load(opt.model_dir);
  const model::ModelInfo& info = model.info();
  eval::TakeEvalOptions options;
  options.horizons_ms = opt.horizons_ms;
  options.history = info.config.history;
  options.seed = opt.seed;
  if (opt.windows == "all") {
    options.windows = 0;
  } else {
    try {
      options.windows = std::stoi(opt.windows);
    } catch (const std::exception&) {
      options.windows = -1;
    }
    if (options.windows <= 0) throw InputError("--windows", "a positive count or 'all', not '" + opt.windows + "'");
  }

  // Every take on one skeleton (the first's), scored on it; the model sees them retargeted.
  std::vector<kinematics::PoseSequence> takes;
  std::optional<kinematics::Skeleton> skeleton;
  fs::path first;
  bool resampled = false;
  for (const fs::path& file : bvh_files(opt.inputs, opt.split, opt.test_fraction)) {
    data::MotionFile motion = data::read_motion(file, {});
    opt.rig.apply_to(motion.clip.skeleton);
    if (!skeleton) {
      skeleton = motion.clip.skeleton;
      first = file;
    } else if (!kinematics::same_body(motion.clip.skeleton, *skeleton)) {
      throw InputError(file.string(), "not on the skeleton of " + first.string() + ": score takes of one skeleton at a time");
    }
    // Another frame rate: resampled to the model's (slerp), and scored there.
    if (!kinematics::same_frame_rate(motion.clip.frame_time_s, info.frame_time_s)) {
      if (!resampled && !opt.quiet)
        std::cerr << "eval bvh: " << file.string() << ": "
                  << kinematics::resampling_note(motion.clip.frame_time_s, info.frame_time_s) << std::endl;
      resampled = true;
      motion.clip.poses = kinematics::resample(motion.clip.poses, motion.clip.frame_time_s, info.frame_time_s);
    }
    takes.push_back(std::move(motion.clip.poses));
  }
  if (!opt.quiet) std::cerr << "eval bvh: " << takes.size() << " takes, model " << opt.model_dir << std::endl;

  eval::Predictor predict = [&model](const kinematics::PoseSequence& history, int frames) {
    return model.predict(history, frames);
  };
  const std::optional<Retargeting> retarget = retargeting_for(*skeleton, info.skeleton, opt.rig, first.string());
  if (retarget) {
    if (!opt.quiet) std::cerr << "eval bvh: retargeted onto the model's skeleton: " << retarget->describe << std::endl;
    predict = [&model, &retarget](const kinematics::PoseSequence& history, int frames) {
      return retarget->back.apply_poses(model.predict(retarget->to_model.apply_poses(history), frames));
    };
  }
  std::vector<eval::NamedPredictor> methods = {
      {"model " + fs::path(opt.model_dir).lexically_normal().filename().string(), predict},
      {"zero-velocity", eval::zero_velocity_predictor()}};
  const eval::TakeEvalTable table = eval::evaluate_takes(takes, *skeleton, info.frame_time_s, methods, options);
  std::cout << table.windows << " windows from " << table.takes << " takes (" << table.skipped << " too short), "
            << options.history << " frames of history, " << (options.windows == 0 ? "every start 5 frames apart" : "seed " + std::to_string(opt.seed))
            << "\n\n"
            << eval::format_markdown(table);
  if (!opt.json_path.empty()) write_file_atomically(opt.json_path, eval::to_json(table) + "\n");
  if (!opt.plot_path.empty()) {
    std::vector<render::PlotSeries> series;
    for (const eval::MethodErrors& m : table.methods) {
      render::PlotSeries s{m.method, {}, {}};
      for (const eval::HorizonErrors& h : m.horizons) {
        s.x.push_back(h.frames * table.frame_time_s * 1000.0);
        s.y.push_back(h.mpjpe_mm);
      }
      series.push_back(std::move(s));
    }
    render::plot_error_curves(series, {"MPJPE on " + std::to_string(table.takes) + " takes", "horizon (ms)", "MPJPE (mm)"},
                              opt.plot_path);
  }
}

}  // namespace

void add_eval_bvh_command(CLI::App& app) {
  CLI::App* eval = app.get_subcommand("eval");  // add_eval_commands first
  auto opt = std::make_shared<EvalBvhOptions>();
  CLI::App* cmd = eval->add_subcommand("bvh", "A model scored on your own BVH takes: MPJPE and Euler error, zero-velocity beside");
  cmd->add_option("inputs", opt->inputs, "BVH files, or directories of them")->required()->type_name("DIR|FILE");
  cmd->add_option("--model", opt->model_dir, "A trained model directory, e.g. models/bandai-locomotion")->required();
  cmd->add_option("--windows", opt->windows, "Windows drawn from all the takes: a count, or 'all' (every start 5 frames apart)")
      ->capture_default_str()
      ->type_name("N|all");
  cmd->add_option("--seed", opt->seed, "Seed of the window draw")->capture_default_str();
  cmd->add_option("--horizons", opt->horizons_ms, "Horizons in ms, comma-separated")
      ->delimiter(',')
      ->capture_default_str()
      ->type_name("MS[,MS]");
  cmd->add_option("--json", opt->json_path, "Also write the table as JSON: per method, mpjpe_mm (and the rest) by horizon in ms")
      ->type_name("FILE");
  cmd->add_option("--plot", opt->plot_path, "Also draw MPJPE against the horizon, one curve per method")->type_name("FILE.png");
  cmd->add_option("--split", opt->split,
                  "Only the test (or train) takes of each directory's split by take, as the models are trained "
                  "(Bandai-Namco names: by content and style)")
      ->check(CLI::IsMember({"test", "train"}));
  cmd->add_option("--test-fraction", opt->test_fraction, "The split's test fraction (the shipped models': 0.2)")
      ->capture_default_str();
  add_rig_options(cmd, opt->rig);
  cmd->add_flag("-q,--quiet", opt->quiet, "No progress line on stderr");
  cmd->footer(
      "Each window: the model's history (its model.json) as context, then its predictions against the take's\n"
      "frames. MPJPE: mean over the joints that move with the person of the distance between predicted and\n"
      "true positions (mm, forward kinematics); root-relative: the same after subtracting the translation joint's\n"
      "position; Euler error: per joint (not the global orientation) the Euler angles in its own channel order,\n"
      "L2 norm over joints (rad), the H3.6M metric's form. Takes on another skeleton are retargeted onto the\n"
      "model's (joints matched by name across the common conventions, kinematics/retarget.hpp; the map is printed)\n"
      "and its predictions back onto theirs, where they are scored. Takes at another frame rate are resampled to\n"
      "the model's (slerp) and scored at it.\n"
      "Exit codes: 0 done, 1 a file that cannot be read or does not fit the model, 2 bad command line");
  cmd->callback([opt] { run_eval_bvh(*opt); });
}

}  // namespace stylecast::tools
