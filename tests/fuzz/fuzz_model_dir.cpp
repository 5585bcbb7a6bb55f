// libFuzzer target: the model-directory loader (model::MotionModel::load).
//
// Default (fuzz_model_dir): the input is model.json; weights.pt is the valid archive of a
// shipped model, copied once into a scratch model directory at start-up.
// STYLECAST_FUZZ_WEIGHTS (fuzz_model_weights): the input is weights.pt; model.json is that
// model's own, so the reader gets past the metadata into the archive.
// The model comes from $STYLECAST_FUZZ_MODEL, else the repository's models/bandai-locomotion.
//
// Contract (motion_model.hpp): a missing, corrupt or inconsistent file throws InputError
// naming it. A model it loads predicts: a short zero-motion history goes through
// predict(), so sizes and indices read from model.json are used as the node would use them.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "fuzz_support.hpp"
#include "stylecast/common/error.hpp"
#include "stylecast/model/motion_model.hpp"

#ifndef STYLECAST_FUZZ_MODEL_DIR
#error "STYLECAST_FUZZ_MODEL_DIR must name a shipped model directory (set by CMake)"
#endif

namespace {

namespace fs = std::filesystem;
namespace model = stylecast::model;
using stylecast::fuzz::contract_broken;

#ifdef STYLECAST_FUZZ_WEIGHTS
constexpr const char* kTarget = "fuzz_model_weights";
constexpr const char* kFuzzedFile = "weights.pt";
constexpr const char* kFixedFile = "model.json";
#else
constexpr const char* kTarget = "fuzz_model_dir";
constexpr const char* kFuzzedFile = "model.json";
constexpr const char* kFixedFile = "weights.pt";
#endif

fs::path source_model_dir() {
  const char* from_env = std::getenv("STYLECAST_FUZZ_MODEL");
  return from_env && *from_env ? fs::path(from_env) : fs::path(STYLECAST_FUZZ_MODEL_DIR);
}

fs::path model_dir() {
  static const fs::path dir = [] {
    const fs::path source = source_model_dir();
    const fs::path target = stylecast::fuzz::ScratchDir::get() / "model";
    std::error_code ec;
    fs::create_directories(target, ec);
    if (!ec) fs::copy_file(source / kFixedFile, target / kFixedFile, fs::copy_options::overwrite_existing, ec);
    if (ec) contract_broken(kTarget, "cannot copy " + (source / kFixedFile).string() + ": " + ec.message());
    return target;
  }();
  return dir;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  model::set_inference_threads(1);  // one core per fuzzing job
  (void)model_dir();
  // The fixed file only takes the fuzzer past the metadata when the model loads as it is.
  try {
    (void)model::MotionModel::load(source_model_dir());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: WARNING: %s does not load (%s): only inputs rejected before the %s are reached\n",
                 kTarget, source_model_dir().c_str(), e.what(), kFixedFile);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const fs::path dir = model_dir();
  stylecast::fuzz::write_file(dir / kFuzzedFile, stylecast::fuzz::as_text(data, size));
  try {
    const model::MotionModel loaded = model::MotionModel::load(dir);
    const model::ModelInfo& info = loaded.info();
    const model::PoseSequence history = model::PoseSequence::Zero(info.config.history, info.pose_dim());
    const model::PoseSequence predicted = loaded.predict(history, info.config.window);
    if (predicted.rows() != info.config.window || predicted.cols() != info.pose_dim())
      contract_broken(kTarget, "predict() of a loaded model returns the wrong shape");
  } catch (const stylecast::InputError&) {
  } catch (const std::exception& e) {
    contract_broken(kTarget, std::string("load or predict threw a non-InputError: ") + e.what());
  }
  return 0;
}
