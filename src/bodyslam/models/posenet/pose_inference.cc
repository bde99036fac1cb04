#include "bodyslam/models/posenet/pose_inference.h"

#include <ATen/Parallel.h>

#include <array>
#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::models {
namespace nn = torch::nn;

namespace {

constexpr int kPairChannels = 2 * cyclevo::kImageChannels;

// Pixels per task of the instance-norm kernel (a few hundred KB of activations).
constexpr int64_t kPixelsPerTask = 1024;

int64_t Reflect(int64_t i, int64_t n) {
  if (i < 0) return -i;
  if (i >= n) return 2 * (n - 1) - i;
  return i;
}

int64_t Single(const torch::ExpandingArray<2>& a, const char* what) {
  if ((*a)[0] != (*a)[1]) throw Error(Str("FastPoseNet: non-square ", what, " is not supported"));
  return (*a)[0];
}

// Per-channel sums of x and x^2 over `pixels` NHWC pixels of `channels` floats.
__attribute__((target_clones("avx512f", "avx2", "default"))) void AccumulateMoments(
    const float* __restrict x, int64_t pixels, int64_t channels, double* __restrict sum,
    double* __restrict sq) {
  for (int64_t p = 0; p < pixels; ++p) {
    const float* row = x + p * channels;
    for (int64_t c = 0; c < channels; ++c) {
      const double v = row[c];
      sum[c] += v;
      sq[c] += v * v;
    }
  }
}

__attribute__((target_clones("avx512f", "avx2", "default"))) void NormalizeRelu(
    float* __restrict x, int64_t pixels, int64_t channels, const float* __restrict mean,
    const float* __restrict invstd) {
  for (int64_t p = 0; p < pixels; ++p) {
    float* row = x + p * channels;
    for (int64_t c = 0; c < channels; ++c) {
      const float v = (row[c] - mean[c]) * invstd[c];
      row[c] = v > 0.0f ? v : 0.0f;
    }
  }
}

// The float of each uint8 value as CropsToTensor computes it (u / 127.5 - 1 in float).
const std::array<float, 256>& ByteToUnit() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(i) / 127.5f - 1.0f;
    return t;
  }();
  return table;
}

// LibTorch's prepacked oneDNN convolution (registered when LibTorch is built with MKLDNN).
const c10::OperatorHandle* PrepackOp() {
  static const auto op =
      c10::Dispatcher::singleton().findSchema({"mkldnn_prepacked::conv2d_prepack", ""});
  return op ? &*op : nullptr;
}
const c10::OperatorHandle* RunOp() {
  static const auto op =
      c10::Dispatcher::singleton().findSchema({"mkldnn_prepacked::conv2d_run", ""});
  return op ? &*op : nullptr;
}

int64_t ConvOutputSide(int64_t in, int64_t kernel, int64_t stride, int64_t padding) {
  return (in + 2 * padding - kernel) / stride + 1;
}

}  // namespace

torch::Tensor PaddedPairInput(const uint8_t* prev_rgb, const uint8_t* cur_rgb, int count, int crop,
                              int pad) {
  TORCH_CHECK(pad < crop, "PaddedPairInput: padding ", pad, " >= crop ", crop);
  const int64_t side = crop + 2 * pad;
  torch::Tensor x = torch::empty({count, kPairChannels, side, side},
                                 torch::TensorOptions()
                                     .dtype(torch::kFloat32)
                                     .memory_format(torch::MemoryFormat::ChannelsLast));
  float* out = x.data_ptr<float>();
  const auto& unit = ByteToUnit();
  const int64_t rows = static_cast<int64_t>(count) * side;
  at::parallel_for(0, rows, 16, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      const int64_t n = r / side, y = Reflect(r % side - pad, crop);
      const size_t src_row = (static_cast<size_t>(n) * crop + y) * crop * 3;
      const uint8_t* a = prev_rgb + src_row;
      const uint8_t* b = cur_rgb + src_row;
      float* dst = out + r * side * kPairChannels;
      for (int64_t xo = 0; xo < side; ++xo) {
        const int64_t xs = Reflect(xo - pad, crop) * 3;
        dst[0] = unit[a[xs]];
        dst[1] = unit[a[xs + 1]];
        dst[2] = unit[a[xs + 2]];
        dst[3] = unit[b[xs]];
        dst[4] = unit[b[xs + 1]];
        dst[5] = unit[b[xs + 2]];
        dst += kPairChannels;
      }
    }
  });
  return x;
}

