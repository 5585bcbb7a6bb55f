// The libtorch Predictor: MotionModel's incremental API behind the node's seam. The reference
// that tests and bench_node compare the Eigen path with; the node itself does not link it.
#include "stylecast/runtime/torch_predictor.hpp"

#include "stylecast/model/motion_model.hpp"

namespace stylecast::runtime {
namespace {

class TorchState final : public PredictorState {
 public:
  explicit TorchState(model::PolicyState s) : state(std::move(s)) {}
  long frames_observed() const override { return state.frames_observed(); }
  model::PolicyState state;
};

class TorchPredictor final : public Predictor {
 public:
  TorchPredictor(std::shared_ptr<const model::MotionModel> model, std::string id)
      : model_(std::move(model)), id_(std::move(id)) {}
  const kinematics::Skeleton& skeleton() const override { return model_->info().skeleton; }
  void check_skeleton(const kinematics::Skeleton& s, const std::string& source) const override {
    model_->check_skeleton(s, source);
  }
  double frame_time_s() const override { return model_->info().frame_time_s; }
  int window() const override { return model_->info().config.window; }
  int latent() const override { return model_->info().config.latent; }
  int history() const override { return model_->info().config.history; }
  int demo_length() const override { return model_->info().config.demo_length; }
  int demo_min() const override { return model_->info().config.demo_min; }
  std::string model_id() const override { return id_; }
  std::string backend() const override { return "libtorch (MotionModel::observe/rollout)"; }
  std::unique_ptr<PredictorState> new_state() const override {
    return std::make_unique<TorchState>(model_->new_state());
  }
  AdaptedPredictor adapt(const PoseSequence& demo, const model::AdaptOptions& options) const override {
    model::Adaptation a = model_->adapt(demo, options);
    auto model = std::make_shared<const model::MotionModel>(std::move(a.model));
    return adapted_predictor(std::make_unique<TorchPredictor>(std::move(model), id_), std::move(a));
  }
  std::size_t parameter_bytes() const override {
    return static_cast<std::size_t>(model_->parameter_count()) * sizeof(float);
  }
  void observe(PredictorState& state, const Eigen::Ref<const Eigen::VectorXd>& pose) const override {
    model_->observe(static_cast<TorchState&>(state).state, pose);
  }
  Eigen::VectorXf encode_behavior(const PoseSequence& demo) const override { return model_->encode_behavior(demo); }
  PoseSequence rollout(const PredictorState& state, const Eigen::VectorXf& b, int frames) const override {
    return model_->rollout(static_cast<const TorchState&>(state).state, b, frames);
  }

 private:
  std::shared_ptr<const model::MotionModel> model_;
  std::string id_;
};

}  // namespace

std::unique_ptr<Predictor> make_torch_predictor(std::shared_ptr<const model::MotionModel> model, std::string model_id) {
  return std::make_unique<TorchPredictor>(std::move(model), std::move(model_id));
}

}  // namespace stylecast::runtime
