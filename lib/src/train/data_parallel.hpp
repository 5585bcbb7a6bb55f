#pragma once
// Data-parallel training over torch.distributed's C++ core (c10d): a TCPStore for the
// rendezvous at the master's address and a Gloo process group (TCP) for the collectives. Every
// rank holds the whole model and a slice of each step's batch; the gradients are averaged over
// the ranks before the optimiser steps, so the ranks stay identical. Private to lib/src/train
// (the only code that includes Gloo's headers).
#include <torch/torch.h>

#include <memory>
#include <string>
#include <vector>

#include "stylecast/train/trainer.hpp"

namespace stylecast::train {

class DataParallel {
 public:
  /// Joins the group: rank 0 serves the store at options.master, the others connect to it.
  /// World size 1 is a group of one (every call below is then local).
  /// @throws InputError naming the master when the group cannot be formed within the timeout.
  explicit DataParallel(const DistributedOptions& options);
  ~DataParallel();
  DataParallel(const DataParallel&) = delete;
  DataParallel& operator=(const DataParallel&) = delete;

  int rank() const { return options_.rank; }
  int world_size() const { return options_.world_size; }

  /// This rank's samples of a global batch of `batch`: [first, first + count).
  std::pair<long, long> slice(long batch) const;
  /// Sets every gradient to the mean over the global batch: this rank's gradients (of the mean
  /// over its `local` samples) weighted by local / global, summed over the ranks in one
  /// all-reduce of all gradients. Returns the bytes each rank contributed.
  std::size_t average_gradients(const std::vector<torch::Tensor>& parameters, long local, long global);
  /// Rank 0's values of `tensors` on every rank.
  void broadcast(std::vector<torch::Tensor>& tensors);
  /// True on every rank when it is true on any (a stop that must be taken together).
  bool any(bool flag);
  /// Rank 0's value of an integer (e.g. the step a rank resumed at).
  std::int64_t from_rank0(std::int64_t value);

 private:
  struct Group;
  DistributedOptions options_;
  std::unique_ptr<Group> group_;
};

}  // namespace stylecast::train
