#include "bodyslam/models/posenet/torch_runtime.h"

#include <malloc.h>

#include <mutex>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"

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

torch::Device ResolveDevice(const std::string& device) {
  if (device == "cuda") {
    if (!torch::cuda::is_available())
      throw ConfigError("runtime.device",
                        "cuda requested, but this LibTorch build has no CUDA device (Debian's "
                        "libtorch-dev is CPU-only); use cpu");
    return torch::Device(torch::kCUDA);
  }
  if (device != "cpu") throw ConfigError("runtime.device", Str("unknown device '", device, "'"));
  return torch::Device(torch::kCPU);
}

}  // namespace bodyslam::models
