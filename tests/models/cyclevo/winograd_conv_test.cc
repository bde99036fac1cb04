#include "bodyslam/models/cyclevo/winograd_conv.h"

#include "bodyslam/core/error.h"
#include "bodyslam/models/cyclevo/fast_layers.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "support/test_support.h"

namespace bodyslam::cyclevo {
namespace {

namespace nn = torch::nn;

struct WinogradScope {
  explicit WinogradScope(bool enabled) : before(WinogradConvolutionsEnabled()) {
    SetWinogradConvolutions(enabled);
  }
  ~WinogradScope() { SetWinogradConvolutions(before); }
  bool before;
};

double MaxAbs(const torch::Tensor& t) { return t.abs().max().item<double>(); }
double RelDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return MaxAbs(a - b) / std::max(MaxAbs(b), 1e-30);
}

struct Grads {
  torch::Tensor y, gx, gw, gb;
};

// y and the gradients of sum(y * r) with respect to x, weight and bias.
template <typename ConvFn>
Grads RunConv(ConvFn conv, const torch::Tensor& x0, const torch::Tensor& w0,
              const torch::Tensor& b0, const torch::Tensor& r) {
  torch::Tensor x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true);
  torch::Tensor b = b0.defined() ? b0.clone().requires_grad_(true) : torch::Tensor();
  torch::Tensor y = conv(x, w, b);
  (y * r).sum().backward();
  return {y.detach(), x.grad(), w.grad(), b.defined() ? b.grad() : torch::Tensor()};
}

TEST(WinogradConv, MatchesConv2dForwardAndAllThreeGradients) {
  if (!WinogradAvailable()) GTEST_SKIP() << "oneDNN has no Winograd kernels on this CPU";
  WinogradScope on(true);
  torch::manual_seed(3);
  struct Case {
    int64_t n, c, k, h, w, pad;
    bool bias;
  };
  // The CycleVO shapes in small: residual blocks (pad 0 after reflection padding), decoder
  // upsampling convolutions (pad 1), odd sizes, no bias.
  for (const Case& t : {Case{2, 32, 32, 10, 10, 0, true}, Case{1, 48, 16, 13, 9, 1, true},
                        Case{3, 16, 32, 7, 11, 1, false}, Case{2, 64, 64, 18, 18, 0, true}}) {
    const torch::Tensor x = torch::randn({t.n, t.c, t.h, t.w});
    const torch::Tensor w = torch::randn({t.k, t.c, 3, 3}) * 0.1;
    const torch::Tensor b = t.bias ? torch::randn({t.k}) : torch::Tensor();
    const int64_t ho = t.h + 2 * t.pad - 2, wo = t.w + 2 * t.pad - 2;
    const torch::Tensor r = torch::randn({t.n, t.k, ho, wo});
    const int64_t pad = t.pad;
    const Grads want = RunConv(
        [&](auto& a, auto& ww, auto& bb) { return torch::conv2d(a, ww, bb, 1, pad); }, x, w, b, r);
    const Grads got =
        RunConv([&](auto& a, auto& ww, auto& bb) { return Conv3x3(a, ww, bb, pad); }, x, w, b, r);
    const std::string what = Str(t.c, "->", t.k, " ", t.h, "x", t.w, " pad ", t.pad);
    ASSERT_EQ(got.y.sizes(), want.y.sizes()) << what;
    EXPECT_LT(RelDiff(got.y, want.y), 1e-5) << what;
    EXPECT_LT(RelDiff(got.gx, want.gx), 1e-5) << what;
    EXPECT_LT(RelDiff(got.gw, want.gw), 1e-5) << what;
    if (t.bias) EXPECT_LT(RelDiff(got.gb, want.gb), 1e-5) << what;
    // Winograd really ran: its transforms round differently from the direct convolution.
    EXPECT_GT(MaxAbs(got.y - want.y), 0) << what;
  }
}

