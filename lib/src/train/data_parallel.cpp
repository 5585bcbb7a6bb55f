// USE_C10D_GLOO: Debian's libtorch is built with Gloo (its c10d symbols are in libtorch_cpu);
// the define exposes ProcessGroupGloo in the headers, which need Debian's libgloo-dev.
#define USE_C10D_GLOO 1
#include "data_parallel.hpp"

#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "stylecast/common/error.hpp"

namespace stylecast::train {

struct DataParallel::Group {
  c10::intrusive_ptr<c10d::Store> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> gloo;
};

namespace {

/// Runs a collective; what Gloo says when a peer is gone becomes an error naming the group.
template <typename F>
void collective(const DistributedOptions& o, const char* what, F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    throw InputError(o.master, "training rank " + std::to_string(o.rank) + " of " + std::to_string(o.world_size) +
                                   ": " + what + " failed (another rank stopped or cannot be reached): " + e.what());
  }
}

}  // namespace

DataParallel::DataParallel(const DistributedOptions& options) : options_(options) {
  if (options_.world_size < 1 || options_.rank < 0 || options_.rank >= options_.world_size)
    throw InputError("--rank", "rank " + std::to_string(options_.rank) + " is not in 0.." +
                                   std::to_string(options_.world_size - 1) + " (--world-size " +
                                   std::to_string(options_.world_size) + ")");
  if (options_.world_size == 1) return;
  const auto colon = options_.master.rfind(':');
  int port = 0;
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no port");
    port = std::stoi(options_.master.substr(colon + 1));
  } catch (const std::exception&) {
    port = 0;
  }
  if (port <= 0 || port > 65535) throw InputError("--master", "'" + options_.master + "' is not HOST:PORT");
  const std::string host = options_.master.substr(0, colon);
  group_ = std::make_unique<Group>();
  try {
    c10d::TCPStoreOptions so;
    so.port = static_cast<std::uint16_t>(port);
    so.isServer = options_.rank == 0;
    so.numWorkers = options_.world_size;
    so.waitWorkers = true;
    so.timeout = options_.timeout;
    group_->store = c10::make_intrusive<c10d::TCPStore>(host, so);
    auto go = c10d::ProcessGroupGloo::Options::create(options_.timeout);
    // This rank's own address for the peers' connections: the master's host on a single
    // machine, else the address the hostname resolves to.
    go->devices.push_back(host == "127.0.0.1" || host == "localhost"
                              ? c10d::ProcessGroupGloo::createDeviceForHostname(host)
                              : c10d::ProcessGroupGloo::createDefaultDevice());
    group_->gloo = c10::make_intrusive<c10d::ProcessGroupGloo>(group_->store, options_.rank, options_.world_size, go);
  } catch (const std::exception& e) {
    throw InputError(options_.master, "rank " + std::to_string(options_.rank) + " of " +
                                          std::to_string(options_.world_size) + " could not join the group within " +
                                          std::to_string(options_.timeout.count()) + " s: " + e.what());
  }
}

DataParallel::~DataParallel() = default;

std::pair<long, long> DataParallel::slice(long batch) const {
  const long first = batch * options_.rank / options_.world_size;
  const long end = batch * (options_.rank + 1) / options_.world_size;
  return {first, end - first};
}

std::size_t DataParallel::average_gradients(const std::vector<torch::Tensor>& parameters, long local, long global) {
  std::vector<torch::Tensor> grads;
  for (const auto& p : parameters)
    grads.push_back(p.grad().defined() ? p.grad().reshape(-1) : torch::zeros({p.numel()}, p.options()));
  torch::Tensor flat = torch::cat(grads).mul_(static_cast<double>(local) / static_cast<double>(global));
  if (group_) {
    std::vector<torch::Tensor> t{flat};
    collective(options_, "averaging the gradients", [&] { group_->gloo->allreduce(t)->wait(); });
  }
  long offset = 0;
  for (const auto& p : parameters) {
    const long n = p.numel();
    if (!p.grad().defined()) p.mutable_grad() = torch::zeros_like(p);
    p.mutable_grad().copy_(flat.narrow(0, offset, n).view_as(p));
    offset += n;
  }
  return static_cast<std::size_t>(flat.numel()) * sizeof(float);
}

void DataParallel::broadcast(std::vector<torch::Tensor>& tensors) {
  if (!group_) return;
  collective(options_, "broadcasting rank 0's weights", [&] {
    for (auto& t : tensors) {
      std::vector<torch::Tensor> one{t};
      group_->gloo->broadcast(one)->wait();
    }
  });
}

bool DataParallel::any(bool flag) {
  if (!group_) return flag;
  std::vector<torch::Tensor> t{torch::full({1}, flag ? 1.0f : 0.0f)};
  c10d::AllreduceOptions o;
  o.reduceOp = c10d::ReduceOp::MAX;
  collective(options_, "agreeing to stop", [&] { group_->gloo->allreduce(t, o)->wait(); });
  return t[0].item<float>() > 0.5f;
}

std::int64_t DataParallel::from_rank0(std::int64_t value) {
  if (!group_) return value;
  std::vector<torch::Tensor> t{torch::full({1}, value, torch::kInt64)};
  collective(options_, "exchanging the resume step", [&] { group_->gloo->broadcast(t)->wait(); });
  return t[0].item<std::int64_t>();
}

}  // namespace stylecast::train
