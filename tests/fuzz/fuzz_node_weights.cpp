// libFuzzer target: what the node reads of a model directory without libtorch
// (model::load_model_parameters: model.json + weights.bin, parameters.hpp), and the Eigen
// network built from it (runtime::make_eigen_predictor).
//
// The input is weights.bin; model.json is the shipped model's own (copied once into a
// scratch model directory at start-up), so the reader gets past the metadata into the tensors.
// An input that ends with the SCWEIGHT trailer gets its CRC-32 recomputed before it is
// written: a mutated file would otherwise stop at the CRC check, which the unit tests cover
// (WeightsFile.*), and the fuzzer is here for the table and the shapes behind it.
// The model comes from $STYLECAST_FUZZ_MODEL, else the repository's models/bandai-locomotion.
//
// Contract (parameters.hpp): a missing, corrupt or inconsistent file throws InputError naming
// it. Weights it loads predict: a short history of the model's mean pose and a window of the
// right shape.
#include <zlib.h>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "fuzz_support.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/parameters.hpp"
#include "stylecast/runtime/eigen_policy.hpp"

#ifndef STYLECAST_FUZZ_MODEL_DIR
#error "STYLECAST_FUZZ_MODEL_DIR must name a shipped model directory (set by CMake)"
#endif

namespace {

namespace fs = std::filesystem;
using stylecast::fuzz::contract_broken;
constexpr const char* kTarget = "fuzz_node_weights";

fs::path source_model_dir() {
  const char* from_env = std::getenv("STYLECAST_FUZZ_MODEL");
  return from_env && *from_env ? fs::path(from_env) : fs::path(STYLECAST_FUZZ_MODEL_DIR);
}

fs::path model_dir() {
  static const fs::path dir = [] {
    const fs::path target = stylecast::fuzz::ScratchDir::get() / "model";
    std::error_code ec;
    fs::create_directories(target, ec);
    if (!ec) fs::copy_file(source_model_dir() / "model.json", target / "model.json", fs::copy_options::overwrite_existing, ec);
    if (ec) contract_broken(kTarget, "cannot copy " + (source_model_dir() / "model.json").string() + ": " + ec.message());
    return target;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  stylecast::runtime::set_blas_threads(1);  // one core per fuzzing job
  (void)model_dir();
  try {
    (void)stylecast::model::load_model_parameters(source_model_dir());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: WARNING: %s does not load (%s): only inputs rejected before weights.bin are reached\n",
                 kTarget, source_model_dir().c_str(), e.what());
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path dir = model_dir();
  std::string bytes(stylecast::fuzz::as_text(data, size));
  if (bytes.size() >= 12 && bytes.compare(bytes.size() - 8, 8, "SCWEIGHT") == 0) {
    const std::size_t body = bytes.size() - 12;
    const auto crc = static_cast<std::uint32_t>(crc32(0L, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(body)));
    for (int i = 0; i < 4; ++i) bytes[body + i] = static_cast<char>((crc >> (8 * i)) & 0xff);
  }
  stylecast::fuzz::write_file(dir / "weights.bin", bytes);
  try {
    const auto parameters = stylecast::model::load_model_parameters(dir);
    const auto& info = parameters.info;
    const auto predictor = stylecast::runtime::make_eigen_predictor(parameters, "fuzz", 1);
    auto state = predictor->new_state();
    Eigen::VectorXd pose = Eigen::VectorXd::Zero(info.pose_dim());
    for (std::size_t i = 0; i < info.normalisation.dims.size(); ++i)
      if (info.normalisation.dims[i] < info.pose_dim()) pose[info.normalisation.dims[i]] = info.normalisation.mean[i];
    for (int f = 0; f < 3; ++f) predictor->observe(*state, pose);
    const auto window = predictor->rollout(*state, Eigen::VectorXf::Zero(info.config.latent), info.config.window);
    if (window.rows() != info.config.window || window.cols() != info.pose_dim())
      contract_broken(kTarget, "a loaded model's window has the wrong shape");
  } catch (const stylecast::InputError&) {
  } catch (const std::exception& e) {
    contract_broken(kTarget, std::string("load or predict threw a non-InputError: ") + e.what());
  }
  return 0;
}
