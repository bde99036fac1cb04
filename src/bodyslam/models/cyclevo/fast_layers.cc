#include "bodyslam/models/cyclevo/fast_layers.h"

#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <iterator>
#include <string>

#include "bodyslam/models/cyclevo/winograd_conv.h"

// Compiled with -fopenmp (src/bodyslam/models/cyclevo/CMakeLists.txt) so at::parallel_for runs on
// LibTorch's OpenMP threads and `omp simd` reductions vectorise.

namespace bodyslam::cyclevo {
namespace nn = torch::nn;
using torch::autograd::AutogradContext;
using torch::autograd::tensor_list;

namespace {

std::atomic<bool> g_fast{true};

bool Applies(const torch::Tensor& x) {
  return FastLayersEnabled() && x.device().is_cpu() && x.scalar_type() == torch::kFloat &&
         x.dim() == 4 && x.layout() == torch::kStrided;
}

// Planes per parallel task: about 32k floats each.
int64_t Grain(int64_t plane_size) {
  return std::max<int64_t>(1, 32768 / std::max<int64_t>(plane_size, 1));
}

// ---- instance norm + activation -------------------------------------------------------------

// x, y: planes x size; mean, rstd: planes.
void InstanceNormForwardKernel(const float* x, float* y, float* mean_out, float* rstd_out,
                               int64_t planes, int64_t size, double eps, Activation act,
                               float slope) {
  at::parallel_for(0, planes, Grain(size), [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      const float* xp = x + p * size;
      float* yp = y + p * size;
      double sum = 0;
#pragma omp simd reduction(+ : sum)
      for (int64_t i = 0; i < size; ++i) sum += xp[i];
      const double mean = sum / size;
      const float mean_f = static_cast<float>(mean);
      double sq = 0;
#pragma omp simd reduction(+ : sq)
      for (int64_t i = 0; i < size; ++i) {
        const float d = xp[i] - mean_f;
        sq += static_cast<double>(d) * d;
      }
      const double rstd = 1.0 / std::sqrt(sq / size + eps);
      const float a = static_cast<float>(rstd);
      const float b = static_cast<float>(-mean * rstd);
      mean_out[p] = mean_f;
      rstd_out[p] = a;
      switch (act) {
        case Activation::kNone:
#pragma omp simd
          for (int64_t i = 0; i < size; ++i) yp[i] = xp[i] * a + b;
          break;
        case Activation::kRelu:
          // NaN stays NaN (as torch::relu), so non-finite steps are still seen.
#pragma omp simd
          for (int64_t i = 0; i < size; ++i) {
            const float v = xp[i] * a + b;
            yp[i] = v < 0.0f ? 0.0f : v;
          }
          break;
        case Activation::kLeakyRelu:
#pragma omp simd
          for (int64_t i = 0; i < size; ++i) {
            const float v = xp[i] * a + b;
            yp[i] = v > 0.0f ? v : v * slope;
          }
          break;
      }
    }
  });
}

// dy -> dx for y = act((x - mean) * rstd) per plane.
void InstanceNormBackwardKernel(const float* x, const float* dy, const float* mean_in,
                                const float* rstd_in, float* dx, int64_t planes, int64_t size,
                                Activation act, float slope) {
  at::parallel_for(0, planes, Grain(size), [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      const float* xp = x + p * size;
      const float* gp = dy + p * size;
      float* dp = dx + p * size;
      const float a = rstd_in[p];
      const float b = -mean_in[p] * a;
      // g = dy * act'(xhat); the mean of g and of g * xhat.
      double sum_g = 0, sum_gx = 0;
#pragma omp simd reduction(+ : sum_g, sum_gx)
      for (int64_t i = 0; i < size; ++i) {
        const float xhat = xp[i] * a + b;
        float g = gp[i];
        if (act == Activation::kRelu) g = xhat <= 0.0f ? 0.0f : g;
        if (act == Activation::kLeakyRelu) g = xhat > 0.0f ? g : g * slope;
        sum_g += g;
        sum_gx += static_cast<double>(g) * xhat;
      }
      const float mean_g = static_cast<float>(sum_g / size);
      const float mean_gx = static_cast<float>(sum_gx / size);
#pragma omp simd
      for (int64_t i = 0; i < size; ++i) {
        const float xhat = xp[i] * a + b;
        float g = gp[i];
        if (act == Activation::kRelu) g = xhat <= 0.0f ? 0.0f : g;
        if (act == Activation::kLeakyRelu) g = xhat > 0.0f ? g : g * slope;
        dp[i] = a * (g - mean_g - xhat * mean_gx);
      }
    }
  });
}

