// Applies RuntimeOptions to LibTorch (threads) and resolves the device. Torch TUs only.
#pragma once

#include <torch/torch.h>

#include "bodyslam/core/runtime_options.h"

namespace bodyslam::models {

// Log level, OpenCV threads and torch::set_num_threads (Debian's LibTorch starts with 1 thread).
void ApplyTorchRuntime(const RuntimeOptions& options);
// "cpu" or "cuda"; UsageError naming runtime.device when CUDA is requested but absent.
torch::Device ResolveDevice(const std::string& device);

}  // namespace bodyslam::models
