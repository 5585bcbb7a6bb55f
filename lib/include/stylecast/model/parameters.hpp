#pragma once
// Read access to a MotionModel's trained parameters as Eigen values, for a libtorch-free
// implementation of the same network (runtime/eigen_policy). Free of torch, like
// motion_model.hpp.
#include <Eigen/Core>
#include <map>
#include <string>

#include "stylecast/model/motion_model.hpp"

namespace stylecast::model {

/// Every named parameter ("policy.encoder.weight_ih_l0", "behavior.head.bias", ... : the
/// weights.pt keys), copied: a 2-D tensor (out x in) as a matrix of the same shape, a 1-D
/// tensor as a column vector. torch's GRU layout: weight_ih is [W_ir; W_iz; W_in] (3H x I).
std::map<std::string, Eigen::MatrixXf> export_parameters(const MotionModel& model);

}  // namespace stylecast::model