void InstanceNormReluInPlace(torch::Tensor& x, double eps) {
  TORCH_CHECK(x.dim() == 4 && x.scalar_type() == torch::kFloat32 &&
                  x.is_contiguous(torch::MemoryFormat::ChannelsLast),
              "InstanceNormReluInPlace expects a channels-last float [N, C, H, W], got ",
              x.sizes());
  const int64_t n = x.size(0), channels = x.size(1), pixels = x.size(2) * x.size(3);
  const int64_t tasks_per_image = (pixels + kPixelsPerTask - 1) / kPixelsPerTask;
  const int64_t tasks = n * tasks_per_image;
  float* data = x.data_ptr<float>();
  auto task_range = [&](int64_t t) {
    const int64_t image = t / tasks_per_image, first = (t % tasks_per_image) * kPixelsPerTask;
    return std::array<int64_t, 2>{image * pixels + first, std::min(kPixelsPerTask, pixels - first)};
  };
  std::vector<double> partial(static_cast<size_t>(tasks * 2 * channels), 0.0);
  at::parallel_for(0, tasks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t t = begin; t < end; ++t) {
      const auto [offset, count] = task_range(t);
      double* sum = partial.data() + t * 2 * channels;
      AccumulateMoments(data + offset * channels, count, channels, sum, sum + channels);
    }
  });
  std::vector<float> mean(static_cast<size_t>(n * channels)), invstd(mean.size());
  for (int64_t image = 0; image < n; ++image) {
    for (int64_t c = 0; c < channels; ++c) {
      double s = 0, q = 0;
      for (int64_t k = 0; k < tasks_per_image; ++k) {
        const double* p = partial.data() + (image * tasks_per_image + k) * 2 * channels;
        s += p[c];
        q += p[channels + c];
      }
      const double m = s / static_cast<double>(pixels);
      const double var = std::max(0.0, q / static_cast<double>(pixels) - m * m);
      mean[image * channels + c] = static_cast<float>(m);
      invstd[image * channels + c] = static_cast<float>(1.0 / std::sqrt(var + eps));
    }
  }
  at::parallel_for(0, tasks, 1, [&](int64_t begin, int64_t end) {
    for (int64_t t = begin; t < end; ++t) {
      const auto [offset, count] = task_range(t);
      const int64_t image = t / tasks_per_image;
      NormalizeRelu(data + offset * channels, count, channels, mean.data() + image * channels,
                    invstd.data() + image * channels);
    }
  });
}

