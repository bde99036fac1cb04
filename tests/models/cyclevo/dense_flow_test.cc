// DenseFlow (model.flow_input) against motions known exactly: a smooth analytic texture moved by a
// sub-pixel shift or rolled about the image centre, with and without a change of gain.
#include "bodyslam/models/cyclevo/dense_flow.h"

#include <cmath>

#include "bodyslam/models/cyclevo/networks.h"
#include "support/test_support.h"

namespace bodyslam::cyclevo {
namespace {

constexpr int64_t kSide = 96;
constexpr int64_t kBorder = 10;  // pixels near the edge see texture from outside the frame

// A smooth texture (a sum of sinusoids, periods 9-40 px) sampled at (x, y) [H, W], per channel,
// in [-1, 1]: a frame seen after a motion is the same function at moved coordinates, exactly.
torch::Tensor Texture(const torch::Tensor& x, const torch::Tensor& y) {
  const double f[][3] = {{0.16, 0.05, 0.3},  {-0.07, 0.21, 1.1}, {0.11, 0.13, 2.0},
                         {0.02, -0.09, 0.7}, {0.31, 0.04, 1.7},  {-0.04, 0.35, 2.6}};
  std::vector<torch::Tensor> channels;
  for (int c = 0; c < 3; ++c) {
    torch::Tensor v = torch::zeros_like(x);
    for (int k = 0; k < 6; ++k) v = v + torch::sin(x * f[k][0] + y * f[k][1] + f[k][2] + c) / 6.0;
    channels.push_back(v * 0.8);
  }
  return torch::stack(channels, 0).unsqueeze(0);  // [1, 3, H, W]
}

struct Grid {
  torch::Tensor x, y;  // [H, W] pixel coordinates relative to the image centre
};
Grid Centred() {
  const torch::Tensor r = torch::arange(kSide, torch::kFloat32) - (kSide - 1) / 2.0;
  auto yx = torch::meshgrid({r, r}, "ij");
  return {yx[1], yx[0]};
}

// The interior of a flow [1, 2, H, W].
torch::Tensor Interior(const torch::Tensor& flow) {
  return flow.slice(2, kBorder, kSide - kBorder).slice(3, kBorder, kSide - kBorder);
}

TEST(DenseFlow, MeasuresASubPixelShift) {
  const Grid g = Centred();
  const double dx = 0.37, dy = -0.21;  // the second frame shows the texture moved by (dx, dy)
  const torch::Tensor first = Texture(g.x, g.y);
  const torch::Tensor second = Texture(g.x - dx, g.y - dy);
  const torch::Tensor flow = Interior(DenseFlow(first, second));
  EXPECT_NEAR(flow[0][0].median().item<double>(), dx, 0.02);
  EXPECT_NEAR(flow[0][1].median().item<double>(), dy, 0.02);
  EXPECT_LT((flow[0][0] - dx).abs().max().item<double>(), 0.1);
  EXPECT_LT((flow[0][1] - dy).abs().max().item<double>(), 0.1);
}

TEST(DenseFlow, MeasuresAShiftOfSeveralPixelsThroughThePyramid) {
  const Grid g = Centred();
  const double dx = -3.6, dy = 2.4;  // more than the finest level's +-1 px per step x 5 steps
  const torch::Tensor flow = Interior(DenseFlow(Texture(g.x, g.y), Texture(g.x - dx, g.y - dy)));
  EXPECT_NEAR(flow[0][0].median().item<double>(), dx, 0.05);
  EXPECT_NEAR(flow[0][1].median().item<double>(), dy, 0.05);
}

// model.flow_levels: a level more follows a motion that the default pyramid loses. A shift of
// (10, -5) px on this texture (periods down to 9 px): median error 0.20 px with 3 levels, 0.03 with
// 4; at 12 px both lose it. With both depths, each pixel keeps the one with the lower residual:
// as good as 4 levels on the large shift, and as good as 3 on a sub-pixel one.
TEST(DenseFlow, AFourthLevelFollowsALargerShiftAndTheResidualPicksPerPixel) {
  const Grid g = Centred();
  auto median_error = [&](double dx, double dy, const std::vector<int>& levels) {
    const torch::Tensor flow =
        Interior(DenseFlow(Texture(g.x, g.y), Texture(g.x - dx, g.y - dy), levels));
    return std::max((flow[0][0] - dx).abs().median().item<double>(),
                    (flow[0][1] - dy).abs().median().item<double>());
  };
  EXPECT_LT(median_error(10.0, -5.0, {4}), 0.06);
  EXPECT_GT(median_error(10.0, -5.0, {3}), 0.1);
  EXPECT_LT(median_error(10.0, -5.0, {3, 4}), 0.06);
  EXPECT_LE(median_error(0.4, 0.25, {3, 4}), median_error(0.4, 0.25, {3}) + 1e-3);
  const torch::Tensor f = Texture(g.x, g.y);
  EXPECT_THROW(DenseFlow(f, f, {}), c10::Error);
  EXPECT_THROW(DenseFlow(f, f, {0}), c10::Error);
  EXPECT_THROW(DenseFlow(f, f, {3, kMaxFlowLevels + 1}), c10::Error);
}

TEST(DenseFlow, AGainChangeIsNotMotion) {
  const Grid g = Centred();
  const torch::Tensor first = Texture(g.x, g.y);
  const torch::Tensor brighter = (Texture(g.x - 0.3, g.y) + 1) * 1.3 - 1;  // 30 % more light
  const torch::Tensor flow = Interior(DenseFlow(first, brighter));
  EXPECT_NEAR(flow[0][0].median().item<double>(), 0.3, 0.03);
  EXPECT_NEAR(flow[0][1].median().item<double>(), 0.0, 0.03);
}

// A roll of the camera turns the image about its centre: the flow is R p - p. Its curl is what the
// pose network must read to tell a roll from its opposite.
TEST(DenseFlow, MeasuresARollAboutTheCentre) {
  const Grid g = Centred();
  const double theta = 1.0 * M_PI / 180;  // moves the crop's corners by 0.95 px
  const double c = std::cos(theta), s = std::sin(theta);
  // The second frame at p shows the texture at R^-1 p: the texture turned by +theta.
  const torch::Tensor second = Texture(c * g.x + s * g.y, -s * g.x + c * g.y);
  const torch::Tensor flow = Interior(DenseFlow(Texture(g.x, g.y), second));
  const torch::Tensor x = Interior(g.x.view({1, 1, kSide, kSide}))[0][0];
  const torch::Tensor y = Interior(g.y.view({1, 1, kSide, kSide}))[0][0];
  const torch::Tensor ex = (c * x - s * y) - x, ey = (s * x + c * y) - y;
  const double rms =
      ((flow[0][0] - ex).square() + (flow[0][1] - ey).square()).mean().sqrt().item<double>();
  EXPECT_LT(rms, 0.08);
  // The least-squares rotation of the measured flow: sum(x v_y - y v_x) / sum(x^2 + y^2).
  const double fitted =
      ((x * flow[0][1] - y * flow[0][0]).sum() / (x * x + y * y).sum()).item<double>();
  EXPECT_NEAR(fitted, theta, 0.03 * theta);
}

TEST(DenseFlow, IdenticalFramesHaveNoFlowAndBadShapesAreRefused) {
  const Grid g = Centred();
  const torch::Tensor f = Texture(g.x, g.y);
  EXPECT_LT(DenseFlow(f, f).abs().max().item<double>(), 1e-4);  // grid_sample rounding
  EXPECT_THROW(DenseFlow(f, f.slice(2, 0, 64)), c10::Error);
}

// The CPU kernel (dense_flow_kernel.h) and the tensor form (DenseFlowOps, any device) are one
// algorithm: the same flow to float rounding, on a batch of two pairs with different motions, one
// of them at an odd size that is not square (odd pyramid levels drop a row or a column).
TEST(DenseFlow, TheKernelAndTheTensorFormAgree) {
  const Grid g = Centred();
  const double theta = 2.0 * M_PI / 180, c = std::cos(theta), s = std::sin(theta);
  const torch::Tensor first =
      torch::cat({Texture(g.x, g.y), Texture(g.x * 1.1 + 3, g.y * 0.9 - 2)}, 0);
  const torch::Tensor second =
      torch::cat({(Texture(c * g.x + s * g.y - 1.7, -s * g.x + c * g.y + 0.6) + 1) * 0.8 - 1,
                  Texture((g.x - 0.4) * 1.1 * 1.02 + 3, (g.y + 2.3) * 0.9 * 1.02 - 2)},
                 0);
  const torch::Tensor kernel = DenseFlow(first, second), ops = DenseFlowOps(first, second);
  ASSERT_EQ(kernel.sizes(), ops.sizes());
  // The tensor form's own rounding is about 1e-5 px (grid_sample's coordinates go through [-1, 1]
  // and back); a difference in the algorithm (a window, an edge, a level) is 0.01 px and more.
  const torch::Tensor difference = (kernel - ops).abs();
  EXPECT_LT(difference.median().item<double>(), 1e-4);
  EXPECT_LT(difference.max().item<double>(), 5e-3);
  EXPECT_GT(ops.abs().mean().item<double>(), 0.5);  // a motion of pixels, not a trivial flow

  const torch::Tensor odd_first = first.slice(2, 0, 71).slice(3, 0, 53);
  const torch::Tensor odd_second = second.slice(2, 0, 71).slice(3, 0, 53);
  EXPECT_LT((DenseFlow(odd_first, odd_second) - DenseFlowOps(odd_first, odd_second))
                .abs()
                .max()
                .item<double>(),
            5e-3);
  // With two pyramid depths (model.flow_levels), each pixel's pick between two flows: where their
  // residuals tie to rounding, the two forms may pick differently (by the 0.01-0.03 px the two
  // flows differ there), so the bound is on how many pixels differ, not on the largest.
  const torch::Tensor both =
      (DenseFlow(first, second, {3, 4}) - DenseFlowOps(first, second, {3, 4})).abs();
  EXPECT_LT(both.median().item<double>(), 1e-4);
  EXPECT_LT((both > 5e-3).to(torch::kDouble).mean().item<double>(), 0.01);
  EXPECT_LT(both.max().item<double>(), 0.1);
  // Other types take the tensor form.
  EXPECT_EQ(DenseFlow(first.to(torch::kDouble), second.to(torch::kDouble)).scalar_type(),
            torch::kDouble);
}

TEST(DenseFlow, TheEncoderSeesTheFlowAsTwoMoreChannels) {
  const Grid g = Centred();
  const torch::Tensor first = Texture(g.x, g.y), second = Texture(g.x - 0.5, g.y);
  const torch::Tensor pair = torch::cat({first, second}, 1);
  EncoderInputs with_flow;
  with_flow.flow = true;
  const torch::Tensor input = EncoderInput(pair, with_flow);
  ASSERT_EQ(input.size(1), 8);
  EXPECT_TRUE(torch::equal(input.slice(1, 0, 6), pair));
  const torch::Tensor flow = DenseFlow(first, second) * kFlowInputScale;
  EXPECT_TRUE(torch::allclose(input.slice(1, 6), flow));
  NetworkOptions o;
  o.crop = kSide;
  o.encoder_widths = {8, 16};
  o.flow_input = true;
  Encoder encoder(o);
  EXPECT_EQ(encoder->forward(pair).size(1), 16);
  // model.image_input: false: the flow alone, and a first layer of 2 input channels.
  EncoderInputs flow_only = with_flow;
  flow_only.image = false;
  EXPECT_TRUE(torch::allclose(EncoderInput(pair, flow_only), flow));
  o.image_input = false;
  Encoder blind(o);
  EXPECT_EQ(blind->forward(pair).size(1), 16);
  EXPECT_EQ(blind->inputs().Channels(), 2);
  // Translate mode's [f, f] gives the encoder no flow (up to grid_sample's rounding).
  EXPECT_LT(
      EncoderInput(torch::cat({first, first}, 1), with_flow).slice(1, 6).abs().max().item<double>(),
      1e-4);
}

}  // namespace
}  // namespace bodyslam::cyclevo
