// The `zoe` depth backend: the native ZoeDepth port (models/zoe) with the official weights
// (`depth.weights`: ZoeD_M12_N.pt, ZoeD_M12_K.pt or ZoeD_M12_NK.pt), run per frame or per batch
// as the official `infer()` does. Options: DepthOptions::zoe (depth_backend.h). Torch-free.
#pragma once

#include <memory>
#include <string>

#include "bodyslam/depth/depth_backend.h"

namespace bodyslam::depth {

// Reads options.weights (the variant from its keys unless options.zoe.variant names it; sizes
// from options.zoe.config when set, else the official model's) and moves the model to `device`
// (runtime.device). Throws Error naming the weights file when it is missing, not a torch.save
// checkpoint, not ZoeDepth's, or of another variant/size than configured; ConfigError naming
// `runtime.device` when cuda is not available.
std::unique_ptr<DepthBackend> MakeZoeDepthBackend(const DepthOptions& options,
                                                  const io::Sequence& sequence, Device device);

}  // namespace bodyslam::depth