FastPoseNet::FastPoseNet(cyclevo::EncoderImpl& encoder, cyclevo::PoseTailImpl& tail, int crop,
                         Precision precision) {
  if (precision == Precision::kBf16) conv_dtype_ = torch::kBFloat16;
  if (encoder.inputs().coordinates || tail.pool() == cyclevo::PosePool::kFlatten)
    throw Error(
        "FastPoseNet: model.coordinates and model.pose_pool flatten run the modules' "
        "forward");
  moments_ = tail.pool() == cyclevo::PosePool::kMoments;
  inputs_ = encoder.inputs();
  torch::NoGradGuard no_grad;
  const auto cl = torch::MemoryFormat::ChannelsLast;
  auto conv_stage = [&](nn::Conv2dImpl& conv) {
    const auto& o = conv.options;
    if (o.groups() != 1 || Single(o.dilation(), "dilation") != 1 ||
        !c10::get_if<torch::ExpandingArray<2>>(&o.padding()) ||
        !c10::get_if<torch::enumtype::kZeros>(&o.padding_mode()))
      throw Error("FastPoseNet: only plain zero-padded convolutions are supported");
    Stage s;
    s.weight = conv.weight.detach().to(conv_dtype_).contiguous(cl);
    if (conv.bias.defined()) s.bias = conv.bias.detach().to(conv_dtype_).contiguous();
    s.stride = Single(o.stride(), "stride");
    s.padding = Single(c10::get<torch::ExpandingArray<2>>(o.padding()), "padding");
    return s;
  };
  // The encoder's layers in order: [ReflectionPad] Conv [Norm] ReLU, repeated.
  std::vector<std::shared_ptr<nn::Module>> layers;
  for (const auto& m : encoder.modules(/*include_self=*/false))
    if (!m->as<nn::Sequential>()) layers.push_back(m);
  size_t i = 0;
  if (i < layers.size()) {
    if (auto* pad = layers[i]->as<nn::ReflectionPad2d>()) {
      const auto& p = *pad->options.padding();
      if (p[0] != p[1] || p[0] != p[2] || p[0] != p[3])
        throw Error("FastPoseNet: non-uniform reflection padding is not supported");
      reflection_pad_ = static_cast<int>(p[0]);
      ++i;
    }
  }
  while (i < layers.size()) {
    auto* conv = layers[i]->as<nn::Conv2d>();
    if (!conv) throw Error(Str("FastPoseNet: unexpected encoder layer ", layers[i]->name()));
    Stage s = conv_stage(*conv);
    ++i;
    s.norm = cyclevo::Norm::kNone;
    if (i < layers.size()) {
      if (auto* in = layers[i]->as<nn::InstanceNorm2d>()) {
        if (in->options.affine() || in->options.track_running_stats())
          throw Error("FastPoseNet: affine / tracked instance norm is not supported");
        s.norm = cyclevo::Norm::kInstance;
        s.eps = in->options.eps();
        ++i;
      } else if (auto* bn = layers[i]->as<nn::BatchNorm2d>()) {
        s.norm = cyclevo::Norm::kBatch;
        s.eps = bn->options.eps();
        s.bn_mean = bn->running_mean.detach().clone();
        s.bn_var = bn->running_var.detach().clone();
        if (bn->options.affine()) {
          s.bn_weight = bn->weight.detach().clone();
          s.bn_bias = bn->bias.detach().clone();
        }
        ++i;
      }
    }
    if (i >= layers.size() || !layers[i]->as<nn::ReLU>())
      throw Error("FastPoseNet: every encoder convolution must end in a ReLU");
    ++i;
    stages_.push_back(std::move(s));
  }
  if (stages_.empty()) throw Error("FastPoseNet: the encoder has no convolution");

  std::shared_ptr<nn::Module> conv, hidden, out;
  for (const auto& item : tail.named_children()) {
    if (item.key() == "conv") conv = item.value();
    if (item.key() == "hidden") hidden = item.value();
    if (item.key() == "out") out = item.value();
  }
  if (!conv || !hidden || !out || !conv->as<nn::Conv2d>() || !hidden->as<nn::Linear>() ||
      !out->as<nn::Linear>())
    throw Error("FastPoseNet: the pose tail is not conv + hidden + out");
  tail_conv_ = conv_stage(*conv->as<nn::Conv2d>());
  hidden_w_ = hidden->as<nn::Linear>()->weight.detach().clone();
  hidden_b_ = hidden->as<nn::Linear>()->bias.detach().clone();
  out_w_ = out->as<nn::Linear>()->weight.detach().clone();
  out_b_ = out->as<nn::Linear>()->bias.detach().clone();

  // Pack each convolution's weights for its input size (batch 1; other batches reuse them).
  tail_conv_.fused_relu = true;
  for (Stage& s : stages_) s.fused_relu = s.norm == cyclevo::Norm::kNone;
  if (PrepackOp() && RunOp()) {
    int64_t side = crop + 2 * reflection_pad_;
    auto pack = [&](Stage& s) {
      const int64_t in_channels = s.weight.size(1), kernel = s.weight.size(2);
      torch::jit::Stack stack;
      stack.emplace_back(s.weight);
      stack.emplace_back(s.bias.defined() ? c10::IValue(s.bias) : c10::IValue());
      stack.emplace_back(std::vector<int64_t>{s.stride, s.stride});
      stack.emplace_back(std::vector<int64_t>{s.padding, s.padding});
      stack.emplace_back(std::vector<int64_t>{1, 1});
      stack.emplace_back(int64_t{1});
      stack.emplace_back(std::vector<int64_t>{1, in_channels, side, side});
      stack.emplace_back(std::string(s.fused_relu ? "relu" : "none"));
      PrepackOp()->callBoxed(&stack);
      s.packed = std::move(stack.at(0));
      side = ConvOutputSide(side, kernel, s.stride, s.padding);
    };
    for (Stage& s : stages_) pack(s);
    pack(tail_conv_);
  }
}

