// stylecast eval h36m: the Human3.6M Euler-angle benchmark of PROTOCOLS.md §1.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/eval/h36m_eval.hpp"
#include "stylecast/model/motion_model.hpp"
#include "stylecast/render/stick_figure.hpp"

namespace stylecast::tools {
namespace {

struct EvalH36mOptions {
  std::string data_dir;
  std::string baseline;
  std::string model_dir;  // --model DIR: a trained model (model/motion_model.hpp)
  std::vector<int> windows = {data::kSrnnWindowCount, 256};
  std::vector<std::string> actions;
  std::string json_path;
  std::string plot_path;  // --plot FILE.png: mean error over actions against the horizon
  bool no_reference = false;
  bool quiet = false;
};

/// The "data" line of a model's training summary (what was loaded, which duplicates were dropped).
std::string model_training_data(const model::MotionModel& m) {
  const auto j = nlohmann::json::parse(m.info().training_json, nullptr, false);
  if (j.is_object() && j.contains("data") && j["data"].is_string()) return j["data"].get<std::string>();
  return "(no training summary in model.json)";
}

/// One curve per table: the per-frame error averaged over the evaluated actions (40..1000 ms).
void plot_tables(const std::vector<eval::H36mEvalTable>& tables, const std::string& png) {
  std::vector<render::PlotSeries> series;
  for (const eval::H36mEvalTable& t : tables) {
    render::PlotSeries s;
    s.name = t.method + " (" + std::to_string(t.window_count) + " windows)";
    for (int k = 0; k < data::kSrnnFutureFrames; ++k) {
      double sum = 0.0;
      int n = 0;
      for (const eval::H36mActionResult& a : t.actions)
        if (k < a.mean_error.size()) {
          sum += a.mean_error[k];
          ++n;
        }
      s.x.push_back(1000.0 * data::kH36mFrameTimeS * (k + 1));
      s.y.push_back(n > 0 ? sum / n : std::nan(""));
    }
    series.push_back(std::move(s));
  }
  render::PlotOptions options;
  options.title = "Human3.6M: mean Euler error over actions";
  options.x_label = "prediction horizon (ms)";
  options.y_label = "Euler angle error (rad)";
  render::plot_error_curves(series, options, png);
}

void run_eval_h36m(const EvalH36mOptions& opt) {
  std::error_code ec;
  if (!std::filesystem::exists(opt.data_dir, ec)) {
    std::cerr << "stylecast: data directory not found: " << opt.data_dir << "\n";
    throw ExitRequest{1};
  }

  // The method under test. A trained model goes here: `--model DIR` loads it and wraps it
  // as an eval::Predictor, and `note` says how its training set was made leak-free.
  eval::Predictor predictor;
  std::string method;
  std::string note;
  std::shared_ptr<model::MotionModel> motion_model;
  if (!opt.model_dir.empty()) {
    motion_model = std::make_shared<model::MotionModel>(model::MotionModel::load(opt.model_dir));
    if (motion_model->info().pose_dim() != data::kH36mPoseDim)
      throw InputError(opt.model_dir, "not an H3.6M model (poses of " + std::to_string(motion_model->info().pose_dim()) +
                                          " values, the benchmark needs 99)");
    // The benchmark is defined on the files' raw values; models speak the project's rotation
    // convention (pose_vector.hpp), like the node does on the wire.
    predictor = [motion_model](const kinematics::PoseSequence& history, int frames) {
      return data::h36m_from_canonical(motion_model->predict(data::h36m_to_canonical(history), frames));
    };
    method = "model " + std::filesystem::path(opt.model_dir).lexically_normal().filename().string();
    note = "model trained on: " + model_training_data(*motion_model);
  } else if (opt.baseline == "zero-velocity") {
    predictor = eval::zero_velocity_predictor();
    method = "zero-velocity";
    note = "zero-velocity is not trained: no train/test leak to remove.";
  } else {
    std::cerr << "stylecast: give --baseline zero-velocity or --model DIR\n";
    throw ExitRequest{3};
  }

  std::vector<eval::H36mEvalTable> tables;
  for (int windows : opt.windows) {
    auto progress = [&](const std::string& action, int done, int total) {
      if (!opt.quiet)
        std::cerr << "eval h36m: " << windows << " windows: " << action << " (" << done << "/" << total << ")\n";
    };
    eval::H36mEvalTable table = eval::evaluate_h36m(opt.data_dir, predictor, opt.actions, windows, method, progress);
    table.note = note;
    if (!tables.empty()) std::cout << "\n";
    std::cout << eval::format_markdown(table, !opt.no_reference);
    tables.push_back(std::move(table));
  }

  if (!opt.json_path.empty()) {
    const std::string json = eval::to_json(tables);
    std::FILE* f = std::fopen(opt.json_path.c_str(), "wb");
    if (!f || std::fwrite(json.data(), 1, json.size(), f) != json.size() || std::fclose(f) != 0)
      throw InputError(opt.json_path, "cannot write the JSON report");
  }
  if (!opt.plot_path.empty()) plot_tables(tables, opt.plot_path);
}

}  // namespace

void add_eval_commands(CLI::App& app) {
  CLI::App* eval = app.add_subcommand("eval", "Benchmarks: measure a predictor the way published tables do.");
  eval->require_subcommand(1);

  auto opt = std::make_shared<EvalH36mOptions>();
  CLI::App* h36m = eval->add_subcommand("h36m", "Human3.6M Euler-angle error (PROTOCOLS.md §1) of a baseline or model");
  h36m->footer(
      "Test windows from subject S5; errors (radians) at 80, 160, 320, 400 and 1000 ms, one row per action\n"
      "whose two S5 files exist (absent ones are listed under the table), published reference rows beside\n"
      "walking, eating, smoking and discussion. By default two tables: the 8 SRNN windows of the published\n"
      "tables (seed 1234567890) and the mean over 256 windows drawn the same way (seed 1234567891).\n"
      "Progress goes to stderr, tables to stdout. Exit codes: 0 done, 1 bad or missing data or output\n"
      "file, other non-zero codes: bad arguments.");
  h36m->add_option("--data", opt->data_dir,
                   "Data root holding h36m/, or the h36m folder itself (S1, S5, ...); required unless $STYLECAST_DATA is set")
      ->envname("STYLECAST_DATA")
      ->option_text("DIR")
      ->required();
  auto* baseline =
      h36m->add_option("--baseline", opt->baseline, "Method to evaluate: zero-velocity (repeat the last input frame)")
          ->check(CLI::IsMember({"zero-velocity"}));
  auto* model_opt = h36m->add_option("--model", opt->model_dir, "A trained H3.6M model directory, e.g. models/h36m");
  baseline->excludes(model_opt);
  h36m->add_option("--windows", opt->windows,
                   "Window counts to evaluate, comma-separated: 8 (SRNN windows), 256, or both (default 8,256)")
      ->delimiter(',')
      ->check(stylecast::cli::positive())
      ->option_text("N[,N]");
  h36m->add_option("--actions", opt->actions, "Comma-separated actions (default: every action with both S5 files)")
      ->delimiter(',')
      ->option_text("A[,B]");
  h36m->add_option("--json", opt->json_path, "Also write the tables as JSON to FILE (per-frame errors included)")
      ->option_text("FILE");
  h36m->add_option("--plot", opt->plot_path,
                   "Also draw the mean error over actions against the horizon, one curve per table, to FILE.png")
      ->option_text("FILE.png");
  h36m->add_flag("--no-reference", opt->no_reference, "Leave the published reference rows out of the tables");
  h36m->add_flag("-q,--quiet", opt->quiet, "No progress lines on stderr");
  h36m->callback([opt] { run_eval_h36m(*opt); });
}

}  // namespace stylecast::tools
