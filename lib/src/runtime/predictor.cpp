#include "stylecast/runtime/predictor.hpp"

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "stylecast/common/fnv1a.hpp"
#include "stylecast/model/motion_model.hpp"

namespace stylecast::runtime {

void Predictor::rollout_batch(const std::vector<const PredictorState*>& states,
                              const std::vector<const Eigen::VectorXf*>& styles, int frames,
                              std::vector<PoseSequence>& out) const {
  out.clear();
  out.reserve(states.size());
  for (std::size_t i = 0; i < states.size(); ++i) out.push_back(rollout(*states[i], *styles[i], frames));
}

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

std::string model_id_for(const std::string& model_dir) {
  namespace fs = std::filesystem;
  fs::path dir = fs::path(model_dir).lexically_normal();
  if (dir.filename().empty()) dir = dir.parent_path();
  std::ifstream is(dir / "weights.pt", std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  char hash[16];
  std::snprintf(hash, sizeof hash, "%08llx",
                static_cast<unsigned long long>(fnv1a64(bytes) >> 32));
  std::string name = dir.filename().string();
  if (name.empty()) name = "model";
  return name + "@" + hash;
}

}  // namespace stylecast::runtime