torch::Tensor FastPoseNet::Conv(const Stage& s, const torch::Tensor& x) const {
  torch::Tensor y;
  if (!s.packed.isNone()) {
    torch::jit::Stack stack{x, s.packed};
    RunOp()->callBoxed(&stack);
    y = stack.at(0).toTensor();
  } else {
    y = at::conv2d(x, s.weight, s.bias, {s.stride, s.stride}, {s.padding, s.padding});
    if (s.fused_relu) y.relu_();
  }
  if (y.scalar_type() != torch::kFloat32) y = y.to(torch::kFloat32);
  return y.contiguous(torch::MemoryFormat::ChannelsLast);
}

torch::Tensor FastPoseNet::Encode(torch::Tensor x) const {
  const auto cl = torch::MemoryFormat::ChannelsLast;
  for (const Stage& s : stages_) {
    if (x.scalar_type() != conv_dtype_) x = x.to(conv_dtype_);
    torch::Tensor y = Conv(s, x);
    if (s.norm == cyclevo::Norm::kInstance) {
      InstanceNormReluInPlace(y, s.eps);
    } else if (s.norm == cyclevo::Norm::kBatch) {
      y = at::batch_norm(y, s.bn_weight, s.bn_bias, s.bn_mean, s.bn_var, /*training=*/false, 0.0,
                         s.eps, /*cudnn_enabled=*/false)
              .contiguous(cl);
      y.relu_();
    }  // "none": the ReLU ran in Conv
    x = std::move(y);
  }
  return x;
}

torch::Tensor FastPoseNet::Tail(const torch::Tensor& z) const {
  torch::Tensor x = Conv(tail_conv_, z.scalar_type() == conv_dtype_ ? z : z.to(conv_dtype_));
  // After the ReLU (fused into the convolution): model.pose_pool's mean or moments.
  x = moments_ ? cyclevo::MomentsPool(x) : x.mean({2, 3});
  x = at::linear(x, hidden_w_, hidden_b_).relu_();
  return cyclevo::PoseFromVector7(at::linear(x, out_w_, out_b_)).M;
}

torch::Tensor FastPoseNet::Forward(const uint8_t* prev_rgb, const uint8_t* cur_rgb, int count,
                                   int crop) const {
  if (inputs_.flow)  // the flow needs the unpadded pair first
    return ForwardPair(PaddedPairInput(prev_rgb, cur_rgb, count, crop, /*pad=*/0));
  return Tail(Encode(PaddedPairInput(prev_rgb, cur_rgb, count, crop, reflection_pad_)));
}

torch::Tensor FastPoseNet::ForwardPair(const torch::Tensor& pair) const {
  torch::Tensor x = cyclevo::EncoderInput(pair.to(torch::kFloat32), inputs_);
  if (reflection_pad_ > 0)
    x = at::reflection_pad2d(x,
                             {reflection_pad_, reflection_pad_, reflection_pad_, reflection_pad_});
  return Tail(Encode(x.contiguous(torch::MemoryFormat::ChannelsLast)));
}

}  // namespace bodyslam::models