struct InstanceNormActivationFn : torch::autograd::Function<InstanceNormActivationFn> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& input, double eps,
                               int64_t act, double slope) {
    const torch::Tensor x = input.contiguous();
    const int64_t planes = x.size(0) * x.size(1), size = x.size(2) * x.size(3);
    torch::Tensor y = torch::empty_like(x, torch::MemoryFormat::Contiguous);
    torch::Tensor stats = torch::empty({2, planes}, x.options());
    InstanceNormForwardKernel(x.data_ptr<float>(), y.data_ptr<float>(), stats[0].data_ptr<float>(),
                              stats[1].data_ptr<float>(), planes, size, eps,
                              static_cast<Activation>(act), static_cast<float>(slope));
    ctx->save_for_backward({x, stats});
    ctx->saved_data["act"] = act;
    ctx->saved_data["slope"] = slope;
    return y;
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const auto saved = ctx->get_saved_variables();
    const torch::Tensor& x = saved[0];
    const torch::Tensor& stats = saved[1];
    const torch::Tensor dy = grad_outputs[0].contiguous();
    const int64_t planes = x.size(0) * x.size(1), size = x.size(2) * x.size(3);
    torch::Tensor dx = torch::empty_like(x, torch::MemoryFormat::Contiguous);
    InstanceNormBackwardKernel(x.data_ptr<float>(), dy.data_ptr<float>(),
                               stats[0].data_ptr<float>(), stats[1].data_ptr<float>(),
                               dx.data_ptr<float>(), planes, size,
                               static_cast<Activation>(ctx->saved_data["act"].toInt()),
                               static_cast<float>(ctx->saved_data["slope"].toDouble()));
    return {dx, torch::Tensor(), torch::Tensor(), torch::Tensor()};
  }
};

// ---- reflection padding ---------------------------------------------------------------------

inline int64_t Reflect(int64_t i, int64_t n) { return i < 0 ? -i : i >= n ? 2 * (n - 1) - i : i; }

void ReflectionPadForwardKernel(const float* x, float* y, int64_t planes, int64_t h, int64_t w,
                                int64_t pad) {
  const int64_t ho = h + 2 * pad, wo = w + 2 * pad;
  at::parallel_for(0, planes, Grain(ho * wo), [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      for (int64_t r = 0; r < ho; ++r) {
        const float* src = x + (p * h + Reflect(r - pad, h)) * w;
        float* dst = y + (p * ho + r) * wo;
        for (int64_t c = 0; c < pad; ++c) dst[c] = src[pad - c];
        std::memcpy(dst + pad, src, sizeof(float) * w);
        for (int64_t c = 0; c < pad; ++c) dst[pad + w + c] = src[w - 2 - c];
      }
    }
  });
}

// The sum of the output gradients over the output pixels that copy each input pixel, in the
// order of the output pixels.
void ReflectionPadBackwardKernel(const float* gy, float* gx, int64_t planes, int64_t h, int64_t w,
                                 int64_t pad) {
  const int64_t ho = h + 2 * pad, wo = w + 2 * pad;
  at::parallel_for(0, planes, Grain(ho * wo), [&](int64_t begin, int64_t end) {
    for (int64_t p = begin; p < end; ++p) {
      float* plane = gx + p * h * w;
      std::memset(plane, 0, sizeof(float) * h * w);
      for (int64_t r = 0; r < ho; ++r) {
        const float* src = gy + (p * ho + r) * wo;
        float* dst = plane + Reflect(r - pad, h) * w;
        for (int64_t c = 0; c < pad; ++c) dst[pad - c] += src[c];
#pragma omp simd
        for (int64_t c = 0; c < w; ++c) dst[c] += src[pad + c];
        for (int64_t c = 0; c < pad; ++c) dst[w - 2 - c] += src[pad + w + c];
      }
    }
  });
}

struct ReflectionPadFn : torch::autograd::Function<ReflectionPadFn> {
  static torch::Tensor forward(AutogradContext* ctx, const torch::Tensor& input, int64_t pad) {
    const torch::Tensor x = input.contiguous();
    const int64_t b = x.size(0), c = x.size(1), h = x.size(2), w = x.size(3);
    torch::Tensor y = torch::empty({b, c, h + 2 * pad, w + 2 * pad}, x.options());
    ReflectionPadForwardKernel(x.data_ptr<float>(), y.data_ptr<float>(), b * c, h, w, pad);
    ctx->saved_data["pad"] = pad;
    ctx->saved_data["h"] = h;
    ctx->saved_data["w"] = w;
    return y;
  }

  static tensor_list backward(AutogradContext* ctx, tensor_list grad_outputs) {
    const int64_t pad = ctx->saved_data["pad"].toInt();
    const int64_t h = ctx->saved_data["h"].toInt(), w = ctx->saved_data["w"].toInt();
    const torch::Tensor gy = grad_outputs[0].contiguous();
    const int64_t b = gy.size(0), c = gy.size(1);
    torch::Tensor gx = torch::empty({b, c, h, w}, gy.options());
    ReflectionPadBackwardKernel(gy.data_ptr<float>(), gx.data_ptr<float>(), b * c, h, w, pad);
    return {gx, torch::Tensor()};
  }
};

