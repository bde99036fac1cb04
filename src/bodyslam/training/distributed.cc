// c10d's ProcessGroupGloo and TCPStore are only declared when USE_C10D_GLOO is defined; Debian's
// libtorch is built with it (the symbols are exported by libtorch_cpu.so, linked to libgloo.so.0).
#ifndef USE_C10D_GLOO
#define USE_C10D_GLOO
#endif

#include "bodyslam/training/distributed.h"

#include <torch/torch.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <map>
#include <torch/csrc/distributed/c10d/ProcessGroupGloo.hpp>
#include <torch/csrc/distributed/c10d/TCPStore.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"

namespace bodyslam::training {
namespace {

int EnvInt(const char* name, const int* fallback) {
  const char* value = std::getenv(name);
  if (value == nullptr || *value == '\0') {
    if (fallback) return *fallback;
    throw UsageError(Str("train --distributed: environment variable ", name,
                         " is not set (torchrun's RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT; "
                         "`bodyslam launch --nproc N -- train ...` sets them)"));
  }
  char* end = nullptr;
  const long parsed = std::strtol(value, &end, 10);
  if (end == value || *end != '\0' || parsed < 0 || parsed > 1000000)
    throw UsageError(Str("train --distributed: environment variable ", name, "='", value,
                         "' is not a non-negative integer"));
  return static_cast<int>(parsed);
}

// The first line of a c10d / Gloo error (their messages carry C++ backtraces).
std::string Brief(const std::exception& e) {
  std::string text;
  if (const auto* c10 = dynamic_cast<const c10::Error*>(&e))
    text = c10->what_without_backtrace();
  else
    text = e.what();
  const size_t newline = text.find('\n');
  return newline == std::string::npos ? text : text.substr(0, newline);
}

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host.rfind("127.", 0) == 0 || host == "::1";
}

}  // namespace

DistributedEnv ReadDistributedEnv() {
  DistributedEnv env;
  env.rank = EnvInt("RANK", nullptr);
  env.world_size = EnvInt("WORLD_SIZE", nullptr);
  env.local_rank = EnvInt("LOCAL_RANK", &env.rank);
  const int default_port = env.master_port;
  env.master_port = EnvInt("MASTER_PORT", &default_port);
  if (const char* addr = std::getenv("MASTER_ADDR"); addr && *addr) env.master_addr = addr;
  if (env.world_size < 1) throw UsageError("train --distributed: WORLD_SIZE must be >= 1");
  if (env.rank >= env.world_size)
    throw UsageError(Str("train --distributed: RANK=", env.rank,
                         " is outside [0, WORLD_SIZE=", env.world_size, ")"));
  if (env.master_port < 1 || env.master_port > 65535)
    throw UsageError(Str("train --distributed: MASTER_PORT=", env.master_port, " is not a port"));
  return env;
}

struct ProcessGroup::Impl {
  c10::intrusive_ptr<c10d::TCPStore> store;
  c10::intrusive_ptr<c10d::ProcessGroupGloo> group;
};

