#pragma once
// A Predictor without a network, for the state-machine tests: m = 2, history 4, demo 4 (min 3),
// latent 1. The style latent of a clip is the mean root x of its frames; a rollout repeats the
// last observed pose with root x moved by b[0] per frame, so windows show which style was used.
#include <stdexcept>

#include "stylecast/common/error.hpp"
#include "stylecast/runtime/predictor.hpp"

namespace stylecast::test {

inline kinematics::Skeleton fake_skeleton(double spine = 10.0) {
  kinematics::Skeleton s;
  s.joint_names = {"Hips", "Spine"};
  s.parents = {-1, 0};
  s.offsets = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0, spine, 0)};
  s.end_sites = {std::nullopt, std::nullopt};
  s.rotation_orders = {kinematics::EulerOrder::kZXY, kinematics::EulerOrder::kZXY};
  return s;
}

class FakeState final : public runtime::PredictorState {
 public:
  long frames_observed() const override { return static_cast<long>(frames.size()); }
  std::vector<Eigen::VectorXd> frames;
};

class FakePredictor final : public runtime::Predictor {
 public:
  kinematics::Skeleton model_skeleton = fake_skeleton();
  mutable int rollouts = 0, encodes = 0;

  const kinematics::Skeleton& skeleton() const override { return model_skeleton; }
  void check_skeleton(const kinematics::Skeleton& s, const std::string& source) const override {
    if (s.stable_id() != model_skeleton.stable_id()) throw InputError(source, "skeleton does not match the model");
  }
  double frame_time_s() const override { return 1.0 / 30.0; }
  int window() const override { return 2; }
  int latent() const override { return 1; }
  int history() const override { return 4; }
  int demo_length() const override { return 4; }
  int demo_min() const override { return 3; }
  std::string model_id() const override { return "fake@0"; }
  std::string backend() const override { return "fake"; }
  std::unique_ptr<runtime::PredictorState> new_state() const override { return std::make_unique<FakeState>(); }
  runtime::AdaptedPredictor adapt(const kinematics::PoseSequence&, const model::AdaptOptions&) const override {
    throw std::invalid_argument("the fake predictor does not adapt");
  }
  std::size_t parameter_bytes() const override { return 4; }
  void observe(runtime::PredictorState& s, const Eigen::Ref<const Eigen::VectorXd>& pose) const override {
    static_cast<FakeState&>(s).frames.push_back(pose);
  }
  Eigen::VectorXf encode_behavior(const kinematics::PoseSequence& demo) const override {
    ++encodes;
    Eigen::VectorXf b(1);
    b[0] = static_cast<float>(demo.col(0).mean());
    return b;
  }
  kinematics::PoseSequence rollout(const runtime::PredictorState& s_in, const Eigen::VectorXf& b,
                                   int frames) const override {
    ++rollouts;
    const auto& s = static_cast<const FakeState&>(s_in);
    if (s.frames.empty()) throw std::invalid_argument("no frame");
    kinematics::PoseSequence out(frames, s.frames.back().size());
    for (int f = 0; f < frames; ++f) {
      out.row(f) = s.frames.back().transpose();
      out(f, 0) += b[0] * (f + 1);
    }
    return out;
  }
};

}  // namespace stylecast::test
