#pragma once
// What `stylecast predict` and `stylecast eval bvh` share for motion on another rig's skeleton:
// the options that say what BVH files do not (--up, --units) and --joint-map, and the pair of
// retargeters (kinematics/retarget.hpp) between the file's skeleton and the model's.
#include <memory>
#include <optional>
#include <string>

#include <CLI/CLI.hpp>

#include "stylecast/kinematics/joint_map_file.hpp"
#include "stylecast/kinematics/retarget.hpp"

namespace stylecast::tools {

struct RigOptions {
  std::string joint_map;     ///< YAML: model joint -> file joint
  std::string up = "y";      ///< the files' up axis (BVH files do not say)
  std::string units = "cm";  ///< the files' length unit (BVH files do not say)

  /// The skeleton as these options describe it.
  void apply_to(kinematics::Skeleton& skeleton) const {
    skeleton.up_axis = up == "z" ? 2 : 1;
    skeleton.length_unit = units;
  }
};

inline void add_rig_options(CLI::App* cmd, RigOptions& rig) {
  cmd->add_option("--joint-map", rig.joint_map,
                  "YAML: model joint: file joint, overriding or completing the map matched by name")
      ->type_name("FILE.yaml");
  cmd->add_option("--up", rig.up, "The files' up axis (BVH files do not say)")->capture_default_str()->check(CLI::IsMember({"y", "z"}));
  cmd->add_option("--units", rig.units, "The files' length unit (BVH files do not say)")
      ->capture_default_str()
      ->check(CLI::IsMember({"mm", "cm", "m", "in"}));
}

/// Motion of a file's skeleton carried onto the model's and back.
struct Retargeting {
  kinematics::Retargeter to_model, back;
  std::string describe;  ///< "Hips <- mixamorig:Hips, ..."
};

/// Nothing when `file` is the model's skeleton; else the retargeters.
/// @throws InputError naming `source` when the file's skeleton cannot drive the model's.
inline std::optional<Retargeting> retargeting_for(const kinematics::Skeleton& file, const kinematics::Skeleton& model,
                                                  const RigOptions& rig, const std::string& source) {
  if (kinematics::same_body(file, model)) return std::nullopt;
  const kinematics::JointMap map =
      kinematics::match_joints(file, model, rig.joint_map.empty() ? std::map<std::string, std::string>{}
                                                                  : kinematics::read_joint_map(rig.joint_map));
  try {
    kinematics::Retargeter to_model(file, model, map);
    kinematics::Retargeter back(model, file, to_model.inverse_map());
    return Retargeting{std::move(to_model), std::move(back), map.describe(file, model)};
  } catch (const InputError& e) {
    throw InputError(source, e.what());
  }
}

}  // namespace stylecast::tools
