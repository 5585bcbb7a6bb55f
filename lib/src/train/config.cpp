// Trainer configuration (YAML) and data loading: no torch here (fast to compile).
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include "stylecast/common/error.hpp"
#include "stylecast/common/fnv1a.hpp"
#include "stylecast/common/yaml_keys.hpp"
#include "stylecast/data/h36m.hpp"
#include "stylecast/data/pose_text.hpp"
#include "stylecast/data/takes.hpp"
#include "stylecast/train/trainer.hpp"

namespace stylecast::train {
namespace {

using yaml::line_of;
using yaml::key_name;

class Reader {
 public:
  Reader(std::string source) : source_(std::move(source)) {}

  void section(const YAML::Node& root, const std::string& name, const std::set<std::string>& keys) {
    const YAML::Node n = root[name];
    if (!n) return;
    if (!n.IsMap()) throw InputError(source_, line_of(n), "'" + name + "' must be a mapping");
    for (const auto& kv : n) {
      const auto key = key_name(kv.first, source_);
      if (!keys.count(key)) {
        std::string known;
        for (const auto& k : keys) known += (known.empty() ? "" : ", ") + k;
        throw InputError(source_, line_of(kv.first), "unknown key '" + name + "." + key + "' (known: " + known + ")");
      }
    }
  }

  template <typename T>
  void get(const YAML::Node& root, const std::string& sec, const std::string& key, T& out) {
    const YAML::Node s = root[sec];
    if (!s) return;
    const YAML::Node n = s[key];
    if (!n) return;
    try {
      out = n.as<T>();
    } catch (const YAML::Exception&) {
      throw InputError(source_, line_of(n), "bad value for '" + sec + "." + key + "'");
    }
  }

  void positive(const std::string& what, double v) {
    if (!(v > 0)) throw InputError(source_, what + " must be positive");
  }

