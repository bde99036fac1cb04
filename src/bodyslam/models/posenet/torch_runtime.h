// Applies RuntimeOptions to LibTorch (threads) and resolves the device. Torch TUs only.
#pragma once

#include <torch/torch.h>

#include "bodyslam/core/runtime_options.h"

namespace bodyslam::models {

// Log level, OpenCV threads and torch::set_num_threads (Debian's LibTorch starts with 1 thread).
void ApplyTorchRuntime(const RuntimeOptions& options);
// Process-wide: glibc keeps freed heap memory (mmap threshold at its 32 MiB maximum, trimming
// only above 1 GiB of free top) instead of returning each large tensor's pages to the kernel and
// faulting them in again on the next allocation; the default's dynamic threshold re-faults
// megabytes per network call, and a first-touch page fault costs tens of microseconds on this
// VM. Idempotent; ApplyTorchRuntime and PoseEstimator::Load call it.
void KeepFreedTensorMemory();
// "cpu" or "cuda"; UsageError naming runtime.device when CUDA is requested but absent.
torch::Device ResolveDevice(const std::string& device);

}  // namespace bodyslam::models
