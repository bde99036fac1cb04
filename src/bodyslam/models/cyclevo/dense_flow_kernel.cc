#include "bodyslam/models/cyclevo/dense_flow_kernel.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace bodyslam::cyclevo {
namespace {

using Plane = std::vector<float>;  // row-major [height, width]

struct Size {
  int64_t height, width;
  int64_t area() const { return height * width; }
};

// The mean over a `side` x `side` box around each pixel, edges replicated: a row pass into
// `rows`, then a column pass into `out`.
void BoxMean(const Plane& in, Size s, int side, Plane& rows, Plane& out) {
  const int64_t r = side / 2;
  std::vector<float> padded(s.width + 2 * r);
  rows.resize(s.area());
  out.resize(s.area());
  for (int64_t y = 0; y < s.height; ++y) {
    const float* row = in.data() + y * s.width;
    for (int64_t x = 0; x < s.width + 2 * r; ++x)
      padded[x] = row[std::clamp<int64_t>(x - r, 0, s.width - 1)];
    float* sum = rows.data() + y * s.width;
    std::fill(sum, sum + s.width, 0.0f);
    for (int64_t k = 0; k < side; ++k)
      for (int64_t x = 0; x < s.width; ++x) sum[x] += padded[x + k];
  }
  const float scale = 1.0f / static_cast<float>(side * side);
  for (int64_t y = 0; y < s.height; ++y) {
    float* sum = out.data() + y * s.width;
    std::fill(sum, sum + s.width, 0.0f);
    for (int64_t k = -r; k <= r; ++k) {
      const float* row = rows.data() + std::clamp<int64_t>(y + k, 0, s.height - 1) * s.width;
      for (int64_t x = 0; x < s.width; ++x) sum[x] += row[x];
    }
    for (int64_t x = 0; x < s.width; ++x) sum[x] *= scale;
  }
}

// Grey (the mean of the channels) + 1, over its own mean, then less its kFlowNormWindow box mean,
// over that box's standard deviation + kFlowNormEpsilon (dense_flow.h).
Plane NormalisedGrey(const float* rgb, Size s) {
  const int64_t n = s.area();
  Plane grey(n);
  double total = 0;
  for (int64_t i = 0; i < n; ++i) {
    grey[i] = (rgb[i] + rgb[n + i] + rgb[2 * n + i]) / 3.0f + 1.0f;
    total += grey[i];
  }
  const float mean = std::max(static_cast<float>(total / static_cast<double>(n)), 1e-6f);
  Plane squares(n);
  for (int64_t i = 0; i < n; ++i) {
    grey[i] /= mean;
    squares[i] = grey[i] * grey[i];
  }
  Plane rows, local_mean, local_square;
  BoxMean(grey, s, kFlowNormWindow, rows, local_mean);
  BoxMean(squares, s, kFlowNormWindow, rows, local_square);
  const float epsilon = static_cast<float>(kFlowNormEpsilon);
  for (int64_t i = 0; i < n; ++i) {
    const float m = local_mean[i];
    const float sd = std::sqrt(std::max(local_square[i] - m * m, 0.0f));
    grey[i] = (grey[i] - m) / (sd + epsilon);
  }
  return grey;
}

// 2x2 average pooling (an odd last row or column dropped).
Plane Halve(const Plane& in, Size s, Size half) {
  Plane out(half.area());
  for (int64_t y = 0; y < half.height; ++y)
    for (int64_t x = 0; x < half.width; ++x) {
      const float* a = in.data() + 2 * y * s.width + 2 * x;
      out[y * half.width + x] = (a[0] + a[1] + a[s.width] + a[s.width + 1]) / 4.0f;
    }
  return out;
}

// Bilinear resize of one flow channel from `from` to `to` (half-pixel centres, as
// align_corners = false), times 2: the coarser level's flow in the finer level's pixels.
Plane UpsampleDoubled(const float* in, Size from, Size to) {
  auto source = [](int64_t i, int64_t in_size, int64_t out_size, int64_t& i0, int64_t& i1,
                   float& w1) {
    const float scale = static_cast<float>(in_size) / static_cast<float>(out_size);
    const float src = std::max(scale * (static_cast<float>(i) + 0.5f) - 0.5f, 0.0f);
    i0 = static_cast<int64_t>(src);
    i1 = i0 + (i0 < in_size - 1 ? 1 : 0);
    w1 = src - static_cast<float>(i0);
  };
  Plane out(to.area());
  for (int64_t y = 0; y < to.height; ++y) {
    int64_t y0, y1;
    float wy;
    source(y, from.height, to.height, y0, y1, wy);
    for (int64_t x = 0; x < to.width; ++x) {
      int64_t x0, x1;
      float wx;
      source(x, from.width, to.width, x0, x1, wx);
      const float top = (1 - wx) * in[y0 * from.width + x0] + wx * in[y0 * from.width + x1];
      const float bottom = (1 - wx) * in[y1 * from.width + x0] + wx * in[y1 * from.width + x1];
      out[y * to.width + x] = 2.0f * ((1 - wy) * top + wy * bottom);
    }
  }
  return out;
}

// `plane` at (x, y), bilinear, the coordinates clamped to the frame (grid_sample's border).
float Sample(const Plane& plane, Size s, float x, float y) {
  const int64_t w = s.width, h = s.height;
  const float sx = std::clamp(x, 0.0f, static_cast<float>(w - 1));
  const float sy = std::clamp(y, 0.0f, static_cast<float>(h - 1));
  const int64_t x0 = static_cast<int64_t>(sx), y0 = static_cast<int64_t>(sy);
  const int64_t x1 = std::min(x0 + 1, w - 1), y1 = std::min(y0 + 1, h - 1);
  const float wx = sx - static_cast<float>(x0), wy = sy - static_cast<float>(y0);
  return (1 - wy) * ((1 - wx) * plane[y0 * w + x0] + wx * plane[y0 * w + x1]) +
         wy * ((1 - wx) * plane[y1 * w + x0] + wx * plane[y1 * w + x1]);
}

// One pyramid level: refines the flow (fu, fv) of first -> second, kFlowIterations Gauss-Newton
// steps of each pixel's own Lucas-Kanade window (dense_flow.h; the tensor form's RefineLevel).
void RefineLevel(const Plane& first, const Plane& second, Size s, Plane& fu, Plane& fv) {
  const int64_t n = s.area(), w = s.width, h = s.height;
  Plane ix(n), iy(n), ixx(n), ixy(n), iyy(n);
  for (int64_t y = 0; y < h; ++y)
    for (int64_t x = 0; x < w; ++x) {
      const int64_t i = y * w + x;
      const float* row = first.data() + y * w;
      ix[i] = (row[std::min(x + 1, w - 1)] - row[std::max<int64_t>(x - 1, 0)]) / 2.0f;
      iy[i] = (first[std::min(y + 1, h - 1) * w + x] - first[std::max<int64_t>(y - 1, 0) * w + x]) /
              2.0f;
      ixx[i] = ix[i] * ix[i];
      ixy[i] = ix[i] * iy[i];
      iyy[i] = iy[i] * iy[i];
    }
  Plane rows, sxx, sxy, syy;
  BoxMean(ixx, s, kFlowWindow, rows, sxx);
  BoxMean(ixy, s, kFlowWindow, rows, sxy);
  BoxMean(iyy, s, kFlowWindow, rows, syy);
  const float damping = static_cast<float>(kFlowDamping);
  Plane det(n);
  for (int64_t i = 0; i < n; ++i)
    det[i] = (sxx[i] + damping) * (syy[i] + damping) - sxy[i] * sxy[i];

  Plane ex(n), ey(n), px(n), py(n), box_ex, box_ey, box_px, box_py;
  for (int k = 0; k < kFlowIterations; ++k) {
    // The error of `second` sampled at x + flow.
    for (int64_t y = 0; y < h; ++y)
      for (int64_t x = 0; x < w; ++x) {
        const int64_t i = y * w + x;
        const float warped =
            Sample(second, s, static_cast<float>(x) + fu[i], static_cast<float>(y) + fv[i]);
        const float error = warped - first[i];
        ex[i] = ix[i] * error;
        ey[i] = iy[i] * error;
        px[i] = ixx[i] * fu[i] + ixy[i] * fv[i];
        py[i] = ixy[i] * fu[i] + iyy[i] * fv[i];
      }
    BoxMean(ex, s, kFlowWindow, rows, box_ex);
    BoxMean(ey, s, kFlowWindow, rows, box_ey);
    BoxMean(px, s, kFlowWindow, rows, box_px);
    BoxMean(py, s, kFlowWindow, rows, box_py);
    // Each pixel's window errors moved to its own flow to first order, then the damped 2x2 solve,
    // each step clamped to +-1 px per axis.
    for (int64_t i = 0; i < n; ++i) {
      const float axx = sxx[i] + damping, ayy = syy[i] + damping, axy = sxy[i];
      const float bx = box_ex[i] - box_px[i] + sxx[i] * fu[i] + axy * fv[i];
      const float by = box_ey[i] - box_py[i] + axy * fu[i] + syy[i] * fv[i];
      const float du = -(ayy * bx - axy * by) / det[i];
      const float dv = -(axx * by - axy * bx) / det[i];
      fu[i] += std::clamp(du, -1.0f, 1.0f);
      fv[i] += std::clamp(dv, -1.0f, 1.0f);
    }
  }
}

// The normalised grey of both frames at every level of the deepest pyramid asked for.
struct Pyramids {
  std::vector<Size> sizes;
  std::vector<Plane> firsts, seconds;
};

Pyramids BuildPyramids(const float* first, const float* second, Size full, int levels) {
  Pyramids p{{full}, {NormalisedGrey(first, full)}, {NormalisedGrey(second, full)}};
  while (static_cast<int>(p.sizes.size()) < levels &&
         std::min(p.sizes.back().height, p.sizes.back().width) >= 16) {
    const Size s = p.sizes.back(), half{s.height / 2, s.width / 2};
    p.firsts.push_back(Halve(p.firsts.back(), s, half));
    p.seconds.push_back(Halve(p.seconds.back(), s, half));
    p.sizes.push_back(half);
  }
  return p;
}

struct FlowPlanes {
  Plane u, v;
};

// Coarse to fine over the first `levels` levels of `p`.
FlowPlanes PyramidFlow(const Pyramids& p, int levels) {
  FlowPlanes f;
  const size_t depth = std::min<size_t>(static_cast<size_t>(levels), p.sizes.size());
  for (size_t level = depth; level-- > 0;) {
    const Size s = p.sizes[level];
    if (f.u.empty()) {
      f.u.assign(s.area(), 0.0f);
      f.v.assign(s.area(), 0.0f);
    } else {
      const Size coarse = p.sizes[level + 1];
      f.u = UpsampleDoubled(f.u.data(), coarse, s);
      f.v = UpsampleDoubled(f.v.data(), coarse, s);
    }
    RefineLevel(p.firsts[level], p.seconds[level], s, f.u, f.v);
  }
  return f;
}

// Per pixel, the mean over its kFlowWindow box of |second(x + flow) - first| (dense_flow_kernel.h).
Plane Residual(const Pyramids& p, const FlowPlanes& f) {
  const Size s = p.sizes[0];
  Plane error(s.area()), rows, box;
  for (int64_t y = 0; y < s.height; ++y)
    for (int64_t x = 0; x < s.width; ++x) {
      const int64_t i = y * s.width + x;
      error[i] = std::abs(
          Sample(p.seconds[0], s, static_cast<float>(x) + f.u[i], static_cast<float>(y) + f.v[i]) -
          p.firsts[0][i]);
    }
  BoxMean(error, s, kFlowWindow, rows, box);
  return box;
}

}  // namespace

void DenseFlowKernel(const float* first, const float* second, int64_t height, int64_t width,
                     float* flow, const std::vector<int>& levels) {
  const Size full{height, width};
  const Pyramids p =
      BuildPyramids(first, second, full, *std::max_element(levels.begin(), levels.end()));
  FlowPlanes best = PyramidFlow(p, levels.front());
  if (levels.size() > 1) {
    Plane best_residual = Residual(p, best);
    for (size_t k = 1; k < levels.size(); ++k) {
      const FlowPlanes candidate = PyramidFlow(p, levels[k]);
      const Plane residual = Residual(p, candidate);
      for (int64_t i = 0; i < full.area(); ++i)
        if (residual[i] < best_residual[i]) {
          best.u[i] = candidate.u[i];
          best.v[i] = candidate.v[i];
          best_residual[i] = residual[i];
        }
    }
  }
  std::copy(best.u.begin(), best.u.end(), flow);
  std::copy(best.v.begin(), best.v.end(), flow + height * width);
}

}  // namespace bodyslam::cyclevo
