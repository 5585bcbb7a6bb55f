// model.json and the skeleton as JSON (model_json.hpp): no libtorch here.
#include "model_json.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>

#include "stylecast/kinematics/pose_vector.hpp"

namespace stylecast::model {
namespace {

using json = nlohmann::json;

constexpr int kFormatVersion = 1;
// Bounds of model.json's sizes (json_config, skeleton_from_json).
constexpr int kMaxUnits = 2048;     // hidden, behavior_hidden, latent
constexpr int kMaxFrames = 100000;  // history, window, horizon, demo lengths
constexpr int kMaxMemoryQuery = 128;  // the query and key maps read memory_query x D values
constexpr int kMaxJoints = 10000;

}  // namespace

json float_vector_json(const Eigen::VectorXf& v) { return std::vector<float>(v.data(), v.data() + v.size()); }

Eigen::VectorXf json_float_vector(const json& j) {
  const auto v = j.get<std::vector<float>>();
  return Eigen::Map<const Eigen::VectorXf>(v.data(), static_cast<Eigen::Index>(v.size()));
}

json rotation_references_json(const std::vector<Eigen::Vector3d>& references) {
  json refs = json::array();
  for (const auto& r : references) refs.push_back({r.x(), r.y(), r.z()});
  return refs;
}

std::vector<Eigen::Vector3d> json_rotation_references(const json& j) {
  std::vector<Eigen::Vector3d> references;
  for (const auto& r : j) {
    const auto v = r.get<std::vector<double>>();
    if (v.size() != 3) throw std::invalid_argument("a rotation reference needs 3 values");
    references.emplace_back(v[0], v[1], v[2]);
  }
  return references;
}

json training_summary_json(const std::string& training_json) {
  try {
    return json::parse(training_json);
  } catch (const json::exception&) {
    return training_json;
  }
}

void validate_info(const ModelInfo& info) {
  info.skeleton.validate();
  const auto& n = info.normalisation;
  const int P = info.model_dim();
  const auto D = static_cast<Eigen::Index>(n.dims.size());
  if (D == 0) throw std::invalid_argument("model: no modelled dimensions");
  if (n.mean.size() != D || n.std.size() != D || n.velocity_std.size() != D)
    throw std::invalid_argument("model: normalisation sizes differ from the number of modelled dims");
  for (Eigen::Index i = 0; i < D; ++i) {
    if (n.dims[i] < 0 || n.dims[i] >= P || (i > 0 && n.dims[i] <= n.dims[i - 1]))
      throw std::invalid_argument("model: modelled dims must be ascending indices below " + std::to_string(P));
    if (!(n.std[i] > 0) || !(n.velocity_std[i] > 0) || !std::isfinite(n.mean[i]))
      throw std::invalid_argument("model: normalisation std must be positive and finite");
  }
  const auto& c = info.config;
  if (c.hidden < 1 || c.behavior_hidden < 1 || c.latent < 1 || c.history < 2 || c.window < 1 || c.horizon < 1 ||
      c.demo_length < 2 || c.demo_min < 2)
    throw std::invalid_argument("model: configuration sizes must be positive (history, demo_length >= 2)");
  if (!(info.frame_time_s > 0)) throw std::invalid_argument("model: frame time must be positive");
  if (c.memory_keys < 0 || c.memory_query < 1)
    throw std::invalid_argument("model: memory_keys must be >= 0 and memory_query >= 1");
  if (c.has_memory() && !c.memory_from_demo && c.encoder_runs_on())
    throw std::invalid_argument("model: a history memory needs a model that re-encodes its last `history` frames "
                                "(history_max = history)");
  if (c.has_memory() && !c.memory_from_demo && c.memory_slots(c.history) < 1)
    throw std::invalid_argument("model: a history memory needs history > memory_query + window");
  if (c.has_memory() && c.memory_from_demo && (c.memory_slots(c.demo_min) < 1 || c.history <= c.memory_query))
    throw std::invalid_argument("model: a demonstration memory needs demo_min > memory_query + window and "
                                "history > memory_query");
  if (c.memory_residual && !c.has_memory())
    throw std::invalid_argument("model: memory_residual needs a memory (memory_keys > 0)");
  if (c.local_motion != c.canonicalise)
    throw std::invalid_argument(c.canonicalise ? "model: canonicalise without local_motion is the first locomotion models' "
                                                 "representation (re-encoding every window), no longer read: retrain"
                                               : "model: local_motion needs canonicalise");
  if (!n.rotation_references.empty() && static_cast<int>(n.rotation_references.size()) != info.skeleton.joint_count())
    throw std::invalid_argument("model: one rotation reference per joint");
  for (const auto& r : n.rotation_references)
    if (!r.allFinite()) throw std::invalid_argument("model: rotation references must be finite");
  if (c.local_motion) {
    const auto t = kinematics::trajectory_dims(info.skeleton);
    for (int k : {t.forward, t.side, t.heading})
      if (std::find(n.dims.begin(), n.dims.end(), k) == n.dims.end())
        throw std::invalid_argument("model: local motion needs the trajectory dims modelled (dim " +
                                    std::to_string(k) + " is not)");
  }
}


namespace {

json config_json(const ModelConfig& c) {
  return {{"hidden", c.hidden},           {"behavior_hidden", c.behavior_hidden},
          {"latent", c.latent},           {"history", c.history},
          {"window", c.window},           {"horizon", c.horizon},
          {"demo_length", c.demo_length}, {"demo_min", c.demo_min},
          {"canonicalise", c.canonicalise}, {"drop_global", c.drop_global},
          {"local_motion", c.local_motion}, {"history_max", c.history_max},
          {"memory_keys", c.memory_keys}, {"memory_query", c.memory_query},
          {"memory_source", c.memory_from_demo ? "demo" : "history"}, {"memory_residual", c.memory_residual},
          {"foot_planting_mm", c.foot_planting_mm}};
}

ModelConfig json_config(const json& j) {
  ModelConfig c;
  // Upper bounds far above any model we train, so that a corrupt file cannot make the loader
  // allocate networks of terabytes before weights.pt is even read (found by fuzz_model_dir).
  c.hidden = json_int(j.at("hidden"), "hidden", 1, kMaxUnits);
  c.behavior_hidden = json_int(j.at("behavior_hidden"), "behavior_hidden", 1, kMaxUnits);
  c.latent = json_int(j.at("latent"), "latent", 1, kMaxUnits);
  c.history = json_int(j.at("history"), "history", 2, kMaxFrames);
  c.window = json_int(j.at("window"), "window", 1, kMaxFrames);
  c.horizon = json_int(j.at("horizon"), "horizon", 1, kMaxFrames);
  c.demo_length = json_int(j.at("demo_length"), "demo_length", 2, kMaxFrames);
  c.demo_min = json_int(j.at("demo_min"), "demo_min", 2, kMaxFrames);
  c.canonicalise = j.at("canonicalise").get<bool>();
  c.drop_global = j.at("drop_global").get<bool>();
  c.local_motion = j.value("local_motion", false);  // absent in the first models
  if (j.contains("history_max")) c.history_max = json_int(j.at("history_max"), "history_max", 0, kMaxFrames);
  if (j.contains("memory_keys")) c.memory_keys = json_int(j.at("memory_keys"), "memory_keys", 0, kMaxUnits);
  if (j.contains("memory_query")) c.memory_query = json_int(j.at("memory_query"), "memory_query", 1, kMaxMemoryQuery);
  if (j.contains("memory_source")) {
    const std::string source = j.at("memory_source").get<std::string>();
    if (source != "history" && source != "demo")
      throw std::invalid_argument("model: memory_source must be history or demo, not '" + source + "'");
    c.memory_from_demo = source == "demo";
  }
  c.memory_residual = j.value("memory_residual", false);  // absent before session 15
  if (j.contains("foot_planting_mm")) {  // absent before session 16
    c.foot_planting_mm = j.at("foot_planting_mm").get<double>();
    if (!(c.foot_planting_mm >= 0 && c.foot_planting_mm <= 1e4))
      throw std::invalid_argument("model: foot_planting_mm must be 0 to 10000 (mm a frame)");
  }
  return c;
}

}  // namespace

json skeleton_to_json(const kinematics::Skeleton& s) {
  json joints = json::array();
  for (int j = 0; j < s.joint_count(); ++j) {
    json joint{{"name", s.joint_names[j]},
               {"parent", s.parents[j]},
               {"offset", {s.offsets[j].x(), s.offsets[j].y(), s.offsets[j].z()}},
               {"rotation_order", kinematics::to_string(s.rotation_orders[j])}};
    if (s.end_sites[j]) joint["end_site"] = {s.end_sites[j]->x(), s.end_sites[j]->y(), s.end_sites[j]->z()};
    joints.push_back(joint);
  }
  return {{"joints", joints},
          {"translation_joint", s.translation_joint},
          {"up_axis", s.up_axis},
          {"length_unit", s.length_unit},
          {"stable_id", std::to_string(s.stable_id())}};
}

int json_int(const json& j, const std::string& what, int lo, int hi) {
  const auto fail = [&] {
    return std::invalid_argument(what + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                 "], not " + j.dump());
  };
  if (!j.is_number_integer()) throw fail();
  if (j.is_number_unsigned()) {
    const auto v = j.get<std::uint64_t>();
    if (v > static_cast<std::uint64_t>(std::max(hi, 0)) || static_cast<std::int64_t>(v) < lo) throw fail();
    return static_cast<int>(v);
  }
  const auto v = j.get<std::int64_t>();
  if (v < lo || v > hi) throw fail();
  return static_cast<int>(v);
}

std::vector<int> json_ints(const json& j, const std::string& what, int lo, int hi) {
  if (!j.is_array()) throw std::invalid_argument(what + " must be a list of integers");
  std::vector<int> out;
  out.reserve(j.size());
  for (const auto& v : j) out.push_back(json_int(v, what, lo, hi));
  return out;
}

kinematics::Skeleton skeleton_from_json(const json& j) {
  kinematics::Skeleton s;
  for (const auto& joint : j.at("joints")) {
    s.joint_names.push_back(joint.at("name").get<std::string>());
    s.parents.push_back(json_int(joint.at("parent"), "a joint's parent", -1, kMaxJoints));
    const auto o = joint.at("offset").get<std::vector<double>>();
    if (o.size() != 3) throw std::invalid_argument("offset of " + s.joint_names.back() + " needs 3 values");
    s.offsets.emplace_back(o[0], o[1], o[2]);
    const auto order = kinematics::parse_euler_order(joint.at("rotation_order").get<std::string>());
    if (!order) throw std::invalid_argument("bad rotation order of " + s.joint_names.back());
    s.rotation_orders.push_back(*order);
    if (joint.contains("end_site")) {
      const auto e = joint.at("end_site").get<std::vector<double>>();
      if (e.size() != 3) throw std::invalid_argument("end site of " + s.joint_names.back() + " needs 3 values");
      s.end_sites.emplace_back(Eigen::Vector3d(e[0], e[1], e[2]));
    } else {
      s.end_sites.emplace_back(std::nullopt);
    }
  }
  s.translation_joint = json_int(j.at("translation_joint"), "translation_joint", 0, kMaxJoints);
  s.up_axis = json_int(j.at("up_axis"), "up_axis", 0, 2);
  s.length_unit = j.at("length_unit").get<std::string>();
  s.validate();
  return s;
}

json model_info_to_json(const ModelInfo& info, long parameters) {
  json j{{"format", "stylecast-motion-model"},
         {"format_version", kFormatVersion},
         {"frame_time_s", info.frame_time_s},
         {"skeleton", skeleton_to_json(info.skeleton)},
         {"config", config_json(info.config)},
         {"parameters", parameters},
         {"normalisation",
          {{"dims", info.normalisation.dims},
           {"mean", float_vector_json(info.normalisation.mean)},
           {"std", float_vector_json(info.normalisation.std)},
           {"velocity_std", float_vector_json(info.normalisation.velocity_std)}}}};
  if (!info.normalisation.rotation_references.empty())
    j["normalisation"]["rotation_references"] = rotation_references_json(info.normalisation.rotation_references);
  j["training"] = training_summary_json(info.training_json);
  return j;
}

ModelInfo model_info_from_json(const json& j) {
  ModelInfo info;
  if (j.value("format", "") != "stylecast-motion-model")
    throw std::invalid_argument("not a stylecast model (\"format\" is not \"stylecast-motion-model\")");
  info.format_version = json_int(j.at("format_version"), "format_version", 0, std::numeric_limits<int>::max());
  if (info.format_version != kFormatVersion)
    throw std::invalid_argument("format version " + std::to_string(info.format_version) + ", this build reads " +
                                std::to_string(kFormatVersion));
  info.frame_time_s = j.at("frame_time_s").get<double>();
  info.skeleton = skeleton_from_json(j.at("skeleton"));
  if (j.at("skeleton").contains("stable_id") &&
      j.at("skeleton").at("stable_id").get<std::string>() != std::to_string(info.skeleton.stable_id()))
    throw std::invalid_argument("skeleton stable_id does not match its joints (edited or corrupt)");
  info.config = json_config(j.at("config"));
  // Models trained before config.history_max say it in their training summary only.
  if (!j.at("config").contains("history_max") && j.contains("training") && j.at("training").is_object() &&
      j.at("training").contains("history_max"))
    info.config.history_max = json_int(j.at("training").at("history_max"), "training.history_max", 0, kMaxFrames);
  const auto& n = j.at("normalisation");
  info.normalisation.dims = json_ints(n.at("dims"), "normalisation.dims", 0, std::numeric_limits<int>::max());
  info.normalisation.mean = json_float_vector(n.at("mean"));
  info.normalisation.std = json_float_vector(n.at("std"));
  info.normalisation.velocity_std = json_float_vector(n.at("velocity_std"));
  if (n.contains("rotation_references"))
    info.normalisation.rotation_references = json_rotation_references(n.at("rotation_references"));
  info.training_json = j.contains("training") ? j.at("training").dump() : "{}";
  validate_info(info);
  return info;
}

}  // namespace stylecast::model
