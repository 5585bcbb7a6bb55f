#include "internal/model_impl.hpp"

namespace stylecast::model {

ParameterMap MotionModel::parameters() const {
  ParameterMap out;
  for (const auto& [name, tensor] : impl_->named_parameters()) {
    torch::Tensor t = tensor.detach().to(torch::kFloat32).contiguous();
    const long rows = t.dim() >= 1 ? t.size(0) : 1;
    const long cols = t.dim() == 2 ? t.size(1) : 1;
    // torch is row-major: map as row-major, copy into Eigen's column-major matrix.
    out[name] = Eigen::Map<const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        t.data_ptr<float>(), rows, cols);
  }
  return out;
}

}  // namespace stylecast::model
