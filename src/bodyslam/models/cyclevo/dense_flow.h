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
//   torch::Tensor flow = DenseFlow(prev, cur);  // [B, 2, H, W]
//   // pixel x of prev is at x + flow[x] in cur (pixels; channel 0 along x, 1 along y)
//
// Frames are [B, 3, H, W] in [-1, 1]. No gradient flows through the flow (it is computed under
// NoGradGuard): it is a measurement of the inputs, like a feature tracker's.
#pragma once

#include <torch/torch.h>

namespace bodyslam::cyclevo {

// The algorithm, fixed so that the C++ and the Python peer (bench/cyclevo_peer.py, dense_flow)
// compute the same numbers:
// - each frame to grey (the mean of its channels), divided by its mean, then locally normalised:
//   less the mean of its kFlowNormWindow box, over that box's standard deviation plus
//   kFlowNormEpsilon. The light rides with the camera, so shading changes from frame to frame;
//   brightness constancy holds for what is left (on data/synth_vs val_1 this took the median
//   flow error from 2.2 px to 0.5 px);
// - a pyramid of kFlowLevels levels (2x2 average pooling; fewer where the frame is smaller than
//   8 px at the coarsest level), coarse to fine, the flow doubled and bilinearly upsampled from
//   level to level;
// - per level kFlowIterations Gauss-Newton steps of each pixel's own Lucas-Kanade window
//   (kFlowWindow x kFlowWindow box): the gradient of `first` (central differences), the error of
//   `second` sampled at x + flow (bilinear, border), linearised to the pixel's own flow, the 2x2
//   system with kFlowDamping added to its diagonal, each step clamped to +-1 px per axis.
inline constexpr int kFlowLevels = 3;
inline constexpr int kFlowIterations = 5;
inline constexpr int kFlowWindow = 7;
inline constexpr double kFlowDamping = 0.1;
inline constexpr int kFlowNormWindow = 15;
inline constexpr double kFlowNormEpsilon = 0.01;
// The flow enters the encoder in units of 2 px (model.flow_input).
inline constexpr double kFlowInputScale = 0.5;

torch::Tensor DenseFlow(const torch::Tensor& first, const torch::Tensor& second);

}  // namespace bodyslam::cyclevo
