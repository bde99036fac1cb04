// 3x3 stride-1 convolutions by Winograd's minimal filtering, F(4x4, 3x3), forward and backward
// (for training speed). They carry about 94 % of a generator's multiply-adds (the residual
// blocks and the decoder's upsampling convolutions). LibTorch 1.13 runs every CPU convolution with
// oneDNN's direct algorithm, reordering each plain NCHW activation, weight and gradient to a
// blocked layout and back. This runs oneDNN's Winograd primitives instead, with the same reorders:
// about 2.6-3x less time per 3x3 layer, forward plus both gradients, on AVX-512 (measured in
// docs/performance.md).
//
// The same function as at::conv2d up to float rounding. Winograd transforms round differently:
// about 1e-6 relative to the output's magnitude, checked against at::conv2d in
// models/cyclevo winograd_conv_test.
//
// It applies to float32 CPU tensors with a [K, C, 3, 3] weight, stride 1, no dilation, one group
// and equal zero padding on all sides. Anything else, or a CPU without oneDNN's Winograd kernels
// (they need AVX-512), takes at::conv2d.
// `SetWinogradConvolutions(false)` (config: train.conv3x3: direct) or
// `SetFastLayers(false)` (train.fast_layers: false) turns it off.
#pragma once

#include <torch/torch.h>

namespace bodyslam::cyclevo {

// Whether 3x3 stride-1 convolutions run by Winograd (default on).
bool WinogradConvolutionsEnabled();
void SetWinogradConvolutions(bool enabled);

// Whether this CPU has oneDNN's f32 Winograd kernels (probed once, on a tiny convolution).
bool WinogradAvailable();

// conv2d(x, weight, bias, stride 1, padding) for a 3x3 weight; differentiable in all three.
// x: [B, C, H, W]; weight: [K, C, 3, 3]; bias: [K] or undefined.
torch::Tensor Conv3x3(const torch::Tensor& x, const torch::Tensor& weight,
                      const torch::Tensor& bias, int64_t padding);

}  // namespace bodyslam::cyclevo
