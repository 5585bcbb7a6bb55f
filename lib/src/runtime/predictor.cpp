#include "stylecast/runtime/predictor.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "stylecast/common/fnv1a.hpp"

namespace stylecast::runtime {

void Predictor::rollout_batch(const std::vector<const PredictorState*>& states,
                              const std::vector<const Eigen::VectorXf*>& styles, int frames,
                              std::vector<PoseSequence>& out) const {
  out.clear();
  out.reserve(states.size());
  for (std::size_t i = 0; i < states.size(); ++i) out.push_back(rollout(*states[i], *styles[i], frames));
}

std::string model_id_for(const std::string& model_dir) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(model_dir).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();
  const fs::path portable = dir / "weights.bin";
  std::ifstream is(fs::exists(portable) ? portable : dir / "weights.pt", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  char hash[16];
  std::snprintf(hash, sizeof hash, "%08llx",
                static_cast<unsigned long long>(fnv1a64(bytes) >> 32));
  std::string name = dir.filename().string();
  if (name.empty()) name = "model";
  return name + "@" + hash;
}

StylePosterior Predictor::encode_posterior(const PoseSequence& demo) const {
  StylePosterior p;
  p.mean = encode_behavior(demo);
  p.stddev = Eigen::VectorXf::Zero(p.mean.size());
  return p;
}

}  // namespace stylecast::runtime
