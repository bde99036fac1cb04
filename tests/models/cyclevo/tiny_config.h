// A tiny CycleVO config and synthetic frames shared by the cyclevo tests.
#pragma once

#include <torch/torch.h>

#include "bodyslam/models/cyclevo/options.h"

namespace bodyslam::cyclevo::testing {

// crop 32, widths 8/16/32 (z is 32 x 8 x 8), 2 residual blocks, small pose tail and PatchGAN.
inline NetworkOptions TinyNetworkOptions() {
  NetworkOptions o;
  o.crop = 32;
  o.encoder_widths = {8, 16, 32};
  o.residual_blocks = 2;
  o.pose_conv_width = 16;
  o.pose_hidden = 16;
  o.discriminator.base_width = 8;
  o.discriminator.n_layers = 2;
  return o;
}

// A smooth pattern in [-1, 1] [B, 3, size, size], shifted by `shift` pixels along x: frame pairs
// with a known, small motion.
inline torch::Tensor PatternFrames(int64_t batch, int64_t size, double shift) {
  const torch::Tensor x = torch::arange(size, torch::kFloat).view({1, 1, 1, size}) + shift;
  const torch::Tensor y = torch::arange(size, torch::kFloat).view({1, 1, size, 1});
  const torch::Tensor phase = torch::arange(batch * 3, torch::kFloat).view({batch, 3, 1, 1});
  return 0.9 * torch::sin(0.31 * x + 0.17 * y + phase) * torch::cos(0.07 * x - 0.23 * y + phase);
}

}  // namespace bodyslam::cyclevo::testing
