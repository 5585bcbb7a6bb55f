// stylecast predict: a trained model's prediction (or styled generation) for motion files.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "rig_options.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/data/motion_file.hpp"
#include "stylecast/model/motion_model.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

/// A motion file as the model can take it: BVH at the model's rate, on its skeleton or on one the
/// model's can be driven from (rig_options.hpp: retargeted), or pose text whose values are the
/// model's pose vector, used frame by frame at the model's rate.
data::MotionFile read_motion(const fs::path& path, const model::MotionModel& model, const RigOptions& rig) {
  const auto& info = model.info();
  data::MotionReadOptions read;
  data::PoseTextLayout layout;
  layout.skeleton = info.skeleton;
  layout.frame_time_s = info.frame_time_s;
  layout.source = "the model";
  // 99-value text is an H3.6M file: its rotations are in the files' transposed convention.
  layout.h36m_convention = info.pose_dim() == data::kH36mPoseDim;
  read.text_layout = layout;
  data::MotionFile f = data::read_motion(path, read);
  if (f.format == data::MotionFormat::kBvh) rig.apply_to(f.clip.skeleton);
  if (f.clip.frame_count() < 2) throw InputError(path.string(), "needs at least 2 frames");
  return f;
}

/// A file at another frame rate than the model's (as the node takes such a stream): its poses at
/// the model's rate, and how far its last frame is past the last of those.
struct AtModelRate {
  kinematics::PoseSequence poses;
  double offset_s = 0;
};

AtModelRate at_model_rate(const kinematics::PoseClip& clip, double model_frame_time_s) {
  if (kinematics::same_frame_rate(clip.frame_time_s, model_frame_time_s)) return {clip.poses, 0.0};
  AtModelRate out{kinematics::resample(clip.poses, clip.frame_time_s, model_frame_time_s), 0.0};
  out.offset_s = static_cast<double>(clip.poses.rows() - 1) * clip.frame_time_s -
                 static_cast<double>(out.poses.rows() - 1) * model_frame_time_s;
  return out;
}

/// "FILE" or "FILE:FROM:TO" (frames FROM .. TO-1 of the file).
struct ClipSpec {
  fs::path path;
  std::optional<std::pair<int, int>> range;
};

ClipSpec parse_clip(const std::string& text) {
  ClipSpec spec{text, std::nullopt};
  const auto c2 = text.rfind(':');
  if (c2 == std::string::npos || c2 == 0) return spec;
  const auto c1 = text.rfind(':', c2 - 1);
  if (c1 == std::string::npos) return spec;
  int from = 0, to = 0;
  const char* b1 = text.data() + c1 + 1;
  const char* e1 = text.data() + c2;
  const char* b2 = text.data() + c2 + 1;
  const char* e2 = text.data() + text.size();
  const auto r1 = std::from_chars(b1, e1, from), r2 = std::from_chars(b2, e2, to);
  if (r1.ec != std::errc() || r1.ptr != e1 || r2.ec != std::errc() || r2.ptr != e2) return spec;  // a ':' in the name
  spec.path = text.substr(0, c1);
  spec.range = std::make_pair(from, to);
  return spec;
}

/// The clip's frames of its file. @throws InputError for a range outside the file.
data::MotionFile read_clip(const ClipSpec& spec, const model::MotionModel& model, const RigOptions& rig,
                           const char* what) {
  data::MotionFile m = read_motion(spec.path, model, rig);
  if (spec.range) {
    const auto [from, to] = *spec.range;
    kinematics::PoseSequence& poses = m.clip.poses;
    if (from < 0 || to > poses.rows() || to - from < 2)
      throw InputError(spec.path.string(), std::string(what) + " range " + std::to_string(from) + ":" +
                                               std::to_string(to) + " is not within the file's " +
                                               std::to_string(poses.rows()) + " frames (or shorter than 2)");
    poses = poses.middleRows(from, to - from).eval();
  }
  return m;
}

struct PredictOptions {
  std::string model_dir;
  std::vector<std::string> contexts;
  std::string demo;
  std::string out;
  int frames = 25;
  int threads = 1;
  bool include_context = false;
  int adapt_steps = model::AdaptOptions{}.steps;  // test-time adaptation to --demo (0: b alone)
  RigOptions rig;
};

