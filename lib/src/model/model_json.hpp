#pragma once
// The skeleton as JSON, shared by the model directory (model.json) and the style classifier
// (classifier.json). Private to lib/src.
#include <nlohmann/json.hpp>

#include "stylecast/kinematics/skeleton.hpp"

namespace stylecast::model {

/// Joints (name, parent, offset, rotation order, end site), translation joint, up axis, unit
/// and stable_id.
nlohmann::json skeleton_to_json(const kinematics::Skeleton& skeleton);
/// @throws std::invalid_argument or nlohmann::json::exception for a malformed skeleton.
kinematics::Skeleton skeleton_from_json(const nlohmann::json& j);

}  // namespace stylecast::model
