#pragma once
// The directory of a trained network (a model, a style classifier): a JSON metadata file and
// weights.pt, a libtorch archive of named tensors. Written and read here only, so both kinds
// save atomically and refuse corrupt weights the same way.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace stylecast::model {

using NamedTensors = std::vector<std::pair<std::string, torch::Tensor>>;

/// Writes dir/<metadata_name> and dir/weights.pt through temporary names, so an interrupted
/// save never leaves a torn directory. `kind` ("model", "classifier") names it in errors.
/// `write_portable`, when given, writes weights.bin (parameters.hpp) to the temporary path it
/// is passed, moved into place with the others.
/// @throws InputError naming the file or directory that cannot be written.
void write_network_directory(const std::filesystem::path& dir, const std::string& metadata_name,
                             const nlohmann::json& metadata, const NamedTensors& parameters, const std::string& kind,
                             const std::function<void(const std::filesystem::path&)>& write_portable = {});

/// Fills `parameters` from weights.pt: the archive's structure and CRCs checked first
/// (weights_archive.hpp), then every name present with the shape the metadata implies. What
/// libtorch's reader throws on a corrupt file becomes "corrupt weights".
/// @throws InputError naming `weights_path`.
void read_weights(const std::filesystem::path& weights_path, const NamedTensors& parameters,
                  const std::string& metadata_name);

}  // namespace stylecast::model
