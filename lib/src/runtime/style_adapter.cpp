#include "stylecast/runtime/style_adapter.hpp"

#include <algorithm>
#include <stdexcept>

namespace stylecast::runtime {

StyleAdapter::StyleAdapter(std::shared_ptr<const Predictor> base, model::AdaptOptions options, std::size_t max_queued)
    : base_(std::move(base)), options_(std::move(options)), max_queued_(max_queued) {
  if (options_.scope == "policy")
    throw std::invalid_argument("adaptation scope 'policy' would change the encoder the subjects' states share");
  if (!base_) throw std::invalid_argument("StyleAdapter needs a predictor");
  // An adapted predictor is a whole copy of the network's parameters (the Eigen path keeps its
  // weights contiguous per product), though only the decoder's differ.
  adapted_bytes_ = base_->parameter_bytes();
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
      AdaptedPredictor a = base_->adapt(request.demo, options_);
      result.b = std::move(a.b);
      result.seconds = a.seconds;
      result.steps = a.steps;
      result.predictor = std::move(a.predictor);
    } catch (const std::exception& e) {
      result.error = e.what();
    }
    std::lock_guard<std::mutex> lock(mutex_);
    finished_.push_back(std::move(result));
  }
}

}  // namespace stylecast::runtime