ProcessGroup::ProcessGroup(const DistributedEnv& env, const DistributedOptions& options)
    : env_(env), options_(options), impl_(std::make_unique<Impl>()) {
  options.Check();
  if (options.backend == CollectiveBackend::kNccl)
    throw ConfigError("train.distributed.backend",
                      "nccl needs a CUDA build of LibTorch with NCCL; this build is CPU-only and "
                      "has no NCCL: use gloo");
  const auto timeout = std::chrono::milliseconds(static_cast<int64_t>(options.timeout_s * 1000));
  const std::string where = Str(env.master_addr, ":", env.master_port);
  try {
    c10d::TCPStoreOptions store_options;
    store_options.port = static_cast<uint16_t>(env.master_port);
    store_options.isServer = env.rank == 0;
    store_options.numWorkers = static_cast<size_t>(env.world_size);
    store_options.waitWorkers = true;
    store_options.timeout = timeout;
    impl_->store = c10::make_intrusive<c10d::TCPStore>(env.master_addr, store_options);
  } catch (const std::exception& e) {
    throw Error(Str("distributed: rank ", env.rank, " of ", env.world_size,
                    ": rendezvous on MASTER_ADDR:MASTER_PORT = ", where, " failed within ",
                    options.timeout_s, " s (train.distributed.timeout_s): ", Brief(e)));
  }
  try {
    auto gloo_options = c10d::ProcessGroupGloo::Options::create(timeout);
    // GLOO_SOCKET_IFNAME picks the interface as in PyTorch; a loopback master means one machine.
    if (const char* ifname = std::getenv("GLOO_SOCKET_IFNAME"); ifname && *ifname)
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForInterface(ifname));
    else if (IsLoopback(env.master_addr))
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDeviceForHostname("127.0.0.1"));
    else
      gloo_options->devices.push_back(c10d::ProcessGroupGloo::createDefaultDevice());
    impl_->group = c10::make_intrusive<c10d::ProcessGroupGloo>(impl_->store, env.rank,
                                                               env.world_size, gloo_options);
  } catch (const std::exception& e) {
    throw Error(Str("distributed: rank ", env.rank, " of ", env.world_size,
                    ": creating the Gloo process group (rendezvous ", where,
                    ") failed: ", Brief(e)));
  }
  log::Info("distributed: rank ", env.rank, " of ", env.world_size, " (local rank ", env.local_rank,
            ") joined the gloo group at ", where);
}

ProcessGroup::~ProcessGroup() = default;

namespace {

// Runs one collective and waits for it, turning c10d's errors into bodyslam::Error.
template <typename Fn>
void Collective(const char* what, const DistributedEnv& env, double timeout_s, Fn&& fn) {
  try {
    c10::intrusive_ptr<c10d::Work> work = fn();
    work->wait();
  } catch (const std::exception& e) {
    throw Error(Str("distributed: rank ", env.rank, " of ", env.world_size, ": ", what,
                    " failed (another rank died, or did not answer within train.distributed."
                    "timeout_s = ",
                    timeout_s, " s): ", Brief(e)));
  }
}

// Groups tensors into buckets of one dtype and at most `bucket_bytes` (a larger tensor gets a
// bucket of its own), keeping their order.
std::vector<std::vector<at::Tensor>> Buckets(const std::vector<at::Tensor>& tensors,
                                             size_t bucket_bytes) {
  std::vector<std::vector<at::Tensor>> buckets;
  std::map<int, size_t> open;  // dtype -> index of its open bucket
  std::map<int, size_t> open_bytes;
  for (const auto& t : tensors) {
    const int dtype = static_cast<int>(t.scalar_type());
    const size_t bytes = static_cast<size_t>(t.numel()) * t.element_size();
    auto it = open.find(dtype);
    if (it == open.end() || open_bytes[dtype] + bytes > bucket_bytes) {
      open[dtype] = buckets.size();
      open_bytes[dtype] = 0;
      buckets.emplace_back();
    }
    buckets[open[dtype]].push_back(t);
    open_bytes[dtype] += bytes;
  }
  return buckets;
}

}  // namespace

void ProcessGroup::Broadcast(const std::vector<at::Tensor>& tensors, int root) {
  torch::NoGradGuard no_grad;
  for (const auto& bucket : Buckets(tensors, static_cast<size_t>(options_.bucket_mb) << 20)) {
    std::vector<at::Tensor> parts;
    for (const auto& t : bucket) parts.push_back(t.reshape({-1}));
    std::vector<at::Tensor> flat{torch::cat(parts)};
    c10d::BroadcastOptions o;
    o.rootRank = root;
    Collective("broadcast", env_, options_.timeout_s,
               [&] { return impl_->group->broadcast(flat, o); });
    int64_t offset = 0;
    for (const auto& t : bucket) {
      t.copy_(flat[0].narrow(0, offset, t.numel()).view(t.sizes()));
      offset += t.numel();
    }
  }
}