void run_predict(const PredictOptions& opt) {
  auto model = model::MotionModel::load(opt.model_dir);
  const auto& cfg = model.info().config;

  // Inputs: files (FILE or FILE:FROM:TO), or every .bvh/.txt of a directory.
  std::vector<ClipSpec> inputs;
  bool batch = opt.contexts.size() > 1;
  for (const auto& c : opt.contexts) {
    if (fs::is_directory(c)) {
      batch = true;
      std::vector<fs::path> found;
      for (const auto& e : fs::directory_iterator(c)) {
        if (e.is_regular_file() && data::motion_format_of(e.path())) found.push_back(e.path());
      }
      std::sort(found.begin(), found.end());
      if (found.empty()) throw InputError(c, "no .bvh or .txt files in the directory");
      for (const auto& f : found) inputs.push_back({f, std::nullopt});
    } else {
      const ClipSpec spec = parse_clip(c);
      if (!fs::exists(spec.path)) throw InputError(spec.path.string(), "context file not found");
      inputs.push_back(spec);
    }
  }
  if (batch) {
    std::error_code ec;
    fs::create_directories(opt.out, ec);
    if (ec || !fs::is_directory(opt.out))
      throw InputError(opt.out, "with several contexts --out must name a directory (cannot create it)");
  }

  // The demonstration, when given: b (and the adapted decoder) once for all contexts, as
  // `stylecast eval style` and the node do (MotionModel::adapt).
  std::optional<Eigen::VectorXf> b;
  std::optional<model::Adaptation> adapted;
  kinematics::PoseSequence demo_rows;  // what a demonstration memory reads (ModelConfig::memory_from_demo)
  if (!opt.demo.empty()) {
    const data::MotionFile demo_file = read_clip(parse_clip(opt.demo), model, opt.rig, "demo");
    const auto demo_retarget = retargeting_for(demo_file.clip.skeleton, model.info().skeleton, opt.rig, opt.demo);
    const kinematics::PoseSequence demo_poses = at_model_rate(demo_file.clip, model.info().frame_time_s).poses;
    const kinematics::PoseSequence demo = demo_retarget ? demo_retarget->to_model.apply_poses(demo_poses) : demo_poses;
    if (opt.adapt_steps > 0) {
      const auto ao = model::AdaptOptions::with_steps(opt.adapt_steps);
      if (demo.rows() < ao.min_demo_frames(cfg.window))
        throw InputError(opt.demo, "the demonstration has " + std::to_string(demo.rows()) + " frames; adapting needs " +
                                       std::to_string(ao.min_demo_frames(cfg.window)) + " (or --adapt-steps 0)");
      adapted.emplace(model.adapt(demo, ao));
      b = adapted->b;
      std::cerr << "adapted to the demonstration in " << adapted->seconds << " s (" << adapted->steps
                << " steps, L1 " << adapted->loss_before << " -> " << adapted->loss_after << ")\n";
    } else {
      b = model.encode_behavior(demo);
    }
    demo_rows = demo;
  }
  const model::MotionModel& generator = adapted ? adapted->model : model;

  for (const auto& spec : inputs) {
    const fs::path& input = spec.path;
    const data::MotionFile ctx = read_clip(spec, model, opt.rig, "context");
    // Another rig: its frames onto the model's skeleton, the prediction back onto its.
    const std::optional<Retargeting> retarget =
        ctx.format == data::MotionFormat::kBvh ? retargeting_for(ctx.clip.skeleton, model.info().skeleton, opt.rig, input.string())
                                               : std::nullopt;
    if (retarget) std::cerr << input.string() << ": retargeted onto the model's skeleton: " << retarget->describe << "\n";
    // Another frame rate: the model sees the file resampled to its own, and its frames are carried
    // back to the file's rate from the file's last frame on (kinematics::continue_at_rate, as
    // the node does for a stream).
    const double mft = model.info().frame_time_s, ft = ctx.clip.frame_time_s;
    const bool resampled = ctx.format == data::MotionFormat::kBvh && !kinematics::same_frame_rate(ft, mft);
    if (resampled)
      std::cerr << input.string() << ": " << kinematics::resampling_note(ft, mft) << "\n";
    const AtModelRate at_rate = resampled ? at_model_rate(ctx.clip, mft) : AtModelRate{ctx.clip.poses, 0.0};
    // The policy reads the last `history` frames; b (prediction) the first demo_length frames
    // of what it is given: give it the most recent max(history, demo_length) frames.
    const Eigen::Index keep = std::min<Eigen::Index>(at_rate.poses.rows(), std::max(cfg.history, cfg.demo_length));
    kinematics::PoseSequence history = at_rate.poses.bottomRows(keep);
    if (retarget) history = retarget->to_model.apply_poses(history);
    const int model_frames =
        resampled ? static_cast<int>(std::ceil((at_rate.offset_s + opt.frames * ft) / mft - 1e-6)) : opt.frames;
    kinematics::PoseSequence result =
        b ? generator.rollout_with_demo(history, *b, model_frames, &demo_rows) : model.predict(history, model_frames);
    if (resampled)
      result = kinematics::continue_at_rate(history.bottomRows(1).transpose(), result, mft, at_rate.offset_s, ft, opt.frames);
    if (retarget) result = retarget->back.apply_poses(result);
    if (opt.include_context) {
      kinematics::PoseSequence both(ctx.clip.poses.rows() + result.rows(), ctx.clip.poses.cols());
      both << ctx.clip.poses, result;
      result = std::move(both);
    }
    const fs::path out = batch ? fs::path(opt.out) / input.filename() : fs::path(opt.out);
    data::write_motion(out, ctx, result);
    std::cerr << (b ? "generated " : "predicted ") << opt.frames << " frames from " << input.string() << " -> "
              << out.string() << "\n";
  }
}

}  // namespace

