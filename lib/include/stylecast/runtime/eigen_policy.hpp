#pragma once
// A plain Eigen implementation of the trained network (behavior encoder, policy encoder GRU,
// decoder GRUCell, linear head) for the node's hot path: no libtorch at all (the parameters
// come from weights.bin, model/parameters.hpp), windows of many subjects computed as one
// batch (matrix-matrix products), and test-time adaptation with gradients by hand. Same
// maths as lib/src/model/torch (normalisation, canonicalisation, held dimensions); unit tests
// check it against libtorch.
#include <memory>
#include <string>

#include "stylecast/model/parameters.hpp"
#include "stylecast/runtime/predictor.hpp"

namespace stylecast::runtime {

/// Copies the parameters. `threads` is only reported: set_blas_threads sets the BLAS's.
std::unique_ptr<Predictor> make_eigen_predictor(const model::ModelParameters& model, std::string model_id,
                                                int threads = 1);

/// Threads the BLAS behind the products may use (OpenBLAS: openblas_set_num_threads); false
/// when the BLAS in use has no such setting.
bool set_blas_threads(int threads);

}  // namespace stylecast::runtime
