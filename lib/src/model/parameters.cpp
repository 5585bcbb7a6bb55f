// The model directory without libtorch (parameters.hpp): model.json and weights.bin.
#include "stylecast/model/parameters.hpp"

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>

#include "model_json.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::model {

std::vector<ParameterShape> parameter_shapes(const ModelInfo& info) {
  const long D = static_cast<long>(info.normalisation.dims.size()), H = info.config.hidden,
             Hb = info.config.behavior_hidden, Z = info.config.latent;
  // The torch modules of lib/src/model/torch (PolicyNet: GRU encoder, GRUCell decoder, Linear
  // head; BehaviorEncoder: GRU, Linear head to mean and log-variance), named as they name them.
  auto gru = [](const std::string& prefix, const std::string& suffix, long in, long hidden) {
    return std::vector<ParameterShape>{{prefix + "weight_ih" + suffix, 3 * hidden, in, 2},
                                       {prefix + "weight_hh" + suffix, 3 * hidden, hidden, 2},
                                       {prefix + "bias_ih" + suffix, 3 * hidden, 1, 1},
                                       {prefix + "bias_hh" + suffix, 3 * hidden, 1, 1}};
  };
  // A history memory: the decoder also reads the attended velocities (D), and the query and key
  // maps read M frames of velocity features.
  const bool memory = info.config.has_memory();
  const long K = info.config.memory_keys, MD = info.config.memory_query * D;
  std::vector<ParameterShape> out;
  if (memory) out.insert(out.end(), {{"policy.memory_query.weight", K, MD, 2}, {"policy.memory_key.weight", K, MD, 2}});
  if (memory && info.config.memory_residual) out.push_back({"policy.memory_gate", D, 1, 1});
  for (auto&& part : {gru("policy.encoder.", "_l0", 2 * D, H), gru("policy.decoder.", "", 2 * D + Z + (memory ? D : 0), H),
                      std::vector<ParameterShape>{{"policy.head.weight", D, H, 2}, {"policy.head.bias", D, 1, 1}},
                      gru("behavior.gru.", "_l0", 2 * D, Hb),
                      std::vector<ParameterShape>{{"behavior.head.weight", 2 * Z, Hb, 2}, {"behavior.head.bias", 2 * Z, 1, 1}}})
    out.insert(out.end(), part.begin(), part.end());
  std::sort(out.begin(), out.end(), [](const ParameterShape& a, const ParameterShape& b) { return a.name < b.name; });
  return out;
}

ModelInfo read_model_info(const std::filesystem::path& dir) {
  const auto json_path = dir / "model.json";
  if (!std::filesystem::is_directory(dir)) throw InputError(dir.string(), "model directory not found");
  std::ifstream is(json_path);
  if (!is) throw InputError(json_path.string(), "cannot open (a model directory holds model.json and its weights)");
  try {
    return model_info_from_json(nlohmann::json::parse(is));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(json_path.string(), std::string("corrupt model metadata: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw InputError(json_path.string(), std::string("invalid model metadata: ") + e.what());
  }
}

ModelParameters load_model_parameters(const std::filesystem::path& dir) {
  ModelParameters out;
  out.info = read_model_info(dir);
  const auto bin = dir / "weights.bin";
  if (!std::filesystem::exists(bin)) {
    if (std::filesystem::exists(dir / "weights.pt"))
      throw InputError(bin.string(), "not found: this model directory has weights.pt only; `stylecast model export " +
                                         dir.string() + "` writes weights.bin beside it");
    throw InputError(bin.string(), "weights file not found");
  }
  out.parameters = read_weights_file(bin, parameter_shapes(out.info));
  return out;
}

}  // namespace stylecast::model
