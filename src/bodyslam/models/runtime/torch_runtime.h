// LibTorch's process settings (threads, allocator) and the one device policy of the project:
// every network (pose, depth, training) gets its device from runtime.device through
// CheckDevice / ResolveDevice (torch_device.h). Torch-free: the SLAM loop and the commands include
// it without becoming torch translation units.
#pragma once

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
// Whether this LibTorch build sees a CUDA device.
bool CudaAvailable();
// Returns for cpu, and for cuda when CudaAvailable(); otherwise a ConfigError naming
// runtime.device that says Debian's libtorch-dev is CPU-only and how to build against an official
// LibTorch CUDA package (README "GPU").
void CheckDevice(Device device);

}  // namespace bodyslam::models
