// stylecast render: stick figures of motions side by side over time, as a PNG.
#include <algorithm>
#include <cctype>
#include <filesystem>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "stylecast/common/cli.hpp"
#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/data/motion_file.hpp"
#include "stylecast/kinematics/pose_vector.hpp"
#include "stylecast/render/stick_figure.hpp"

namespace stylecast::tools {
namespace {

namespace fs = std::filesystem;

struct RenderOptions {
  std::vector<std::string> bvh_files;
  std::vector<std::string> txt_files;
  std::vector<std::string> inputs;  // every --bvh and --txt in command-line order, filled after parsing
  std::vector<bool> input_is_bvh;
  std::string skeleton;
  double fps = 0.0;
  std::string frames;
  int observed = -1;
  std::vector<std::string> labels;
  std::string title;
  double figure_height_px = 150.0;
  std::string out;
  bool json = false;
};

/// The frames of `spec` for these motions; the end must lie within every motion.
std::vector<int> select_frames(const std::string& spec, const std::vector<render::StickMotion>& motions) {
  if (spec.empty()) return {};  // the library's default: up to 12 frames over the shortest motion
  const data::FrameRange range = data::FrameRange::parse(spec, "--frames");
  const render::StickMotion* shortest = &motions.front();
  for (const auto& m : motions)
    if (m.frame_count() < shortest->frame_count()) shortest = &m;
  const int n = shortest->frame_count();
  const int end = range.end_for(n);
  if (end > n)
    throw InputError("--frames", "'" + spec + "' reaches frame " + std::to_string(end - 1) + ", but " +
                                     shortest->label + " has " + std::to_string(n) + " frames (0.." +
                                     std::to_string(n - 1) + ")");
  std::vector<int> frames = range.frames_of(n);
  if (frames.empty())
    throw InputError("--frames", "'" + spec + "' selects no frames (a must be less than b; the shortest motion has " +
                                     std::to_string(n) + " frames)");
  return frames;
}

render::StickMotion load_pose_text(const RenderOptions& opt, const std::string& path) {
  data::MotionReadOptions read;
  read.format = data::MotionFormat::kPoseText;
  if (!opt.skeleton.empty()) read.text_layout = data::pose_text_layout_of(opt.skeleton);
  read.text_fps = opt.fps;
  read.text_layout_hint = "--skeleton FILE.bvh";
  return render::stick_motion(data::read_motion(path, read).clip, fs::path(path).stem().string());
}

void run_render(const RenderOptions& opt) {
  if (opt.inputs.empty()) {
    std::cerr << "stylecast: render: give at least one motion (--bvh FILE or --txt FILE)\n";
    throw ExitRequest{2};
  }
  if ((!opt.skeleton.empty() || opt.fps > 0.0) && opt.txt_files.empty()) {
    std::cerr << "stylecast: render: --skeleton and --fps apply to --txt inputs only\n";
    throw ExitRequest{2};
  }
  if (!opt.labels.empty() && opt.labels.size() != opt.inputs.size()) {
    std::cerr << "stylecast: render: " << opt.labels.size() << " labels for " << opt.inputs.size() << " motions\n";
    throw ExitRequest{2};
  }
  std::string ext = fs::path(opt.out).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext != ".png") {
    std::cerr << "stylecast: render: --out " << opt.out << ": only PNG output (.png)\n";
    throw ExitRequest{2};
  }

  std::vector<render::StickMotion> motions;
  for (std::size_t i = 0; i < opt.inputs.size(); ++i) {
    const std::string& path = opt.inputs[i];
    motions.push_back(opt.input_is_bvh[i] ? render::stick_motion(bvh::read_file(path), fs::path(path).stem().string())
                                          : load_pose_text(opt, path));
    if (!opt.labels.empty()) motions.back().label = opt.labels[i];
    if (opt.observed >= 0) {
      if (opt.observed > motions.back().frame_count())
        throw InputError(path, "--observed " + std::to_string(opt.observed) + " is more than its " +
                                   std::to_string(motions.back().frame_count()) + " frames");
      motions.back().observed_frames = opt.observed;
    }
  }

  render::StickFigureOptions options;
  options.frames = select_frames(opt.frames, motions);
  options.title = opt.title;
  options.figure_height_px = opt.figure_height_px;
  const render::StickFigureLayout layout = render::render_stick_figures(motions, options, opt.out);
  const std::size_t columns = layout.cells.size() / motions.size();
  if (opt.json) {
    nlohmann::ordered_json out;
    out["out"] = opt.out;
    out["width_px"] = layout.width_px;
    out["height_px"] = layout.height_px;
    out["pixels_per_metre"] = layout.pixels_per_metre;
    out["frames"] = nlohmann::ordered_json::array();
    for (std::size_t c = 0; c < columns; ++c) out["frames"].push_back(layout.cells[c].frame);
    out["rows"] = nlohmann::ordered_json::array();
    for (std::size_t r = 0; r < motions.size(); ++r)
      out["rows"].push_back({{"label", motions[r].label},
                             {"file", opt.inputs[r]},
                             {"frame_count", motions[r].frame_count()},
                             {"frame_time_s", motions[r].frame_time_s},
                             {"observed_frames",
                              motions[r].observed_frames < 0 ? motions[r].frame_count() : motions[r].observed_frames}});
    std::cout << out.dump() << "\n";
    return;
  }
  std::cout << "wrote " << opt.out << " (" << layout.width_px << "x" << layout.height_px << " px, " << motions.size()
            << (motions.size() == 1 ? " row, " : " rows, ") << columns << (columns == 1 ? " frame)\n" : " frames)\n");
}

}  // namespace

