#pragma once
// A joint map file (`--joint-map FILE.yaml` of stylecast-node and `stylecast eval bvh`): a
// mapping from the model's joint names to the stream's, overriding or completing what
// kinematics::match_joints finds by name; an empty or null value maps a joint to nothing.
//   Hips: spine
//   Spine: spine.001
//   joint_Root: ~
// Header-only, so that only its readers, which link yaml-cpp, see yaml-cpp.
#include <map>
#include <string>

#include "stylecast/common/error.hpp"
#include "stylecast/common/yaml_keys.hpp"

namespace stylecast::kinematics {

/// @throws InputError naming the file (and the line) for one that cannot be read, is not a
///         mapping, or has a value that is not a joint name.
inline std::map<std::string, std::string> read_joint_map(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw InputError(path, "cannot read the joint map");
  } catch (const YAML::Exception& e) {
    throw InputError(path, yaml::error_line(e), "not YAML: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(path, "a joint map is a mapping, model joint: stream joint");
  std::map<std::string, std::string> map;
  for (const auto& kv : root) {
    const std::string model_joint = yaml::key_name(kv.first, path);
    if (kv.second.IsNull()) {
      map[model_joint] = "";
    } else if (kv.second.IsScalar()) {
      map[model_joint] = kv.second.as<std::string>();
    } else {
      throw InputError(path, yaml::line_of(kv.second), "the value of '" + model_joint + "' is not a joint name");
    }
  }
  return map;
}

}  // namespace stylecast::kinematics
