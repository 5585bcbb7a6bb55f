#pragma once
// Test-time adaptation of the model to a subject's style demonstration, off the node's receive
// loop (docs/MODEL.md, "Adaptation to the demonstration"; docs/node.md).
//
// One worker thread runs Predictor::adapt of the node's own predictor for queued requests, one
// at a time: the adapted predictor is of the same kind (the node's Eigen path). Only b and the
// decoder adapt (scope "latent" or "decoder"), never the policy's encoder: the subject's
// encoder state, kept by the node's own Predictor, is then valid for the adapted one, so the
// subject switches without re-reading its history. The SubjectTracker polls finished results
// at window boundaries.
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "stylecast/model/adapt_options.hpp"
#include "stylecast/runtime/predictor.hpp"

namespace stylecast::runtime {

struct AdaptRequest {
  std::string subject;
  std::string request_key;  ///< publisher/sequence of the StyleDemo (a newer request supersedes it)
  PoseSequence demo;
};

struct AdaptResult {
  std::string subject, request_key;
  std::shared_ptr<const Predictor> predictor;  ///< null when adaptation failed (see error)
  Eigen::VectorXf b;
  double seconds = 0;
  int steps = 0;  ///< gradient steps taken (fewer than asked when the time budget ran out)
  std::string error;
};

class StyleAdapter {
 public:
  /// Adapts copies of `base` (the node's predictor).
  /// @throws std::invalid_argument when options.scope is "policy" (the encoder must stay shared).
  StyleAdapter(std::shared_ptr<const Predictor> base, model::AdaptOptions options, std::size_t max_queued = 8);
  ~StyleAdapter();  ///< finishes the adaptation in progress, drops the queue, joins
  StyleAdapter(const StyleAdapter&) = delete;
  StyleAdapter& operator=(const StyleAdapter&) = delete;

  /// Queues a request; a queued one of the same subject is replaced. false (nothing queued)
  /// when max_queued requests of other subjects wait.
  bool submit(AdaptRequest request);
  /// Results finished since the last call, oldest first.
  std::vector<AdaptResult> take_finished();
  /// Memory of one adapted predictor's parameters (a full copy of the network's), in bytes.
  std::size_t adapted_bytes() const { return adapted_bytes_; }
  const model::AdaptOptions& options() const { return options_; }
  /// Shortest demonstration adapted to; shorter ones get b alone.
  int min_demo_frames() const { return options_.min_demo_frames(base_->window()); }

 private:
  void run();

  std::shared_ptr<const Predictor> base_;
  model::AdaptOptions options_;
  std::size_t max_queued_;
  std::size_t adapted_bytes_ = 0;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<AdaptRequest> queue_;
  std::vector<AdaptResult> finished_;
  bool stop_ = false;
  std::thread worker_;
};

}  // namespace stylecast::runtime
