// Internal: builds and saves the TorchScript pose module (see torchscript_export.h).
#pragma once

#include <torch/torch.h>

#include <filesystem>

#include "bodyslam/models/posenet/frame_input.h"

namespace bodyslam::models {

// Writes `out` atomically. `encoder` and `pose_tail` are cyclevo::Encoder / cyclevo::PoseTail
// modules; an Error names any layer without a TorchScript form.
void WritePoseTorchScript(torch::nn::Module& encoder, torch::nn::Module& pose_tail,
                          const PoseInputSpec& spec, const std::filesystem::path& out);

}  // namespace bodyslam::models
