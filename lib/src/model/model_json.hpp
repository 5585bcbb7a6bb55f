#pragma once
// model.json, and the skeleton as JSON shared by the model directory and the style classifier
// (classifier.json). Free of libtorch. Private to lib/src/model.
#include <nlohmann/json.hpp>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "stylecast/kinematics/skeleton.hpp"
#include "stylecast/model/motion_model.hpp"

namespace stylecast::model {

/// Joints (name, parent, offset, rotation order, end site), translation joint, up axis, unit
/// and stable_id.
nlohmann::json skeleton_to_json(const kinematics::Skeleton& skeleton);
/// @throws std::invalid_argument or nlohmann::json::exception for a malformed skeleton.
kinematics::Skeleton skeleton_from_json(const nlohmann::json& j);

/// An integer in [lo, hi], or std::invalid_argument naming `what`. nlohmann's get<int>()
/// converts any number (a double beyond int's range is undefined behaviour, found by
/// fuzz_model_dir) and wraps large integers, so the model files' integers are read with this.
int json_int(const nlohmann::json& j, const std::string& what, int lo, int hi);
/// A list of such integers.
std::vector<int> json_ints(const nlohmann::json& j, const std::string& what, int lo, int hi);

nlohmann::json float_vector_json(const Eigen::VectorXf& v);
Eigen::VectorXf json_float_vector(const nlohmann::json& j);
/// Rotation references: one [x, y, z] per joint.
nlohmann::json rotation_references_json(const std::vector<Eigen::Vector3d>& references);
/// @throws std::invalid_argument for an entry of another length, nlohmann::json::exception
std::vector<Eigen::Vector3d> json_rotation_references(const nlohmann::json& j);
/// The training summary as stored: its JSON when it parses, else the text itself.
nlohmann::json training_summary_json(const std::string& training_json);

/// model.json's content (format, skeleton, configuration, normalisation, training summary);
/// `parameters` is written for readers.
nlohmann::json model_info_to_json(const ModelInfo& info, long parameters);
/// The inverse, checked (validate_info).
/// @throws std::invalid_argument or nlohmann::json::exception for a malformed or inconsistent file.
ModelInfo model_info_from_json(const nlohmann::json& j);
/// Sizes, indices and options consistent with each other. @throws std::invalid_argument
void validate_info(const ModelInfo& info);

}  // namespace stylecast::model
