#pragma once
// The skeleton as JSON, shared by the model directory (model.json) and the style classifier
// (classifier.json). Private to lib/src.
#include <nlohmann/json.hpp>

#include <vector>

#include "stylecast/kinematics/skeleton.hpp"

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

}  // namespace stylecast::model
