#include "bodyslam/models/cyclevo/dense_flow.h"

#include <algorithm>
#include <vector>

namespace bodyslam::cyclevo {
namespace F = torch::nn::functional;

namespace {

// The mean over a `side` x `side` box around each pixel (replicated edges).
torch::Tensor BoxMean(const torch::Tensor& x, int side) {
  const int64_t r = side / 2;
  return F::avg_pool2d(F::pad(x, F::PadFuncOptions({r, r, r, r}).mode(torch::kReplicate)),
                       F::AvgPool2dFuncOptions(side).stride(1));
}

// Grey (the mean of the channels), divided by its own mean, then each pixel less the mean of its
// kFlowNormWindow box over that box's standard deviation (+ kFlowNormEpsilon): what is left is
// the texture, not the shading, which the light riding with the camera changes from frame to
// frame. [B, 3, H, W] -> [B, 1, H, W].
torch::Tensor NormalisedGrey(const torch::Tensor& frame) {
  torch::Tensor grey = frame.mean(1, /*keepdim=*/true) + 1.0;
  grey = grey / grey.mean({2, 3}, /*keepdim=*/true).clamp_min(1e-6);
  const torch::Tensor mean = BoxMean(grey, kFlowNormWindow);
  const torch::Tensor sd =
      (BoxMean(grey * grey, kFlowNormWindow) - mean * mean).clamp_min(0).sqrt();
  return (grey - mean) / (sd + kFlowNormEpsilon);
}

torch::Tensor Box(const torch::Tensor& x) { return BoxMean(x, kFlowWindow); }

// The bilinear sample of `image` [B, 1, H, W] at x + flow (coordinates clamped to the frame;
// align_corners: pixel centres at integers, -1 and 1 at the first and last pixel).
torch::Tensor SampleAtFlow(const torch::Tensor& image, const torch::Tensor& flow) {
  const int64_t height = image.size(2), width = image.size(3);
  const auto opts = image.options();
  const torch::Tensor u = torch::arange(width, opts).view({1, 1, width});
  const torch::Tensor v = torch::arange(height, opts).view({1, height, 1});
  const double sx = width > 1 ? 2.0 / (width - 1) : 0.0, sy = height > 1 ? 2.0 / (height - 1) : 0.0;
  const torch::Tensor gx = (u + flow.select(1, 0)) * sx - 1.0;
  const torch::Tensor gy = (v + flow.select(1, 1)) * sy - 1.0;
  return F::grid_sample(image, torch::stack({gx, gy}, 3),
                        F::GridSampleFuncOptions()
                            .mode(torch::kBilinear)
                            .padding_mode(torch::kBorder)
                            .align_corners(true));
}

// One pyramid level: refines `flow` [B, 2, H, W] of first -> second.
torch::Tensor RefineLevel(const torch::Tensor& first, const torch::Tensor& second,
                          torch::Tensor flow) {
  const torch::Tensor padded =
      F::pad(first, F::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReplicate));
  const torch::Tensor ix =
      (padded.slice(2, 1, -1).slice(3, 2) - padded.slice(2, 1, -1).slice(3, 0, -2)) / 2;
  const torch::Tensor iy =
      (padded.slice(2, 2).slice(3, 1, -1) - padded.slice(2, 0, -2).slice(3, 1, -1)) / 2;
  // The gradient's products, once per level: the 2x2 system and every step's linearisation.
  const torch::Tensor ixx = ix * ix, ixy = ix * iy, iyy = iy * iy;
  const torch::Tensor axx = Box(ixx) + kFlowDamping;
  const torch::Tensor axy = Box(ixy);
  const torch::Tensor ayy = Box(iyy) + kFlowDamping;
  const torch::Tensor det = axx * ayy - axy * axy;
  for (int k = 0; k < kFlowIterations; ++k) {
    const torch::Tensor error = SampleAtFlow(second, flow) - first;
    // Each pixel's own Lucas-Kanade step: the window's errors, each at its own pixel's flow, moved
    // to this pixel's flow f (to first order: e(y) + g(y)^T (f - f(y)), g the gradient). Summing
    // the neighbours' errors as they are would couple the pixels, and that iteration diverges.
    const torch::Tensor fu = flow.slice(1, 0, 1), fv = flow.slice(1, 1, 2);
    const torch::Tensor bx =
        Box(ix * error) - Box(ixx * fu + ixy * fv) + (axx - kFlowDamping) * fu + axy * fv;
    const torch::Tensor by =
        Box(iy * error) - Box(ixy * fu + iyy * fv) + axy * fu + (ayy - kFlowDamping) * fv;
    const torch::Tensor du = -(ayy * bx - axy * by) / det;
    const torch::Tensor dv = -(axx * by - axy * bx) / det;
    flow = flow + torch::cat({du, dv}, 1).clamp(-1.0, 1.0);
  }
  return flow;
}

// Per pixel, the mean over its kFlowWindow box of |second(x + flow) - first| (dense_flow_kernel.h).
torch::Tensor Residual(const torch::Tensor& first, const torch::Tensor& second,
                       const torch::Tensor& flow) {
  return Box((SampleAtFlow(second, flow) - first).abs());
}

void CheckInputs(const torch::Tensor& first, const torch::Tensor& second,
                 const std::vector<int>& levels) {
  TORCH_CHECK(first.dim() == 4 && first.sizes() == second.sizes() && first.size(1) == 3,
              "cyclevo: DenseFlow expects two frames [B, 3, H, W] of one size, got ", first.sizes(),
              " and ", second.sizes());
  TORCH_CHECK(!levels.empty(), "cyclevo: DenseFlow needs at least one pyramid depth");
  for (const int l : levels)
    TORCH_CHECK(l >= 1 && l <= kMaxFlowLevels, "cyclevo: DenseFlow levels must be 1..",
                kMaxFlowLevels, ", got ", l);
}

}  // namespace

