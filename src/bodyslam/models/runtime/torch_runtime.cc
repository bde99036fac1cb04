#include "bodyslam/models/runtime/torch_runtime.h"

#include <malloc.h>
#include <torch/torch.h>

#include <mutex>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/models/runtime/torch_device.h"

namespace bodyslam::models {

void ApplyTorchRuntime(const RuntimeOptions& options) {
  ApplyRuntimeBasics(options);
  const int threads = options.ResolvedThreads();
  torch::set_num_threads(threads);
  log::Debug("torch intra-op threads: ", torch::get_num_threads());
  // Training and inference alike allocate and free activations of several MiB per call.
  KeepFreedTensorMemory();
}

void KeepFreedTensorMemory() {
  static std::once_flag once;
  std::call_once(once, [] {
    const bool ok =
        mallopt(M_MMAP_THRESHOLD, 32 << 20) == 1 && mallopt(M_TRIM_THRESHOLD, 1 << 30) == 1;
    log::Debug("malloc: mmap threshold 32 MiB, trim threshold 1 GiB", ok ? "" : " (refused)");
  });
}

bool CudaAvailable() { return torch::cuda::is_available(); }

void CheckDevice(Device device) {
  if (device == Device::kCuda && !CudaAvailable())
    throw ConfigError("runtime.device",
                      "is cuda, but this LibTorch build has no CUDA device (Debian's libtorch-dev "
                      "is CPU-only): use cpu, or build against an official LibTorch CUDA package "
                      "with -DCMAKE_PREFIX_PATH=/path/to/libtorch (README \"GPU\")");
}

torch::Device ResolveDevice(Device device) {
  CheckDevice(device);
  switch (device) {
    case Device::kCpu:
      return torch::Device(torch::kCPU);
    case Device::kCuda:
      return torch::Device(torch::kCUDA);
  }
  throw Error("ResolveDevice: not a Device value");
}

}  // namespace bodyslam::models