// A 3x3, stride-1 convolution with equal zero padding, no dilation, one group: Conv3x3's case.
bool Winograd3x3(const nn::Conv2dImpl& conv, int64_t* padding) {
  const auto& o = conv.options;
  const auto* pad = c10::get_if<torch::ExpandingArray<2>>(&o.padding());
  if (pad == nullptr || (*pad)->at(0) != (*pad)->at(1)) return false;
  if (o.kernel_size()->at(0) != 3 || o.kernel_size()->at(1) != 3 || o.stride()->at(0) != 1 ||
      o.stride()->at(1) != 1 || o.dilation()->at(0) != 1 || o.dilation()->at(1) != 1 ||
      o.groups() != 1 || !c10::get_if<torch::enumtype::kZeros>(&o.padding_mode()) || o.transposed())
    return false;
  *padding = (*pad)->at(0);
  return true;
}

bool NeedsGraph(const torch::Tensor& x) {
  return torch::GradMode::is_enabled() && x.requires_grad();
}

}  // namespace

bool FastLayersEnabled() { return g_fast.load(std::memory_order_relaxed); }

void SetFastLayers(bool enabled) { g_fast.store(enabled, std::memory_order_relaxed); }

torch::Tensor InstanceNormActivation(const torch::Tensor& x, double eps, Activation activation,
                                     double slope) {
  TORCH_CHECK(x.dim() == 4, "cyclevo: InstanceNormActivation expects [B, C, H, W], got ",
              x.sizes());
  if (!Applies(x) || x.size(2) * x.size(3) == 0) {
    torch::Tensor y = torch::instance_norm(x, {}, {}, {}, {}, /*use_input_stats=*/true,
                                           /*momentum=*/0.1, eps, /*cudnn_enabled=*/false);
    if (activation == Activation::kRelu) return torch::relu(y);
    if (activation == Activation::kLeakyRelu) return torch::leaky_relu(y, slope);
    return y;
  }
  const auto act = static_cast<int64_t>(activation);
  if (NeedsGraph(x)) return InstanceNormActivationFn::apply(x, eps, act, slope);
  AutogradContext unused;
  return InstanceNormActivationFn::forward(&unused, x, eps, act, slope);
}

torch::Tensor ReflectionPad(const torch::Tensor& x, int64_t pad) {
  TORCH_CHECK(x.dim() == 4, "cyclevo: ReflectionPad expects [B, C, H, W], got ", x.sizes());
  TORCH_CHECK(pad >= 0 && pad < x.size(2) && pad < x.size(3), "cyclevo: ReflectionPad ", pad,
              " needs a larger input than ", x.sizes());
  if (!Applies(x) || pad == 0) return torch::reflection_pad2d(x, {pad, pad, pad, pad});
  if (NeedsGraph(x)) return ReflectionPadFn::apply(x, pad);
  AutogradContext unused;
  return ReflectionPadFn::forward(&unused, x, pad);
}

torch::Tensor ForwardLayers(nn::Sequential& seq, torch::Tensor x) {
  if (!FastLayersEnabled()) return seq->forward(x);
  const auto end = seq->end();
  for (auto it = seq->begin(); it != end;) {
    nn::Module* module = it->ptr().get();
    if (auto* pad = dynamic_cast<nn::ReflectionPad2dImpl*>(module)) {
      const auto& p = pad->options.padding();
      if (p->at(0) == p->at(1) && p->at(0) == p->at(2) && p->at(0) == p->at(3)) {
        x = ReflectionPad(x, p->at(0));
        ++it;
        continue;
      }
    } else if (auto* norm = dynamic_cast<nn::InstanceNorm2dImpl*>(module)) {
      if (!norm->options.affine() && !norm->options.track_running_stats()) {
        auto next = std::next(it);
        Activation act = Activation::kNone;
        double slope = 0;
        if (next != end) {
          nn::Module* following = next->ptr().get();
          if (dynamic_cast<nn::ReLUImpl*>(following) != nullptr) {
            act = Activation::kRelu;
          } else if (auto* leaky = dynamic_cast<nn::LeakyReLUImpl*>(following)) {
            act = Activation::kLeakyRelu;
            slope = leaky->options.negative_slope();
          }
        }
        x = InstanceNormActivation(x, norm->options.eps(), act, slope);
        it = act == Activation::kNone ? next : std::next(next);
        continue;
      }
    } else if (auto* conv = dynamic_cast<nn::Conv2dImpl*>(module)) {
      int64_t padding = -1;
      if (Winograd3x3(*conv, &padding)) {
        x = Conv3x3(x, conv->weight, conv->bias, padding);
        ++it;
        continue;
      }
    }
    x = it->forward(x);
    ++it;
  }
  return x;
}

}  // namespace bodyslam::cyclevo