torch::Tensor DenseFlow(const torch::Tensor& first, const torch::Tensor& second,
                        const std::vector<int>& levels) {
  CheckInputs(first, second, levels);
  if (!first.is_cpu() || !second.is_cpu() || first.scalar_type() != torch::kFloat32)
    return DenseFlowOps(first, second, levels);
  torch::NoGradGuard no_grad;
  const torch::Tensor a = first.contiguous(), b = second.contiguous();
  const int64_t batch = a.size(0), height = a.size(2), width = a.size(3);
  torch::Tensor flow = torch::empty({batch, 2, height, width}, a.options());
  const float* pa = a.data_ptr<float>();
  const float* pb = b.data_ptr<float>();
  float* out = flow.data_ptr<float>();
  const int64_t frame = 3 * height * width;
  at::parallel_for(0, batch, 1, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i)
      DenseFlowKernel(pa + i * frame, pb + i * frame, height, width, out + i * 2 * height * width,
                      levels);
  });
  return flow;
}

torch::Tensor DenseFlowOps(const torch::Tensor& first, const torch::Tensor& second,
                           const std::vector<int>& levels) {
  CheckInputs(first, second, levels);
  torch::NoGradGuard no_grad;
  std::vector<torch::Tensor> firsts{NormalisedGrey(first.to(torch::kFloat32))};
  std::vector<torch::Tensor> seconds{NormalisedGrey(second.to(torch::kFloat32))};
  const int deepest = *std::max_element(levels.begin(), levels.end());
  while (static_cast<int>(firsts.size()) < deepest &&
         std::min(firsts.back().size(2), firsts.back().size(3)) >= 16) {
    firsts.push_back(F::avg_pool2d(firsts.back(), F::AvgPool2dFuncOptions(2)));
    seconds.push_back(F::avg_pool2d(seconds.back(), F::AvgPool2dFuncOptions(2)));
  }
  // Coarse to fine over the first `depth` levels.
  auto pyramid_flow = [&](int depth) {
    torch::Tensor flow;
    for (size_t level = std::min<size_t>(depth, firsts.size()); level-- > 0;) {
      const torch::Tensor& f = firsts[level];
      if (!flow.defined()) {
        flow = torch::zeros({f.size(0), 2, f.size(2), f.size(3)}, f.options());
      } else {
        flow = 2.0 * F::interpolate(flow, F::InterpolateFuncOptions()
                                              .size(std::vector<int64_t>{f.size(2), f.size(3)})
                                              .mode(torch::kBilinear)
                                              .align_corners(false));
      }
      flow = RefineLevel(f, seconds[level], flow);
    }
    return flow;
  };
  // With several depths, each pixel keeps the flow with the lowest residual (the first on ties).
  torch::Tensor best = pyramid_flow(levels.front());
  if (levels.size() > 1) {
    torch::Tensor best_residual = Residual(firsts[0], seconds[0], best);
    for (size_t k = 1; k < levels.size(); ++k) {
      const torch::Tensor candidate = pyramid_flow(levels[k]);
      const torch::Tensor residual = Residual(firsts[0], seconds[0], candidate);
      const torch::Tensor better = residual < best_residual;  // [B, 1, H, W]
      best = torch::where(better, candidate, best);
      best_residual = torch::where(better, residual, best_residual);
    }
  }
  return best.to(first.scalar_type());
}

}  // namespace bodyslam::cyclevo
