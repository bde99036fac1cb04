// The `torchscript` depth backend (contract: TorchScriptOptions in depth_backend.h). Torch-free.
#pragma once

#include <memory>
#include <string>

#include "bodyslam/depth/depth_backend.h"

namespace bodyslam::depth {

// Loads options.weights with torch::jit::load on `device`; Error naming the file
// when it is not a TorchScript module.
std::unique_ptr<DepthBackend> MakeTorchScriptDepthBackend(const DepthOptions& options,
                                                          Device device);

}  // namespace bodyslam::depth
