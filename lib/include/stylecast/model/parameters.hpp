#pragma once
// A trained network's parameters as Eigen values, and a model directory read without libtorch
// (the node's path: runtime/eigen_policy). Implemented in stylecast_model_core, free of torch.
//
// weights.bin, written beside weights.pt by `stylecast train` and `stylecast model export`,
// holds the same named tensors in a format of our own (docs/MODEL.md, "weights.bin"):
//
//   "SCWEIGHT" u32 version (1) u32 count u64 table_bytes
//   table, per tensor: u32 name_bytes, name (UTF-8), u32 rank (1 or 2), u64 size per axis,
//                      u64 offset of its data from the start of the data block
//   zero padding up to a multiple of 64 bytes (so is every tensor's offset)
//   data block: float32, row-major (torch's layout: a numpy reader is np.frombuffer)
//   u32 CRC-32 (zlib's) of every byte before it, "SCWEIGHT"
//
// All integers and floats little-endian. The reader refuses a file whose magic, size, CRC,
// table or any offset is wrong, and one whose names and shapes are not those model.json
// implies (parameter_shapes), with an InputError naming the file.
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "stylecast/model/model_info.hpp"

namespace stylecast::model {

/// Named parameters ("policy.encoder.weight_ih_l0", "behavior.head.bias", ...: the weights.pt
/// keys). A 2-D tensor (out x in) is a matrix of the same shape, a 1-D tensor a column vector.
/// torch's GRU layout: weight_ih is [W_ir; W_iz; W_in] (3H x I).
using ParameterMap = std::map<std::string, Eigen::MatrixXf>;

struct ParameterShape {
  std::string name;
  long rows = 0, cols = 1;
  int rank = 2;  ///< 1: a vector of `rows` values
};

/// Every parameter of the motion model that `info` describes, with its shape, in name order.
std::vector<ParameterShape> parameter_shapes(const ModelInfo& info);

/// Writes `parameters` to `path` (through a temporary name, then renamed).
/// @throws InputError naming `path` when it cannot be written.
void write_weights_file(const std::filesystem::path& path, const ParameterMap& parameters,
                        const std::vector<ParameterShape>& shapes);

/// Reads weights.bin, checked (see above) against `expected`.
/// @throws InputError naming `path`.
ParameterMap read_weights_file(const std::filesystem::path& path, const std::vector<ParameterShape>& expected);

/// `dir`/model.json, parsed and checked (the same reader MotionModel::load uses).
/// @throws InputError naming the file.
ModelInfo read_model_info(const std::filesystem::path& dir);

struct ModelParameters {
  ModelInfo info;
  ParameterMap parameters;
};

/// `dir`/model.json and `dir`/weights.bin. A directory with weights.pt alone is refused with
/// the command that writes weights.bin (`stylecast model export DIR`).
/// @throws InputError naming the file.
ModelParameters load_model_parameters(const std::filesystem::path& dir);

}  // namespace stylecast::model
