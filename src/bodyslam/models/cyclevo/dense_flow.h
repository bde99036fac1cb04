// Dense optical flow between two frames as an input of the pose network (model.flow_input).
//
// The pose network sees a motion of a pixel or less: a roll of 1 deg moves the edge of a 96 px
// crop by 0.8 px, and on smooth tissue a convolution stack does not learn to measure that
// across textures it was not trained on (docs/cyclevo_training.md, "Where roll is lost"). A
// Lucas-Kanade solve measures it directly: it divides the temporal difference by the local
// image gradient, the step a network would have to learn for every texture. With the flow as two
// more input channels, the curl (roll) and divergence (forward motion) of the motion field are
// linear in the pose tail's moments pool.
//
//   torch::Tensor flow = DenseFlow(prev, cur, {3, 4});  // [B, 2, H, W]; model.flow_levels
//   // pixel x of prev is at x + flow[x] in cur (pixels; channel 0 along x, 1 along y)
//
// Frames are [B, 3, H, W] in [-1, 1]. No gradient flows through the flow (it is computed under
// NoGradGuard): it is a measurement of the inputs, like a feature tracker's.
#pragma once

#include <torch/torch.h>

#include "bodyslam/models/cyclevo/dense_flow_kernel.h"

namespace bodyslam::cyclevo {

// DenseFlow runs the kernel (dense_flow_kernel.h) on CPU float frames, one pair per thread, and
// the same algorithm as LibTorch ops (DenseFlowOps) on any other device or type.
torch::Tensor DenseFlow(const torch::Tensor& first, const torch::Tensor& second,
                        const std::vector<int>& levels = {kFlowLevels});
torch::Tensor DenseFlowOps(const torch::Tensor& first, const torch::Tensor& second,
                           const std::vector<int>& levels = {kFlowLevels});

}  // namespace bodyslam::cyclevo
