// DenseFlow's algorithm (dense_flow.h) on one pair of frames in plain loops, torch-free: the CPU
// path of DenseFlow. The tensor form in dense_flow.cc is the same algorithm as LibTorch ops (any
// device); tests/models/cyclevo/dense_flow_test.cc holds the two to the same flow.
//
// Where the tensor form makes a separate pass (and a tensor) of every step, this makes one pass
// per step over each level's buffers, with the box sums separable (a row pass, then a column
// pass). The sums are taken in another order, so the two agree to float rounding, not bit for bit.
#pragma once

#include <cstdint>
#include <vector>

namespace bodyslam::cyclevo {

// The algorithm, fixed so that the C++ and the Python peer (bench/cyclevo_peer.py, dense_flow)
// compute the same numbers:
// - each frame to grey (the mean of its channels), divided by its mean, then locally normalised:
//   less the mean of its kFlowNormWindow box, over that box's standard deviation plus
//   kFlowNormEpsilon. The light rides with the camera, so shading changes from frame to frame;
//   brightness constancy holds for what is left (on data/synth_vs val_1 this took the median
//   flow error from 2.2 px to 0.5 px);
// - a pyramid of `levels` levels (2x2 average pooling; fewer where the frame is smaller than
//   8 px at the coarsest level), coarse to fine, the flow doubled and bilinearly
//   upsampled from level to level;
// - per level kFlowIterations Gauss-Newton steps of each pixel's own Lucas-Kanade window
//   (kFlowWindow x kFlowWindow box): the gradient of `first` (central differences), the error of
//   `second` sampled at x + flow (bilinear, border), linearised to the pixel's own flow, the 2x2
//   system with kFlowDamping added to its diagonal, each step clamped to +-1 px per axis;
// - with several pyramid depths (model.flow_levels), each pixel takes the flow of the depth whose
//   residual is lowest: the mean over the pixel's kFlowWindow box of |second(x + flow) - first|
//   in the normalised grey (the first depth listed wins a tie). A deeper pyramid follows larger
//   motions and is worse on small ones; the residual tells which a pixel has.
// model.flow_levels' default, {kFlowLevels}: the one pyramid depth the networks before
// 2026-12-25 (session 14) were trained with (docs/cyclevo_training.md, "The flow's pyramid").
inline constexpr int kFlowLevels = 3;
inline constexpr int kMaxFlowLevels = 6;
inline constexpr int kFlowIterations = 5;
inline constexpr int kFlowWindow = 7;
inline constexpr double kFlowDamping = 0.1;
inline constexpr int kFlowNormWindow = 15;
inline constexpr double kFlowNormEpsilon = 0.01;
// The flow enters the encoder in units of 2 px (model.flow_input).
inline constexpr double kFlowInputScale = 0.5;

// `first` and `second`: planar RGB [3, height, width], in [-1, 1]. `flow`: planar [2, height,
// width], pixels (channel 0 along x, 1 along y): pixel x of first is at x + flow[x] in second.
// `levels`: the pyramid depths (each 1..kMaxFlowLevels, at least one).
void DenseFlowKernel(const float* first, const float* second, int64_t height, int64_t width,
                     float* flow, const std::vector<int>& levels = {kFlowLevels});

}  // namespace bodyslam::cyclevo
