#include "stylecast/runtime/style_adapter.hpp"

#include <algorithm>
#include <stdexcept>


namespace stylecast::runtime {

StyleAdapter::StyleAdapter(std::shared_ptr<const model::MotionModel> model, model::AdaptOptions options,
                           MakePredictor make, std::size_t max_queued)
    : model_(std::move(model)), options_(std::move(options)), make_(std::move(make)), max_queued_(max_queued) {
  if (options_.scope == "policy")
    throw std::invalid_argument("adaptation scope 'policy' would change the encoder the subjects' states share");
  if (!model_ || !make_) throw std::invalid_argument("StyleAdapter needs a model and a predictor factory");
  // An adapted predictor is a whole copy of the network's parameters (the Eigen path keeps its
  // weights contiguous per product), though only the decoder's differ.
  adapted_bytes_ = static_cast<std::size_t>(model_->parameter_count()) * sizeof(float);
  worker_ = std::thread([this] { run(); });
}

StyleAdapter::~StyleAdapter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
    queue_.clear();
  }
  wake_.notify_all();
  worker_.join();
}

bool StyleAdapter::submit(AdaptRequest request) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    auto same = std::find_if(queue_.begin(), queue_.end(), [&](const AdaptRequest& r) { return r.subject == request.subject; });
    if (same != queue_.end()) {
      *same = std::move(request);
    } else {
      if (queue_.size() >= max_queued_) return false;
      queue_.push_back(std::move(request));
    }
  }
  wake_.notify_one();
  return true;
}

std::vector<AdaptResult> StyleAdapter::take_finished() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<AdaptResult> out;
  out.swap(finished_);
  return out;
}

void StyleAdapter::run() {
  for (;;) {
    AdaptRequest request;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (stop_) return;
      request = std::move(queue_.front());
      queue_.pop_front();
    }
    AdaptResult result;
    result.subject = request.subject;
    result.request_key = request.request_key;
    try {
      model::Adaptation a = model_->adapt(request.demo, options_);
      result.b = a.b;
      result.seconds = a.seconds;
      result.steps = a.steps;
      result.predictor = make_(std::make_shared<const model::MotionModel>(std::move(a.model)));
    } catch (const std::exception& e) {
      result.error = e.what();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    finished_.push_back(std::move(result));
  }
}

}  // namespace stylecast::runtime