void add_predict_commands(CLI::App& app) {
  auto opt = std::make_shared<PredictOptions>();
  CLI::App* cmd = app.add_subcommand(
      "predict",
      "Predict the next frames of a motion with a trained model, or, with --demo, generate them in the\n"
      "style of a demonstration (one-shot imitation). Contexts are BVH files (the model's skeleton or one\n"
      "it can be retargeted from; another frame rate is resampled, and --frames are the file's) or H3.6M\n"
      "exp-map .txt files (99 values a line, used frame by frame at the model's rate:\n"
      "25 fps for models/h36m, so give already downsampled frames). The output has the context's format and\n"
      "skeleton. Several --context options or a directory: --out is a directory receiving one file per\n"
      "input, same base name; the model is loaded once.\n"
      "Exit codes: 0 done, 1 bad input (unreadable or mismatching file or model), 2 bad arguments.");
  cmd->add_option("--model", opt->model_dir, "Model directory (model.json + weights.pt), e.g. models/h36m")
      ->required();
  cmd->add_option("--context", opt->contexts,
                  "Observed motion: a .bvh or .txt FILE[:FROM:TO] (frames FROM..TO-1), or a directory of them")
      ->required();
  cmd->add_option("--frames", opt->frames, "Frames to predict or generate")->check(stylecast::cli::positive());
  cmd->add_option("--demo", opt->demo,
                  "Demonstration FILE[:FROM:TO] (frames FROM..TO-1): generate in its style instead of predicting");
  cmd->add_option("--adapt-steps", opt->adapt_steps,
                  "With --demo: adapt the decoder to the demonstration with this many gradient steps first "
                  "(docs/MODEL.md; 0: b alone)")
      ->capture_default_str()->check(stylecast::cli::in_range(0, 10000));
  cmd->add_option("--out", opt->out, "Output file (one context) or directory (several)")->required();
  cmd->add_flag("--include-context", opt->include_context, "Write the context frames before the predicted ones");
  add_rig_options(cmd, opt->rig);  // BVH on another rig's skeleton: retargeted, written back on it
  cmd->add_option("--threads", opt->threads, "Inference threads")->check(stylecast::cli::positive());
  cmd->callback([opt] {
    model::set_inference_threads(opt->threads);
    run_predict(*opt);
  });
}

}  // namespace stylecast::tools
