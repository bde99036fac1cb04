// The inference-only forward of the pose network (encoder E + pose tail P) that PoseEstimator
// runs by default: the same arithmetic as `pose_tail(encoder(cat(prev, cur)))` on the modules,
// arranged for speed. Torch TUs only.
//
// What differs from the module forward (all exact up to float rounding):
// - activations stay channels-last (NHWC) from the input to the pose tail, so oneDNN runs its
//   NHWC convolutions without reordering activations (the NCHW path reorders every input and
//   output to a blocked layout and back);
// - the uint8 -> [-1, 1] conversion, the pair concatenation and the encoder's reflection padding
//   are one pass writing the padded NHWC input;
// - instance norm + ReLU is one in-place kernel (per-channel mean and variance in double, then
//   normalise and clamp), instead of batch_norm on a reshaped copy plus a separate ReLU;
// - weights are packed once, at construction, into oneDNN's blocked layout for the NHWC
//   convolutions (mkldnn_prepacked::conv2d_prepack / conv2d_run, LibTorch's own inference ops);
//   a convolution followed directly by a ReLU runs it as the convolution's post-op.
// Precision `bf16` (opt-in) runs the convolutions in bfloat16 (AVX512-BF16), the rest in float.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bodyslam/core/precision.h"
#include "bodyslam/models/cyclevo/networks.h"

namespace bodyslam::models {

class FastPoseNet {
 public:
  // Reads the encoder's and tail's layers; throws Error when they are not the sequence the
  // encoder builds (ReflectionPad, Conv, [Norm], ReLU, then Conv stride 2, [Norm], ReLU ...).
  // Modules must be on the CPU.
  // `crop` is the input side (the convolutions' weights are packed for its activation sizes;
  // other sizes still work, at the cost of a reorder per call).
  FastPoseNet(cyclevo::EncoderImpl& encoder, cyclevo::PoseTailImpl& tail, int crop,
              Precision precision);

  // [count, 4, 4] float prev_from_cur matrices of `count` pairs of RGB uint8 crops
  // (count x crop x crop x 3 each, row-major).
  torch::Tensor Forward(const uint8_t* prev_rgb, const uint8_t* cur_rgb, int count, int crop) const;

  // The same on a float pair tensor [N, 6, H, W] in [-1, 1] (tests; the module's input).
  torch::Tensor ForwardPair(const torch::Tensor& pair) const;

 private:
  struct Stage {
    torch::Tensor weight;  // channels-last, in the convolution dtype
    torch::Tensor bias;    // in the convolution dtype (or undefined)
    int64_t stride = 1, padding = 0;
    c10::IValue packed;       // mkldnn_prepacked conv context (None: at::conv2d)
    bool fused_relu = false;  // the packed convolution applies the ReLU
    cyclevo::Norm norm = cyclevo::Norm::kNone;
    double eps = 1e-5;
    torch::Tensor bn_mean, bn_var, bn_weight, bn_bias;  // norm batch
  };
  torch::Tensor Conv(const Stage& s, const torch::Tensor& x) const;
  torch::Tensor Encode(torch::Tensor x) const;  // x: padded NHWC input
  torch::Tensor Tail(const torch::Tensor& z) const;

  int reflection_pad_ = 0;
  std::vector<Stage> stages_;
  Stage tail_conv_;
  torch::Tensor hidden_w_, hidden_b_, out_w_, out_b_;
  torch::ScalarType conv_dtype_ = torch::kFloat32;
  bool moments_ = false;           // model.pose_pool: moments (else mean)
  cyclevo::EncoderInputs inputs_;  // the encoder's (coordinates: never here)
};

// The pose network's input: pairs of RGB uint8 crops -> [N, 6, crop + 2 pad, crop + 2 pad]
// channels-last float in [-1, 1] (prev in channels 0-2, cur in 3-5), reflection-padded by `pad`.
torch::Tensor PaddedPairInput(const uint8_t* prev_rgb, const uint8_t* cur_rgb, int count, int crop,
                              int pad);

// In place on a channels-last [N, C, H, W] float tensor: instance norm (no affine, biased
// variance, `eps`) followed by ReLU.
void InstanceNormReluInPlace(torch::Tensor& x, double eps);

}  // namespace bodyslam::models