void add_render_commands(CLI::App& app) {
  auto opt = std::make_shared<RenderOptions>();
  CLI::App* render =
      app.add_subcommand("render", "Draw stick figures of one or more motions side by side over time (PNG)");
  render->footer(
      "One row per motion (in command-line order), the chosen frames left to right. Each figure stands in\n"
      "its own column: the root's horizontal position is removed, its vertical motion kept. Side view:\n"
      "the skeleton's up axis vertical, seen perpendicular to the mean walking direction (the walk goes\n"
      "right). The first --observed frames of each motion are drawn grey-blue (observed), the rest\n"
      "orange-red (generated); left limbs lighter, right limbs darker. Time in seconds under the columns.\n"
      "Pose-vector .txt inputs: the canonical layout of kinematics/pose_vector.hpp with --skeleton's\n"
      "skeleton and frame rate, or without it 99-value H3.6M poses (H3.6M skeleton, 25 fps; raw files are\n"
      "50 fps: --fps 50).\n"
      "Example:\n"
      "  stylecast render --bvh walk_normal_001.bvh --bvh walk_elderly_001.bvh --frames 0:90:10 \\\n"
      "                   --observed 40 --title 'Walking styles' --out walks.png\n"
      "Exit codes: 0 written, 1 unreadable or malformed input, frames out of range, unwritable output;\n"
      "other non-zero codes: bad arguments.");
  auto* bvh_opt = render->add_option("--bvh", opt->bvh_files, "A BVH motion (one row); repeat for more rows")
                      ->option_text("FILE")
                      ->allow_extra_args(false)
                      ->check(CLI::ExistingFile);
  auto* txt_opt =
      render->add_option("--txt", opt->txt_files, "A pose-vector text motion (one row); repeat for more rows")
          ->option_text("FILE")
          ->allow_extra_args(false)
          ->check(CLI::ExistingFile);
  render->add_option("--skeleton", opt->skeleton, "BVH file whose skeleton and frame time --txt inputs take")
      ->option_text("FILE.bvh")
      ->check(CLI::ExistingFile);
  render->add_option("--fps", opt->fps, "Frame rate of --txt inputs (overrides the skeleton's)")
      ->check(stylecast::cli::positive());
  render
      ->add_option(
          "--frames", opt->frames,
          "Frames a:b:step drawn in every row (b exclusive; default: up to 12 frames over the shortest motion)")
      ->option_text("a:b:step");
  render
      ->add_option("--observed", opt->observed,
                   "The first N frames of each motion are observed (real), the rest generated (default: all observed)")
      ->option_text("N")
      ->check(stylecast::cli::non_negative());
  render->add_option("--labels", opt->labels, "Row labels, comma-separated, one per motion (default: file stems)")
      ->delimiter(',')
      ->option_text("A,B,...");
  render->add_option("--title", opt->title, "Title above the picture")->option_text("TEXT");
  render->add_option("--figure-height", opt->figure_height_px, "Height of the tallest figure in pixels (default 150)")
      ->option_text("PX")
      ->check(stylecast::cli::in_range(20.0, 1000.0));
  render->add_option("--out", opt->out, "Output PNG file")->option_text("FILE.png")->required();
  render->add_flag("--json", opt->json,
                   "Print one JSON object instead of the summary line: {out, width_px, height_px, pixels_per_metre, "
                   "frames, rows: [{label, file, frame_count, frame_time_s, observed_frames}]}");
  render->callback([opt, render, bvh_opt, txt_opt] {
    // Rows in command-line order, --bvh and --txt interleaved as given.
    opt->inputs.clear();
    opt->input_is_bvh.clear();
    std::size_t next_bvh = 0, next_txt = 0;
    for (const CLI::Option* o : render->parse_order()) {
      if (o == bvh_opt && next_bvh < opt->bvh_files.size()) {
        opt->inputs.push_back(opt->bvh_files[next_bvh++]);
        opt->input_is_bvh.push_back(true);
      } else if (o == txt_opt && next_txt < opt->txt_files.size()) {
        opt->inputs.push_back(opt->txt_files[next_txt++]);
        opt->input_is_bvh.push_back(false);
      }
    }
    run_render(*opt);
  });
}

}  // namespace stylecast::tools
