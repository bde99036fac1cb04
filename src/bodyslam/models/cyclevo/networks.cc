#include "bodyslam/models/cyclevo/networks.h"

#include <algorithm>

#include "bodyslam/geometry/torch_quaternion.h"
#include "bodyslam/models/cyclevo/dense_flow.h"
#include "bodyslam/models/cyclevo/fast_layers.h"

namespace bodyslam::cyclevo {
namespace nn = torch::nn;

namespace {

constexpr double kLeakySlope = 0.2;     // LeakyReLU slope of the PatchGAN (CycleGAN, pix2pix)
constexpr int kMaxWidthMultiplier = 8;  // PatchGAN width cap (64 * 8 = 512)

// Convs feeding a BatchNorm need no bias (the norm's shift replaces it); CycleGAN keeps the bias
// for InstanceNorm (no affine) and for no norm.
bool UseBias(Norm norm) { return norm != Norm::kBatch; }

void AddNorm(nn::Sequential& seq, Norm norm, int channels) {
  switch (norm) {
    case Norm::kInstance:
      seq->push_back(nn::InstanceNorm2d(nn::InstanceNorm2dOptions(channels)));
      break;
    case Norm::kBatch:
      seq->push_back(nn::BatchNorm2d(nn::BatchNorm2dOptions(channels)));
      break;
    case Norm::kNone:
      break;
  }
}

nn::Conv2d Conv(int in, int out, int kernel, int stride, int padding, bool bias) {
  return nn::Conv2d(nn::Conv2dOptions(in, out, kernel).stride(stride).padding(padding).bias(bias));
}

void CheckFrames(const torch::Tensor& x, int channels, const char* what) {
  TORCH_CHECK(x.dim() == 4 && x.size(1) == channels, "cyclevo: ", what, " expects [B, ", channels,
              ", H, W], got ", x.sizes());
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Poses

RelativePose PoseFromVector7(const torch::Tensor& raw) {
  TORCH_CHECK(raw.dim() == 2 && raw.size(1) == kPoseDims,
              "cyclevo: pose vector expects [B, 7], got ", raw.sizes());
  RelativePose pose;
  pose.t = raw.slice(1, 0, 3);
  torch::Tensor q = geometry::NormalizeQuaternion(raw.slice(1, 3, 7));
  // Canonical sign w >= 0 (a multiplication by +-1: differentiable, the rotation unchanged).
  const torch::Tensor sign = torch::where(q.select(1, 0) < 0, -torch::ones_like(q.select(1, 0)),
                                          torch::ones_like(q.select(1, 0)));
  pose.q = q * sign.unsqueeze(1);
  pose.R = geometry::QuaternionWxyzToRotation(pose.q);
  const int64_t batch = raw.size(0);
  torch::Tensor top = torch::cat({pose.R, pose.t.unsqueeze(2)}, 2);  // [B, 3, 4]
  torch::Tensor bottom = torch::zeros({batch, 1, 4}, raw.options());
  bottom.select(2, 3).fill_(1.0);
  pose.M = torch::cat({top, bottom}, 1);
  return pose;
}

RelativePose PoseFromMatrix(const torch::Tensor& M) {
  TORCH_CHECK(M.dim() == 3 && M.size(1) == 4 && M.size(2) == 4,
              "cyclevo: motion matrices expect [B, 4, 4], got ", M.sizes());
  const torch::Tensor R = M.slice(1, 0, 3).slice(2, 0, 3);
  const torch::Tensor t = M.slice(1, 0, 3).select(2, 3);
  return PoseFromVector7(torch::cat({t, geometry::RotationToQuaternionWxyz(R)}, 1));
}

RelativePose IdentityPose(int64_t batch, const torch::TensorOptions& options) {
  torch::Tensor raw = torch::zeros({batch, kPoseDims}, options);
  raw.select(1, 3).fill_(1.0);
  return PoseFromVector7(raw);
}

WarpedView WarpWithIntrinsics(const torch::Tensor& source, const torch::Tensor& target_depth,
                              const torch::Tensor& pose7, const torch::Tensor& intrinsics) {
  TORCH_CHECK(source.dim() == 4, "cyclevo: WarpFrame expects a source [B, C, H, W], got ",
              source.sizes());
  const int64_t batch = source.size(0), height = source.size(2), width = source.size(3);
  TORCH_CHECK(target_depth.dim() == 4 && target_depth.size(0) == batch &&
                  target_depth.size(1) == 1 && target_depth.size(2) == height &&
                  target_depth.size(3) == width,
              "cyclevo: WarpFrame expects a depth [", batch, ", 1, ", height, ", ", width,
              "], got ", target_depth.sizes());
  TORCH_CHECK(pose7.dim() == 2 && pose7.size(0) == batch && pose7.size(1) == kPoseDims,
              "cyclevo: WarpFrame expects a pose [", batch, ", 7], got ", pose7.sizes());
  TORCH_CHECK(intrinsics.dim() == 2 && intrinsics.size(0) == batch && intrinsics.size(1) == 4,
              "cyclevo: WarpFrame expects intrinsics [", batch, ", 4], got ", intrinsics.sizes());
  const auto opts = source.options();
  const torch::Tensor p7 = pose7.to(source.dtype());
  const torch::Tensor t = p7.slice(1, 0, 3);  // [B, 3]
  const torch::Tensor R =
      geometry::QuaternionWxyzToRotation(geometry::NormalizeQuaternion(p7.slice(1, 3, 7)));
  const torch::Tensor k = intrinsics.to(source.dtype());
  const torch::Tensor fx = k.slice(1, 0, 1), fy = k.slice(1, 1, 2);  // [B, 1]
  const torch::Tensor cx = k.slice(1, 2, 3), cy = k.slice(1, 3, 4);
  const torch::Tensor u = torch::arange(width, opts).view({1, width}).expand({height, width});
  const torch::Tensor v = torch::arange(height, opts).view({height, 1}).expand({height, width});
  // Rays with z = 1, [B, 3, H*W].
  const torch::Tensor uf = u.reshape({1, -1}), vf = v.reshape({1, -1});
  const torch::Tensor rays =
      torch::stack({(uf - cx) / fx, (vf - cy) / fy, torch::ones({batch, height * width}, opts)}, 1);
  const torch::Tensor points = rays * target_depth.view({batch, 1, -1});  // [B, 3, N]
  const torch::Tensor moved = torch::bmm(R, points) + t.unsqueeze(2);
  const torch::Tensor z = moved.select(1, 2).clamp_min(1e-3);
  const torch::Tensor us = fx * moved.select(1, 0) / z + cx;  // [B, N]
  const torch::Tensor vs = fy * moved.select(1, 1) / z + cy;
  // grid_sample with align_corners: -1 and 1 are the centres of the first and last pixels.
  const torch::Tensor grid = torch::stack({2.0 * us / std::max<int64_t>(width - 1, 1) - 1.0,
                                           2.0 * vs / std::max<int64_t>(height - 1, 1) - 1.0},
                                          2)
                                 .view({batch, height, width, 2});
  WarpedView out;
  out.image = torch::nn::functional::grid_sample(source, grid,
                                                 torch::nn::functional::GridSampleFuncOptions()
                                                     .mode(torch::kBilinear)
                                                     .padding_mode(torch::kBorder)
                                                     .align_corners(true));
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor inside = (us >= 0) & (us <= width - 1) & (vs >= 0) & (vs <= height - 1) &
                                 (moved.select(1, 2) > 1e-3) & (target_depth.view({batch, -1}) > 0);
    out.valid = inside.to(source.dtype()).view({batch, 1, height, width});
  }
  return out;
}

torch::Tensor WarpFrame(const torch::Tensor& source, const torch::Tensor& target_depth,
                        const torch::Tensor& pose7, double focal) {
  TORCH_CHECK(focal > 0, "cyclevo: WarpFrame needs a focal length > 0, got ", focal);
  TORCH_CHECK(source.dim() == 4, "cyclevo: WarpFrame expects a source [B, C, H, W], got ",
              source.sizes());
  const double cx = (source.size(3) - 1) / 2.0, cy = (source.size(2) - 1) / 2.0;
  const torch::Tensor intrinsics = torch::tensor({focal, focal, cx, cy}, source.options())
                                       .view({1, 4})
                                       .expand({source.size(0), 4});
  return WarpWithIntrinsics(source, target_depth, pose7, intrinsics).image;
}

// ---------------------------------------------------------------------------------------------
// Modules

ResidualBlockImpl::ResidualBlockImpl(int channels, Norm norm) {
  block_ = nn::Sequential();
  block_->push_back(nn::ReflectionPad2d(nn::ReflectionPad2dOptions(1)));
  block_->push_back(Conv(channels, channels, 3, 1, 0, UseBias(norm)));
  AddNorm(block_, norm, channels);
  block_->push_back(nn::ReLU());
  block_->push_back(nn::ReflectionPad2d(nn::ReflectionPad2dOptions(1)));
  block_->push_back(Conv(channels, channels, 3, 1, 0, UseBias(norm)));
  AddNorm(block_, norm, channels);
  register_module("block", block_);
}

torch::Tensor ResidualBlockImpl::forward(const torch::Tensor& x) {
  return x + ForwardLayers(block_, x);
}

EncoderImpl::EncoderImpl(const NetworkOptions& options) {
  options.Check();
  const auto& widths = options.encoder_widths;
  const bool bias = UseBias(options.norm);
  layers_ = nn::Sequential();
  inputs_.image = options.image_input;
  inputs_.flow = options.flow_input;
  inputs_.coordinates = options.coordinates;
  inputs_.flow_levels = options.flow_levels;
  layers_->push_back(nn::ReflectionPad2d(nn::ReflectionPad2dOptions(3)));
  layers_->push_back(Conv(inputs_.Channels(), widths[0], 7, 1, 0, bias));
  AddNorm(layers_, options.norm, widths[0]);
  layers_->push_back(nn::ReLU());
  for (size_t i = 1; i < widths.size(); ++i) {
    layers_->push_back(Conv(widths[i - 1], widths[i], 3, 2, 1, bias));
    AddNorm(layers_, options.norm, widths[i]);
    layers_->push_back(nn::ReLU());
  }
  register_module("layers", layers_);
}

torch::Tensor EncoderImpl::forward(const torch::Tensor& pair) {
  CheckFrames(pair, 2 * kImageChannels, "Encoder");
  return ForwardLayers(layers_, EncoderInput(pair, inputs_));
}

int EncoderInputs::Channels() const {
  return (image ? 2 * kImageChannels : 0) + (flow ? 2 : 0) + (coordinates ? 2 : 0);
}

torch::Tensor EncoderInput(const torch::Tensor& pair, const EncoderInputs& inputs) {
  if (inputs.image && !inputs.flow && !inputs.coordinates) return pair;
  std::vector<torch::Tensor> parts;
  if (inputs.image) parts.push_back(pair);
  if (inputs.flow)
    parts.push_back(DenseFlow(pair.slice(1, 0, kImageChannels), pair.slice(1, kImageChannels),
                              inputs.flow_levels) *
                    kFlowInputScale);
  if (inputs.coordinates) parts.push_back(PixelCoordinates(pair));
  return parts.size() == 1 ? parts[0] : torch::cat(parts, 1);
}

torch::Tensor PixelCoordinates(const torch::Tensor& like) {
  const int64_t batch = like.size(0), height = like.size(2), width = like.size(3);
  const auto opts = like.options();
  const torch::Tensor x = torch::linspace(-1, 1, width, opts).view({1, 1, 1, width});
  const torch::Tensor y = torch::linspace(-1, 1, height, opts).view({1, 1, height, 1});
  return torch::cat({x.expand({batch, 1, height, width}), y.expand({batch, 1, height, width})}, 1);
}

torch::Tensor MomentsPool(const torch::Tensor& z) {
  const torch::Tensor xy = PixelCoordinates(z);
  return torch::cat(
      {z.mean({2, 3}), (z * xy.slice(1, 0, 1)).mean({2, 3}), (z * xy.slice(1, 1, 2)).mean({2, 3})},
      1);
}

PoseTailImpl::PoseTailImpl(const NetworkOptions& options) {
  options.Check();
  conv_ = register_module(
      "conv", Conv(options.encoder_widths.back(), options.pose_conv_width, 3, 2, 1, true));
  const int64_t side = (options.LatentSize() + 1) / 2;  // the stride-2 conv's output side
  pool_ = options.pose_pool;
  const int64_t per_channel = pool_ == PosePool::kMoments   ? 3
                              : pool_ == PosePool::kFlatten ? side * side
                                                            : 1;
  const int64_t inputs = options.pose_conv_width * per_channel;
  hidden_ = register_module("hidden", nn::Linear(inputs, options.pose_hidden));
  out_ = register_module("out", nn::Linear(options.pose_hidden, kPoseDims));
  ResetOutputBias();
}

void PoseTailImpl::ResetOutputBias() {
  torch::NoGradGuard no_grad;
  out_->bias.zero_();
  out_->bias[3].fill_(1.0);  // q = (1, 0, 0, 0): the identity rotation
}

torch::Tensor PoseTailImpl::Raw(const torch::Tensor& z) {
  torch::Tensor x = torch::relu(conv_->forward(z));
  switch (pool_) {
    case PosePool::kMean:  // [B, C]
      x = x.mean({2, 3});
      break;
    case PosePool::kMoments:  // [B, 3C]
      x = MomentsPool(x);
      break;
    case PosePool::kFlatten:  // [B, C s^2], divided by s: the mean's scale at initialisation
      x = x.flatten(1) / static_cast<double>(x.size(2));
      break;
  }
  x = torch::relu(hidden_->forward(x));
  return out_->forward(x);
}

RelativePose PoseTailImpl::forward(const torch::Tensor& z) { return PoseFromVector7(Raw(z)); }

PoseConditioningImpl::PoseConditioningImpl(const NetworkOptions& options) {
  options.Check();
  const int width = options.encoder_widths.back();
  fuse_ = register_module("fuse", Conv(width + kPoseDims, width, 1, 1, 0, true));
}

torch::Tensor PoseConditioningImpl::forward(const torch::Tensor& z, const torch::Tensor& pose7) {
  TORCH_CHECK(z.dim() == 4, "cyclevo: PoseConditioning expects z [B, C, h, w], got ", z.sizes());
  TORCH_CHECK(pose7.dim() == 2 && pose7.size(0) == z.size(0) && pose7.size(1) == kPoseDims,
              "cyclevo: PoseConditioning expects a pose [", z.size(0), ", 7], got ", pose7.sizes());
  const torch::Tensor tiled =
      pose7.to(z.dtype()).view({z.size(0), kPoseDims, 1, 1}).expand({-1, -1, z.size(2), z.size(3)});
  return fuse_->forward(torch::cat({z, tiled}, 1));
}

DecoderImpl::DecoderImpl(const NetworkOptions& options) {
  options.Check();
  const auto& widths = options.encoder_widths;
  layers_ = nn::Sequential();
  for (int i = 0; i < options.residual_blocks; ++i) {
    layers_->push_back(ResidualBlock(widths.back(), options.norm));
  }
  // Upsampling: nearest x2 + Conv3x3 + ReLU (no norm, as the authors' code), back along widths.
  for (size_t i = widths.size() - 1; i >= 1; --i) {
    layers_->push_back(nn::Upsample(
        nn::UpsampleOptions().scale_factor(std::vector<double>{2.0, 2.0}).mode(torch::kNearest)));
    layers_->push_back(Conv(widths[i], widths[i - 1], 3, 1, 1, true));
    layers_->push_back(nn::ReLU());
  }
  layers_->push_back(nn::ReflectionPad2d(nn::ReflectionPad2dOptions(3)));
  if (options.translate == Translate::kWarp) {
    layers_->push_back(Conv(widths[0], 1, 7, 1, 0, true));  // disparity logit
  } else {
    layers_->push_back(Conv(widths[0], kImageChannels, 7, 1, 0, true));
    layers_->push_back(nn::Tanh());
  }
  register_module("layers", layers_);
}

torch::Tensor DecoderImpl::forward(const torch::Tensor& z) { return ForwardLayers(layers_, z); }

GeneratorImpl::GeneratorImpl(const NetworkOptions& options) : options_(options) {
  options.Check();
  encoder = register_module("encoder", Encoder(options));
  pose_tail = register_module("pose_tail", PoseTail(options));
  if (options.HasDecoder()) {
    conditioning = register_module("conditioning", PoseConditioning(options));
    decoder = register_module("decoder", Decoder(options));
  }
  if (options.depth_head) depth_head = register_module("depth_head", DepthHead(options));
  InitWeights(*this, options);
  pose_tail->ResetOutputBias();
}

RelativePose GeneratorImpl::Pose(const torch::Tensor& first, const torch::Tensor& second) {
  CheckFrames(first, kImageChannels, "Generator::Pose (first frame)");
  CheckFrames(second, kImageChannels, "Generator::Pose (second frame)");
  return pose_tail->forward(encoder->forward(torch::cat({first, second}, 1)));
}

GeneratorImpl::PoseAndDepth GeneratorImpl::PoseWithDepth(const torch::Tensor& first,
                                                         const torch::Tensor& second) {
  CheckFrames(first, kImageChannels, "Generator::PoseWithDepth (first frame)");
  CheckFrames(second, kImageChannels, "Generator::PoseWithDepth (second frame)");
  TORCH_CHECK(!depth_head.is_empty(), "Generator::PoseWithDepth needs model.depth_head");
  const torch::Tensor z = encoder->forward(torch::cat({first, second}, 1));
  return {pose_tail->forward(z), depth_head->forward(z)};
}

DepthHeadImpl::DepthHeadImpl(const NetworkOptions& options) {
  const int width = options.encoder_widths.back();
  layers_ =
      register_module("layers", nn::Sequential(Conv(width, 32, 3, 1, 1, /*bias=*/true), nn::ReLU(),
                                               Conv(32, 1, 3, 1, 1, /*bias=*/true)));
}

torch::Tensor DepthHeadImpl::forward(const torch::Tensor& z) { return layers_->forward(z); }

torch::Tensor GeneratorImpl::Translate(const torch::Tensor& frame, const torch::Tensor& pose7) {
  CheckFrames(frame, kImageChannels, "Generator::Translate");
  TORCH_CHECK(options_.HasDecoder(),
              "cyclevo: model.translate: depth has no decoder; its frames are warped with the "
              "data's depth (WarpWithIntrinsics)");
  if (options_.translate == Translate::kWarp)
    return WarpFrame(frame, TargetDepth(frame, pose7), pose7, options_.WarpFocal());
  const torch::Tensor z = encoder->forward(torch::cat({frame, frame}, 1));
  return decoder->forward(conditioning->forward(z, pose7));
}

torch::Tensor GeneratorImpl::TargetDepth(const torch::Tensor& frame, const torch::Tensor& pose7) {
  CheckFrames(frame, kImageChannels, "Generator::TargetDepth");
  TORCH_CHECK(options_.translate == Translate::kWarp,
              "cyclevo: TargetDepth needs model.translate: warp (the decoder outputs frames)");
  const torch::Tensor z = encoder->forward(torch::cat({frame, frame}, 1));
  const torch::Tensor logit = decoder->forward(conditioning->forward(z, pose7));
  constexpr double kMinDisparity = 1.0 / kWarpMaxDepth, kMaxDisparity = 1.0 / kWarpMinDepth;
  return 1.0 / (kMinDisparity + (kMaxDisparity - kMinDisparity) * torch::sigmoid(logit));
}

DiscriminatorImpl::DiscriminatorImpl(const NetworkOptions& options) {
  options.Check();
  const DiscriminatorOptions& d = options.discriminator;
  const bool bias = UseBias(options.norm);
  const auto width = [&](int i) { return d.base_width * std::min(1 << i, kMaxWidthMultiplier); };
  const auto leaky = [] {
    return nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(kLeakySlope));
  };
  layers_ = nn::Sequential();
  layers_->push_back(Conv(kImageChannels, width(0), 4, 2, 1, true));
  layers_->push_back(leaky());
  if (d.variant == DiscriminatorVariant::kPatchGan) {
    // CycleGAN's NLayerDiscriminator: n_layers - 1 more stride-2 convs, one stride-1, the output.
    for (int i = 1; i < d.n_layers; ++i) {
      layers_->push_back(Conv(width(i - 1), width(i), 4, 2, 1, bias));
      AddNorm(layers_, options.norm, width(i));
      layers_->push_back(leaky());
    }
    layers_->push_back(Conv(width(d.n_layers - 1), width(d.n_layers), 4, 1, 1, bias));
    AddNorm(layers_, options.norm, width(d.n_layers));
    layers_->push_back(leaky());
    layers_->push_back(Conv(width(d.n_layers), 1, 4, 1, 1, true));
  } else {
    // The authors' variant: n_layers more stride-2 blocks, ZeroPad(1, 0, 1, 0), Conv4x4 pad 1.
    for (int i = 1; i <= d.n_layers; ++i) {
      layers_->push_back(Conv(width(i - 1), width(i), 4, 2, 1, bias));
      AddNorm(layers_, options.norm, width(i));
      layers_->push_back(leaky());
    }
    layers_->push_back(nn::ZeroPad2d(nn::ZeroPad2dOptions({1, 0, 1, 0})));
    layers_->push_back(Conv(width(d.n_layers), 1, 4, 1, 1, true));
  }
  register_module("layers", layers_);
  InitWeights(*this, options);
}

torch::Tensor DiscriminatorImpl::forward(const torch::Tensor& image) {
  CheckFrames(image, kImageChannels, "Discriminator");
  return ForwardLayers(layers_, image);
}

// ---------------------------------------------------------------------------------------------
// Helpers

void InitWeights(torch::nn::Module& module, const NetworkOptions& options) {
  if (options.init != Init::kNormal) return;
  torch::NoGradGuard no_grad;
  for (const auto& child : module.modules(/*include_self=*/false)) {
    if (auto* conv = child->as<nn::Conv2d>()) {
      conv->weight.normal_(0.0, options.init_gain);
      if (conv->bias.defined()) conv->bias.zero_();
    } else if (auto* linear = child->as<nn::Linear>()) {
      linear->weight.normal_(0.0, options.init_gain);
      if (linear->bias.defined()) linear->bias.zero_();
    } else if (auto* bn = child->as<nn::BatchNorm2d>()) {
      bn->weight.normal_(1.0, options.init_gain);
      bn->bias.zero_();
    }
  }
}

FrozenParameters::FrozenParameters(const std::vector<torch::nn::Module*>& modules) {
  for (torch::nn::Module* module : modules) {
    for (torch::Tensor& p : module->parameters()) {
      if (p.requires_grad()) {
        p.requires_grad_(false);
        frozen_.push_back(p);
      }
    }
  }
}

FrozenParameters::~FrozenParameters() {
  for (torch::Tensor& p : frozen_) p.requires_grad_(true);
}

}  // namespace bodyslam::cyclevo
