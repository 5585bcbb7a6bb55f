#pragma once
// The libtorch path behind the Predictor seam (MotionModel::new_state/observe/rollout/adapt),
// in stylecast_runtime_torch: the reference the Eigen path is tested and benchmarked against.
// The node does not link it (it runs without libtorch).
#include <memory>
#include <string>

#include "stylecast/runtime/predictor.hpp"

namespace stylecast::model {
class MotionModel;
}

namespace stylecast::runtime {

/// Takes ownership of the model. `model_id` names it (see model_id_for).
std::unique_ptr<Predictor> make_torch_predictor(std::shared_ptr<const model::MotionModel> model, std::string model_id);

}  // namespace stylecast::runtime
