#include "stylecast/runtime/style_library.hpp"

#include <algorithm>

#include "stylecast/bvh/bvh.hpp"
#include "stylecast/common/error.hpp"

namespace stylecast::runtime {

StyleLibrary StyleLibrary::load(const std::filesystem::path& dir, const Predictor& predictor) {
  namespace fs = std::filesystem;
  if (!fs::is_directory(dir)) throw InputError(dir.string(), "style library directory not found");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".bvh") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  StyleLibrary lib;
  for (const auto& file : files) {
    const kinematics::PoseClip clip = bvh::to_pose_clip(bvh::read_file(file));
    predictor.check_skeleton(clip.skeleton, file.string());
    if (clip.frame_count() < predictor.demo_min())
      throw InputError(file.string(), "demonstration has " + std::to_string(clip.frame_count()) +
                                          " frames, the model needs at least " + std::to_string(predictor.demo_min()));
    lib.add(file.stem().string(), predictor.encode_behavior(clip.poses));
  }
  return lib;
}

const Eigen::VectorXf* StyleLibrary::find(const std::string& name) const {
  auto it = styles_.find(name);
  return it == styles_.end() ? nullptr : &it->second;
}

std::vector<std::string> StyleLibrary::names() const {
  std::vector<std::string> out;
  for (const auto& [name, b] : styles_) out.push_back(name);
  return out;
}

}  // namespace stylecast::runtime
