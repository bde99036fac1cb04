// CPU fast paths for the memory-bound layers of the CycleVO networks (for training speed):
// instance norm fused with its activation, reflection padding, in one pass each way instead of
// LibTorch's generic kernels (instance norm runs as a batch norm over a [1, B*C, H, W] view in
// LibTorch 1.13; ReLU / LeakyReLU then read and write the tensor again).
//
// The same function as the layers they replace, forward and backward, to float rounding: tests
// compare them with the LibTorch modules (models/cyclevo fast_layers_test). They apply to
// contiguous float32 CPU tensors; anything else (CUDA, float64) takes the LibTorch ops.
// `train.fast_layers: false` (SetFastLayers(false)) turns them off, for measuring their effect.
#pragma once

#include <torch/torch.h>

namespace bodyslam::cyclevo {

enum class Activation { kNone, kRelu, kLeakyRelu };

// Whether the fast paths are used (default on; train.fast_layers: false turns them off).
bool FastLayersEnabled();
void SetFastLayers(bool enabled);

// InstanceNorm2d without affine parameters or running statistics (eps as given), followed by
// `activation` (negative slope `slope` for kLeakyRelu). x: [B, C, H, W]. Differentiable in x.
torch::Tensor InstanceNormActivation(const torch::Tensor& x, double eps, Activation activation,
                                     double slope = 0.0);

// ReflectionPad2d(pad) on all four sides: [B, C, H, W] -> [B, C, H + 2 pad, W + 2 pad], pad < H, W.
torch::Tensor ReflectionPad(const torch::Tensor& x, int64_t pad);

// Runs the layers of `seq` in order like Sequential::forward, with the fast paths where they
// apply: ReflectionPad2d with equal padding, InstanceNorm2d (no affine, no running stats)
// followed by ReLU or LeakyReLU (or alone).
torch::Tensor ForwardLayers(torch::nn::Sequential& seq, torch::Tensor x);

}  // namespace bodyslam::cyclevo