 private:
  std::string source_;
};

bool is_h36m_kind(const std::string& kind) { return kind == "h36m"; }

}  // namespace

TrainerConfig load_config(const std::filesystem::path& path) {
  TrainerConfig c;
  c.source = path;
  c.yaml_text = data::read_file_bytes(path);
  const std::string src = path.string();
  YAML::Node root;
  try {
    root = YAML::Load(c.yaml_text);
  } catch (const YAML::ParserException& e) {
    throw InputError(src, static_cast<std::size_t>(e.mark.line + 1), e.msg);
  }
  if (!root.IsMap()) throw InputError(src, "expected a mapping with data, model and train sections");
  for (const auto& kv : root) {
    const auto key = key_name(kv.first, src);
    if (key != "data" && key != "model" && key != "train")
      throw InputError(src, line_of(kv.first), "unknown section '" + key + "' (known: data, model, train)");
  }
  Reader r(src);
  r.section(root, "data", {"kind", "dir", "subjects", "actions", "leak_free", "val_subjects", "val_fraction",
                           "pattern", "test_fraction", "val_takes_fraction", "exclude_styles"});
  r.section(root, "model", {"hidden", "behavior_hidden", "latent", "history", "window", "horizon", "demo_length",
                            "demo_min", "canonicalise", "drop_global", "local_motion", "memory_keys", "memory_query", "memory_source",
                            "memory_residual", "foot_planting_mm"});
  r.section(root, "train", {"steps", "batch", "lr", "lr_decay", "lr_final", "lr_step_every", "clip", "weight_decay", "augment_time_warp", "augment_amplitude", "augment_posture_rad", "augment_mirror", "lambda_info", "info_loss", "bc_loss", "lambda_style", "history_max",
                            "beta_kl", "validate_every", "validation_samples", "seed", "threads", "max_minutes",
                            "log_every", "checkpoint_every", "checkpoint_dir"});
  auto& d = c.data;
  r.get(root, "data", "kind", d.kind);
  if (d.kind != "h36m" && d.kind != "bvh") throw InputError(src, "data.kind must be h36m or bvh, got '" + d.kind + "'");
  std::string dir;
  r.get(root, "data", "dir", dir);
  if (dir.empty()) throw InputError(src, "data.dir is required");
  d.dir = dir;
  if (d.dir.is_relative()) d.dir = path.parent_path() / d.dir;
  r.get(root, "data", "subjects", d.subjects);
  r.get(root, "data", "actions", d.actions);
  r.get(root, "data", "leak_free", d.leak_free);
  r.get(root, "data", "val_subjects", d.val_subjects);
  r.get(root, "data", "val_fraction", d.val_fraction);
  r.get(root, "data", "pattern", d.pattern);
  r.get(root, "data", "test_fraction", d.test_fraction);
  r.get(root, "data", "val_takes_fraction", d.bvh_val_fraction);
  r.get(root, "data", "exclude_styles", d.exclude_styles);

  auto& m = c.model;
  const bool h36m = is_h36m_kind(d.kind);
  // Defaults by data kind (DESIGN: H3.6M 25 fps, 50 frames of history; Bandai 30 fps, 30).
  m.history = h36m ? 50 : 30;
  m.window = 10;
  m.horizon = h36m ? 25 : 30;
  m.demo_length = h36m ? 50 : 60;
  m.demo_min = h36m ? 25 : 30;
  m.canonicalise = !h36m;
  m.drop_global = h36m;
  m.local_motion = !h36m;
  r.get(root, "model", "hidden", m.hidden);
  r.get(root, "model", "behavior_hidden", m.behavior_hidden);
  r.get(root, "model", "latent", m.latent);
  r.get(root, "model", "history", m.history);
  r.get(root, "model", "window", m.window);
  r.get(root, "model", "horizon", m.horizon);
  r.get(root, "model", "demo_length", m.demo_length);
  r.get(root, "model", "demo_min", m.demo_min);
  r.get(root, "model", "canonicalise", m.canonicalise);
  r.get(root, "model", "drop_global", m.drop_global);
  r.get(root, "model", "local_motion", m.local_motion);
  r.get(root, "model", "memory_keys", m.memory_keys);
  r.get(root, "model", "memory_query", m.memory_query);
  std::string memory_source = "history";
  r.get(root, "model", "memory_source", memory_source);
  if (memory_source != "history" && memory_source != "demo")
    throw InputError(src, "model.memory_source must be history or demo, got '" + memory_source + "'");
  m.memory_from_demo = memory_source == "demo";
  r.get(root, "model", "memory_residual", m.memory_residual);
  r.get(root, "model", "foot_planting_mm", m.foot_planting_mm);
  if (!(m.foot_planting_mm >= 0 && m.foot_planting_mm <= 1e4))
    throw InputError(src, "model.foot_planting_mm must be 0 to 10000 (mm a frame; 0: no planting)");
  if (m.memory_residual && !m.has_memory())
    throw InputError(src, "model.memory_residual needs a memory (model.memory_keys > 0)");
  if (m.memory_keys < 0) throw InputError(src, "model.memory_keys must be >= 0 (0: no history memory)");
  if (m.memory_query < 1 || m.memory_query > 128) throw InputError(src, "model.memory_query must be 1 to 128 frames");
  if (m.local_motion != m.canonicalise)
    throw InputError(src, "model.local_motion and model.canonicalise go together (a canonicalising model reads the "
                          "local-motion layout)");
  for (auto [name, v] : {std::pair{"model.hidden", m.hidden}, {"model.behavior_hidden", m.behavior_hidden},
                         {"model.latent", m.latent}, {"model.window", m.window}, {"model.horizon", m.horizon}})
    r.positive(name, v);
  if (m.history < 2 || m.demo_min < 2 || m.demo_length < m.demo_min)
    throw InputError(src, "model: history and demo_min must be >= 2 and demo_length >= demo_min");

  auto& t = c.train;
  r.get(root, "train", "steps", t.steps);
  r.get(root, "train", "batch", t.batch);
  r.get(root, "train", "lr", t.lr);
  r.get(root, "train", "lr_decay", t.lr_decay);
  r.get(root, "train", "lr_final", t.lr_final);
  r.get(root, "train", "lr_step_every", t.lr_step_every);
  r.get(root, "train", "clip", t.clip);
  r.get(root, "train", "lambda_info", t.lambda_info);
  r.get(root, "train", "info_loss", t.info_loss);
  r.get(root, "train", "bc_loss", t.bc_loss);
  if (t.bc_loss != "std_l1" && t.bc_loss != "frame_l2")
    throw InputError(src, "train.bc_loss must be std_l1 or frame_l2, got '" + t.bc_loss + "'");
  r.get(root, "train", "lambda_style", t.lambda_style);
  r.get(root, "train", "history_max", t.history_max);
  if (t.history_max != 0 && t.history_max < m.history)
    throw InputError(src, "train.history_max must be 0 (model.history) or >= model.history");
  if (m.has_memory() && !m.memory_from_demo && t.history_max > m.history)
    throw InputError(src, "model.memory_keys: a history memory needs a model that re-encodes its last model.history "
                          "frames (train.history_max 0 or = model.history)");
  if (m.has_memory() && !m.memory_from_demo && m.memory_slots(m.history) < 1)
    throw InputError(src, "model.memory_keys: model.history must exceed model.memory_query + model.window");
  if (m.has_memory() && m.memory_from_demo && (m.memory_slots(m.demo_min) < 1 || m.history <= m.memory_query))
    throw InputError(src, "model.memory_source demo: model.demo_min must exceed model.memory_query + model.window, "
                          "and model.history must exceed model.memory_query");
  if (t.info_loss != "l2" && t.info_loss != "contrastive")
    throw InputError(src, "train.info_loss must be l2 or contrastive, got '" + t.info_loss + "'");
  r.get(root, "train", "beta_kl", t.beta_kl);
  r.get(root, "train", "weight_decay", t.weight_decay);
  r.get(root, "train", "augment_time_warp", t.augment_time_warp);
  r.get(root, "train", "augment_amplitude", t.augment_amplitude);
  r.get(root, "train", "augment_posture_rad", t.augment_posture_rad);
  r.get(root, "train", "augment_mirror", t.augment_mirror);
  if (!(t.augment_mirror >= 0 && t.augment_mirror <= 1))
    throw InputError(src, "train: augment_mirror is a probability, in [0, 1]");
  if (t.augment_time_warp < 0 || t.augment_time_warp >= 0.5 || t.augment_amplitude < 0 || t.augment_amplitude >= 1 ||
      t.augment_posture_rad < 0 || t.augment_posture_rad > 0.5)
    throw InputError(src, "train: augment_time_warp must be in [0, 0.5), augment_amplitude in [0, 1), "
                          "augment_posture_rad in [0, 0.5]");
  r.get(root, "train", "validate_every", t.validate_every);
  r.get(root, "train", "validation_samples", t.validation_samples);
  r.get(root, "train", "seed", t.seed);
  r.get(root, "train", "threads", t.threads);
  r.get(root, "train", "max_minutes", t.max_minutes);
  r.get(root, "train", "log_every", t.log_every);
  r.get(root, "train", "checkpoint_every", t.checkpoint_every);
  std::string ckpt;
  r.get(root, "train", "checkpoint_dir", ckpt);
  if (!ckpt.empty()) {
    t.checkpoint_dir = ckpt;
    if (t.checkpoint_dir.is_relative()) t.checkpoint_dir = path.parent_path() / t.checkpoint_dir;
  }
  if (t.lr_decay != "cosine" && t.lr_decay != "step" && t.lr_decay != "none")
    throw InputError(src, "train.lr_decay must be cosine, step or none");
  for (auto [name, v] : {std::pair{"train.steps", static_cast<double>(t.steps)}, {"train.batch", double(t.batch)},
                         {"train.lr", t.lr}, {"train.validate_every", double(t.validate_every)},
                         {"train.validation_samples", double(t.validation_samples)},
                         {"train.threads", double(t.threads)}, {"train.log_every", double(t.log_every)},
                         {"train.checkpoint_every", double(t.checkpoint_every)}})
    r.positive(name, v);
  if (t.lambda_info < 0 || t.lambda_style < 0 || t.beta_kl < 0 || t.clip < 0 || t.max_minutes < 0 || t.weight_decay < 0)
    throw InputError(src, "train: lambda_info, lambda_style, beta_kl, clip, weight_decay and max_minutes must be >= 0");
  return c;
}

TrainingData load_training_data(const TrainerConfig& config) {
  const auto& d = config.data;
  TrainingData out;
  std::ostringstream summary;
  const int min_frames = config.model.history + config.model.horizon;  // longer histories need longer takes
  if (d.kind == "h36m") {
    const auto dir = data::resolve_h36m_dir(d.dir);
    data::H36mSelection sel;
    sel.subjects = d.subjects;
    sel.actions = d.actions;
    data::H36mLoadOptions opt;
    if (d.leak_free) opt.drop_duplicates_of_subjects = {data::kH36mTestSubject};
    if (std::count(d.subjects.begin(), d.subjects.end(), data::kH36mTestSubject))
      throw InputError(config.source.string(), "data.subjects must not contain the test subject S5");
    const auto report = data::load_h36m(dir, sel, opt);
    out.skeleton = data::h36m_skeleton();
    out.frame_time_s = data::kH36mFrameTimeS;
    summary << report.summary();
    for (const auto& s : report.sequences) {
      const bool val = std::count(d.val_subjects.begin(), d.val_subjects.end(), s.take.subject) > 0;
      // Models learn in the project's rotation convention (pose_vector.hpp), the one the node
      // receives on the wire; the files' transposed one stays inside data/ and the benchmark.
      const kinematics::PoseSequence poses = data::h36m_to_canonical(s.poses);
      const auto T = poses.rows();
      if (!val) {
        out.train.push_back({s.take.name(), poses});
        continue;
      }
      const auto n_val = static_cast<Eigen::Index>(std::llround(T * std::clamp(d.val_fraction, 0.0, 1.0)));
      if (n_val >= min_frames) out.validation.push_back({s.take.name() + "[val]", poses.bottomRows(n_val)});
      if (T - n_val >= min_frames) out.train.push_back({s.take.name(), poses.topRows(T - n_val)});
    }
    summary << "; validation: last " << d.val_fraction * 100 << "% of the takes of subjects";
    for (int s : d.val_subjects) summary << " S" << s;
  } else {
    const auto takes = data::list_takes(d.dir, d.pattern);
    if (takes.empty()) throw InputError(d.dir.string(), "no .bvh files");
    data::TakeSplitOptions split_opt;
    split_opt.test_fraction = d.test_fraction;
    const auto split = data::split_takes(takes, split_opt);
    bool first = true;
    int short_takes = 0, excluded = 0;
    for (const auto& take : split.train) {
      if (std::count(d.exclude_styles.begin(), d.exclude_styles.end(), take.label("style"))) {
        ++excluded;  // held out entirely (the unseen-styles model, PROTOCOLS §2)
        continue;
      }
      const auto clip = data::load_take(take);
      if (first) {
        out.skeleton = clip.skeleton;
        out.frame_time_s = clip.frame_time_s;
        first = false;
      } else if (model::skeleton_signature(clip.skeleton) != model::skeleton_signature(out.skeleton)) {
        throw InputError(take.path.string(), "skeleton differs from the first training take's (" +
                                                 split.train.front().file_name + "): one model, one skeleton");
      } else if (std::abs(clip.frame_time_s - out.frame_time_s) > 1e-6) {
        throw InputError(take.path.string(), "frame time differs from the first training take's");
      }
      if (clip.frame_count() < min_frames) {
        ++short_takes;
        continue;
      }
      const bool val = data::is_validation_take(take.file_name, d.bvh_val_fraction);
      (val ? out.validation : out.train).push_back({take.file_name, clip.poses});
    }
    summary << "bvh " << d.dir.string() << ": " << takes.size() << " takes, " << split.train.size() << " train / "
            << split.test.size() << " test (take-level split, test_fraction " << d.test_fraction
            << "); of the train split " << out.train.size() << " train, " << out.validation.size()
            << " validation takes; " << short_takes << " shorter than " << min_frames << " frames skipped";
    if (!d.exclude_styles.empty()) {
      summary << "; styles held out:";
      for (const auto& st : d.exclude_styles) summary << " " << st;
      summary << " (" << excluded << " training takes)";
    }
  }
  if (out.train.empty()) throw InputError(config.source.string(), "no training takes long enough for history + horizon");
  if (out.validation.empty()) throw InputError(config.source.string(), "no validation takes (check val settings)");
  out.summary = summary.str();
  return out;
}

}  // namespace stylecast::train