TEST(WinogradConv, OnlyTheWeightGradientWhenTheInputNeedsNone) {
  if (!WinogradAvailable()) GTEST_SKIP() << "oneDNN has no Winograd kernels on this CPU";
  WinogradScope on(true);
  torch::manual_seed(4);
  const torch::Tensor x = torch::randn({2, 16, 8, 8});
  torch::Tensor w = (torch::randn({16, 16, 3, 3}) * 0.1).requires_grad_(true);
  Conv3x3(x, w, torch::Tensor(), 1).square().sum().backward();
  torch::Tensor w2 = w.detach().clone().requires_grad_(true);
  torch::conv2d(x, w2, torch::Tensor(), 1, 1).square().sum().backward();
  EXPECT_LT(RelDiff(w.grad(), w2.grad()), 1e-5);
  EXPECT_FALSE(x.grad().defined());
}

TEST(WinogradConv, TheSameShapeAtAnotherThreadCountGetsItsOwnPrimitives) {
  if (!WinogradAvailable()) GTEST_SKIP() << "oneDNN has no Winograd kernels on this CPU";
  WinogradScope on(true);
  torch::manual_seed(7);
  const int before = torch::get_num_threads();
  const torch::Tensor x = torch::randn({4, 32, 20, 20}), w = torch::randn({32, 32, 3, 3}) * 0.1;
  const torch::Tensor want = torch::conv2d(x, w, {}, 1, 1);
  for (const int threads : {1, 2, 1}) {
    torch::set_num_threads(threads);
    EXPECT_LT(RelDiff(Conv3x3(x, w, torch::Tensor(), 1), want), 1e-5) << threads << " threads";
  }
  torch::set_num_threads(before);
}

TEST(WinogradConv, OtherShapesAndTheSwitchTakeConv2dExactly) {
  torch::manual_seed(5);
  // Padding 2 is not the networks' case: at::conv2d.
  const torch::Tensor x = torch::randn({2, 16, 9, 9}), w = torch::randn({16, 16, 3, 3});
  const torch::Tensor b = torch::randn({16});
  EXPECT_TRUE(torch::equal(Conv3x3(x, w, b, 2), torch::conv2d(x, w, b, 1, 2)));
  const torch::Tensor x16 = torch::randn({2, 16, 9, 9}), w16 = torch::randn({16, 16, 3, 3});
  {
    WinogradScope off(false);
    EXPECT_TRUE(
        torch::equal(Conv3x3(x16, w16, {}, 1), torch::conv2d(x16, w16, torch::Tensor(), 1, 1)));
  }
  // float64 is LibTorch's too.
  const torch::Tensor xd = x16.to(torch::kDouble), wd = w16.to(torch::kDouble);
  EXPECT_TRUE(torch::equal(Conv3x3(xd, wd, {}, 0),
                           torch::conv2d(xd, wd, torch::Tensor(), std::vector<int64_t>{1, 1},
                                         std::vector<int64_t>{0, 0})));
  EXPECT_THROW(Conv3x3(x16, torch::randn({16, 16, 5, 5}), {}, 1), c10::Error);
}

TEST(WinogradConv, ResidualBlockThroughForwardLayersMatchesItsModules) {
  if (!WinogradAvailable()) GTEST_SKIP() << "oneDNN has no Winograd kernels on this CPU";
  torch::manual_seed(6);
  ResidualBlock block(32, Norm::kInstance);
  const torch::Tensor x = torch::randn({2, 32, 12, 12});
  std::vector<torch::Tensor> outs, grads;
  for (const bool on : {false, true}) {
    WinogradScope scope(on);
    block->zero_grad();
    torch::Tensor xi = x.clone().requires_grad_(true);
    torch::Tensor y = block->forward(xi);
    y.square().mean().backward();
    outs.push_back(y.detach());
    std::vector<torch::Tensor> g{xi.grad().flatten()};
    for (const auto& p : block->parameters()) g.push_back(p.grad().flatten());
    grads.push_back(torch::cat(g));
  }
  EXPECT_LT(RelDiff(outs[1], outs[0]), 1e-4);
  EXPECT_LT(RelDiff(grads[1], grads[0]), 1e-3);
  EXPECT_GT(MaxAbs(outs[1] - outs[0]), 0);  // the Winograd path ran
}

}  // namespace
}  // namespace bodyslam::cyclevo