namespace {

void AllReduceBuckets(c10d::ProcessGroupGloo& group, const DistributedEnv& env,
                      const DistributedOptions& options, const std::vector<at::Tensor>& tensors,
                      bool mean) {
  torch::NoGradGuard no_grad;
  for (const auto& bucket : Buckets(tensors, static_cast<size_t>(options.bucket_mb) << 20)) {
    std::vector<at::Tensor> parts;
    for (const auto& t : bucket) parts.push_back(t.reshape({-1}));
    std::vector<at::Tensor> flat{torch::cat(parts)};
    Collective("all-reduce", env, options.timeout_s, [&] { return group.allreduce(flat); });
    if (mean) flat[0].div_(env.world_size);
    int64_t offset = 0;
    for (const auto& t : bucket) {
      t.copy_(flat[0].narrow(0, offset, t.numel()).view(t.sizes()));
      offset += t.numel();
    }
  }
}

}  // namespace

void ProcessGroup::AllReduceMean(const std::vector<at::Tensor>& tensors) {
  AllReduceBuckets(*impl_->group, env_, options_, tensors, /*mean=*/true);
}

void ProcessGroup::AllReduceSum(const std::vector<at::Tensor>& tensors) {
  AllReduceBuckets(*impl_->group, env_, options_, tensors, /*mean=*/false);
}

std::string ProcessGroup::BroadcastBytes(const std::string& bytes, int root) {
  std::vector<at::Tensor> size{torch::tensor({static_cast<int64_t>(bytes.size())}, torch::kInt64)};
  c10d::BroadcastOptions o;
  o.rootRank = root;
  Collective("broadcast", env_, options_.timeout_s,
             [&] { return impl_->group->broadcast(size, o); });
  const int64_t n = size[0].item<int64_t>();
  std::vector<at::Tensor> data{torch::empty({n}, torch::kUInt8)};
  if (env_.rank == root && n > 0) std::memcpy(data[0].data_ptr(), bytes.data(), bytes.size());
  if (n > 0)
    Collective("broadcast", env_, options_.timeout_s,
               [&] { return impl_->group->broadcast(data, o); });
  return std::string(static_cast<const char*>(data[0].data_ptr()), static_cast<size_t>(n));
}

std::vector<uint64_t> ProcessGroup::AllGather(uint64_t value) {
  std::vector<at::Tensor> input{torch::tensor({static_cast<int64_t>(value)}, torch::kInt64)};
  std::vector<std::vector<at::Tensor>> output(1);
  for (int r = 0; r < env_.world_size; ++r) output[0].push_back(torch::empty({1}, torch::kInt64));
  Collective("all-gather", env_, options_.timeout_s,
             [&] { return impl_->group->allgather(output, input); });
  std::vector<uint64_t> values;
  for (const auto& t : output[0]) values.push_back(static_cast<uint64_t>(t.item<int64_t>()));
  return values;
}

void ProcessGroup::Barrier() {
  Collective("barrier", env_, options_.timeout_s, [&] { return impl_->group->barrier(); });
}

void ProcessGroup::Put(const std::string& key, const std::string& bytes) {
  try {
    impl_->store->set("bodyslam/" + key, std::vector<uint8_t>(bytes.begin(), bytes.end()));
  } catch (const std::exception& e) {
    throw Error(
        Str("distributed: rank ", env_.rank, ": sending '", key, "' to rank 0 failed: ", Brief(e)));
  }
}

std::string ProcessGroup::Take(const std::string& key) {
  try {
    const std::vector<uint8_t> value = impl_->store->get("bodyslam/" + key);
    impl_->store->deleteKey("bodyslam/" + key);
    return std::string(value.begin(), value.end());
  } catch (const std::exception& e) {
    throw Error(Str("distributed: rank ", env_.rank, ": waiting for '", key,
                    "' from another rank failed (it died, or did not send it within "
                    "train.distributed.timeout_s = ",
                    options_.timeout_s, " s): ", Brief(e)));
  }
}

}  // namespace bodyslam::training
