#pragma once
// Named styles (presets): a directory of BVH demonstrations, each encoded once into a style
// latent b at start-up. The preset name is the file's stem ("elderly.bvh" -> "elderly").
#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "stylecast/runtime/predictor.hpp"

namespace stylecast::runtime {

class StyleLibrary {
 public:
  StyleLibrary() = default;
  /// Encodes every *.bvh in `dir` with the predictor (first demo_length frames).
  /// Throws InputError naming the file when one cannot be read, has the wrong skeleton or
  /// is shorter than Predictor::demo_min.
  static StyleLibrary load(const std::filesystem::path& dir, const Predictor& predictor);

  void add(const std::string& name, Eigen::VectorXf b) { styles_[name] = std::move(b); }
  /// nullptr for an unknown name.
  const Eigen::VectorXf* find(const std::string& name) const;
  std::vector<std::string> names() const;
  std::size_t size() const { return styles_.size(); }

 private:
  std::map<std::string, Eigen::VectorXf> styles_;
};

}  // namespace stylecast::runtime
