#pragma once
// A plain Eigen implementation of the trained network (behavior encoder, policy encoder GRU,
// decoder GRUCell, linear head) for the node's hot path: no libtorch dispatch per call, and
// windows of many subjects computed as one batch (matrix-matrix products). Same maths as
// lib/src/model (normalisation, canonicalisation, held dimensions); a unit test checks it
// against libtorch to 1e-5.
#include <memory>
#include <string>

#include "stylecast/runtime/predictor.hpp"

namespace stylecast::model {
class MotionModel;
}

namespace stylecast::runtime {

/// Copies the model's parameters; the model may be destroyed afterwards. `threads` is only
/// reported: the BLAS behind the products uses model::set_inference_threads' setting.
std::unique_ptr<Predictor> make_eigen_predictor(const model::MotionModel& model, std::string model_id,
                                                int threads = 1);

}  // namespace stylecast::runtime
