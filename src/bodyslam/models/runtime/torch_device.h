// runtime.device as a torch::Device (the policy: torch_runtime.h, CheckDevice). Torch TUs only.
#pragma once

#include <torch/torch.h>

#include "bodyslam/core/runtime_options.h"

namespace bodyslam::models {

// CheckDevice(device), then torch::kCPU or torch::kCUDA.
torch::Device ResolveDevice(Device device);

}  // namespace bodyslam::models
