#include "bodyslam/models/cyclevo/fast_layers.h"

#include <cmath>
#include <limits>

#include "bodyslam/models/cyclevo/networks.h"
#include "support/test_support.h"
#include "tiny_config.h"

namespace bodyslam::cyclevo {
namespace {

namespace nn = torch::nn;

// Restores the fast-path switch at the end of a test.
struct FastLayersScope {
  explicit FastLayersScope(bool enabled) : before(FastLayersEnabled()) { SetFastLayers(enabled); }
  ~FastLayersScope() { SetFastLayers(before); }
  bool before;
};

double MaxAbsDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

// The LibTorch layers the fast path replaces.
torch::Tensor ReferenceNormActivation(const torch::Tensor& x, Activation act, double slope) {
  torch::Tensor y = nn::InstanceNorm2d(nn::InstanceNorm2dOptions(x.size(1)))->forward(x);
  if (act == Activation::kRelu) return torch::relu(y);
  if (act == Activation::kLeakyRelu) return torch::leaky_relu(y, slope);
  return y;
}

TEST(FastLayers, InstanceNormActivationMatchesLibTorchForwardAndBackward) {
  FastLayersScope fast(true);
  torch::manual_seed(3);
  for (const Activation act : {Activation::kNone, Activation::kRelu, Activation::kLeakyRelu}) {
    // A plane size that is no multiple of the vector width, an offset and a scale per channel.
    const torch::Tensor base = torch::randn({3, 5, 7, 9}) * 3 + torch::randn({1, 5, 1, 1}) * 4;
    const torch::Tensor upstream = torch::randn({3, 5, 7, 9});
    torch::Tensor x_ref = base.clone().requires_grad_(true);
    torch::Tensor x_fast = base.clone().requires_grad_(true);
    const torch::Tensor y_ref = ReferenceNormActivation(x_ref, act, 0.2);
    const torch::Tensor y_fast = InstanceNormActivation(x_fast, 1e-5, act, 0.2);
    EXPECT_LT(MaxAbsDiff(y_ref, y_fast), 1e-5) << static_cast<int>(act);
    // The fast path ran (not the LibTorch fallback).
    EXPECT_NE(y_fast.grad_fn()->name().find("InstanceNormActivationFn"), std::string::npos)
        << y_fast.grad_fn()->name();
    (y_ref * upstream).sum().backward();
    (y_fast * upstream).sum().backward();
    EXPECT_LT(MaxAbsDiff(x_ref.grad(), x_fast.grad()), 1e-4) << static_cast<int>(act);
    // Not all zero (the comparison can fail).
    EXPECT_GT(x_fast.grad().abs().max().item<double>(), 1e-2);
  }
}

TEST(FastLayers, InstanceNormKeepsNaNsSoNonFiniteStepsAreSeen) {
  FastLayersScope fast(true);
  torch::Tensor x = torch::randn({1, 2, 4, 4});
  x[0][1][2][3] = std::numeric_limits<float>::infinity();
  const torch::Tensor y = InstanceNormActivation(x, 1e-5, Activation::kRelu);
  EXPECT_TRUE(torch::isfinite(y[0][0]).all().item<bool>());
  EXPECT_FALSE(torch::isfinite(y[0][1]).all().item<bool>());
}

TEST(FastLayers, ReflectionPadMatchesLibTorchForwardAndBackward) {
  FastLayersScope fast(true);
  torch::manual_seed(4);
  for (const int64_t pad : {1, 3}) {
    const torch::Tensor base = torch::randn({2, 3, 6, 5});
    const torch::Tensor upstream = torch::randn({2, 3, 6 + 2 * pad, 5 + 2 * pad});
    torch::Tensor x_ref = base.clone().requires_grad_(true);
    torch::Tensor x_fast = base.clone().requires_grad_(true);
    const torch::Tensor y_ref = nn::ReflectionPad2d(pad)->forward(x_ref);
    const torch::Tensor y_fast = ReflectionPad(x_fast, pad);
    EXPECT_EQ(MaxAbsDiff(y_ref, y_fast), 0.0) << pad;  // a copy: exact
    EXPECT_NE(y_fast.grad_fn()->name().find("ReflectionPadFn"), std::string::npos)
        << y_fast.grad_fn()->name();
    (y_ref * upstream).sum().backward();
    (y_fast * upstream).sum().backward();
    EXPECT_LT(MaxAbsDiff(x_ref.grad(), x_fast.grad()), 1e-5) << pad;
  }
}

TEST(FastLayers, NetworksGiveTheSameLossAndGradientsWithAndWithoutThem) {
  // A tiny generator and discriminator: output and every parameter's gradient with the fast
  // paths equal those of LibTorch's layers to float rounding.
  const NetworkOptions options = testing::TinyNetworkOptions();
  torch::manual_seed(5);
  Generator g(options);
  Discriminator d(options);
  const torch::Tensor f1 = testing::PatternFrames(2, options.crop, 0.0);
  const torch::Tensor f2 = testing::PatternFrames(2, options.crop, 1.5);
  std::vector<torch::Tensor> outputs, grads;
  for (const bool enabled : {false, true}) {
    FastLayersScope fast(enabled);
    g->zero_grad();
    d->zero_grad();
    const RelativePose pose = g->Pose(f1, f2);
    const torch::Tensor fake = g->Translate(f1, pose);
    const torch::Tensor loss = d->forward(fake).square().mean() + (fake - f2).abs().mean();
    loss.backward();
    outputs.push_back(fake.detach().clone());
    std::vector<torch::Tensor> all;
    for (const auto& p : g->parameters()) all.push_back(p.grad().flatten().clone());
    for (const auto& p : d->parameters()) all.push_back(p.grad().flatten().clone());
    grads.push_back(torch::cat(all));
  }
  EXPECT_LT(MaxAbsDiff(outputs[0], outputs[1]), 1e-5);
  const double scale = grads[0].abs().max().item<double>();
  ASSERT_GT(scale, 0);
  EXPECT_LT(MaxAbsDiff(grads[0], grads[1]) / scale, 1e-4);
}

TEST(FastLayers, ForwardLayersWithoutGradientsMatchesSequential) {
  FastLayersScope fast(true);
  torch::manual_seed(6);
  nn::Sequential seq(nn::ReflectionPad2d(1), nn::Conv2d(nn::Conv2dOptions(3, 4, 3)),
                     nn::InstanceNorm2d(nn::InstanceNorm2dOptions(4)),
                     nn::LeakyReLU(nn::LeakyReLUOptions().negative_slope(0.2)),
                     nn::Conv2d(nn::Conv2dOptions(4, 4, 1)),
                     nn::InstanceNorm2d(nn::InstanceNorm2dOptions(4)));
  const torch::Tensor x = torch::randn({2, 3, 8, 8});
  torch::NoGradGuard no_grad;
  EXPECT_LT(MaxAbsDiff(seq->forward(x), ForwardLayers(seq, x)), 1e-5);
}

}  // namespace
}  // namespace bodyslam::cyclevo
