#include <stdexcept>
#include <string>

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

MotionModel MotionModel::from_parameters(const ModelParameters& model) {
  MotionModel out(model.info, 1);
  torch::NoGradGuard no_grad;
  for (auto& [name, tensor] : out.impl_->named_parameters()) {
    auto it = model.parameters.find(name);
    if (it == model.parameters.end()) throw std::invalid_argument("from_parameters: no parameter " + name);
    const long rows = tensor.dim() >= 1 ? tensor.size(0) : 1, cols = tensor.dim() == 2 ? tensor.size(1) : 1;
    if (it->second.rows() != rows || it->second.cols() != cols)
      throw std::invalid_argument("from_parameters: " + name + " is " + std::to_string(it->second.rows()) + " x " +
                                  std::to_string(it->second.cols()) + ", the model's is " + std::to_string(rows) + " x " +
                                  std::to_string(cols));
    // Eigen is column-major, torch row-major: through a row-major copy.
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> row_major = it->second;
    tensor.copy_(torch::from_blob(const_cast<float*>(row_major.data()), tensor.sizes(), torch::kFloat32));
  }
  return out;
}

}  // namespace stylecast::model
