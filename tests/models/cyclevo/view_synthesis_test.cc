// The view-synthesis objective (model.translate: depth, loss.photometric_weight): the warp with
// per-sample intrinsics, SSIM, the photometric error, and that the loss recovers a known motion.
#include <cmath>

#include "bodyslam/geometry/torch_quaternion.h"
#include "bodyslam/models/cyclevo/losses.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "support/test_support.h"

namespace bodyslam::cyclevo {
namespace {

double Value(const torch::Tensor& t) { return t.item<double>(); }

// A smooth random texture in [-1, 1] (low-pass noise), [1, 3, h, w], double.
torch::Tensor Texture(int h, int w, int64_t seed) {
  torch::manual_seed(seed);
  torch::Tensor x = torch::randn({1, 3, h / 4 + 2, w / 4 + 2}, torch::kDouble);
  x = torch::nn::functional::interpolate(x, torch::nn::functional::InterpolateFuncOptions()
                                                .size(std::vector<int64_t>{h, w})
                                                .mode(torch::kBicubic)
                                                .align_corners(false));
  return torch::tanh(x);
}

torch::Tensor Intrinsics(double fx, double fy, double cx, double cy) {
  return torch::tensor({fx, fy, cx, cy}, torch::kDouble).view({1, 4});
}

// pose7 = (t, q wxyz) of a rotation about y by `angle` and translation t.
torch::Tensor Pose7(double tx, double ty, double tz, double angle_y = 0) {
  return torch::tensor({tx, ty, tz, std::cos(angle_y / 2), 0.0, std::sin(angle_y / 2), 0.0},
                       torch::kDouble)
      .view({1, 7});
}

TEST(ViewSynthesis, SidewaysMotionOfAPlaneShiftsByFocalTimesBaselineOverDepth) {
  // A fronto-parallel plane at z = 2 and source_from_target t = (0.1, 0, 0) (X_source = X_target
  // + t): target pixel u samples the source at u + fx * 0.1 / 2 = u + 1.5 px (fx 30), whatever
  // the (off-centre) principal point.
  const int h = 20, w = 40;
  const torch::Tensor ramp =
      torch::arange(w, torch::kDouble).view({1, 1, 1, w}).expand({1, 3, h, w}).contiguous();
  const torch::Tensor depth = torch::full({1, 1, h, w}, 2.0, torch::kDouble);
  const WarpedView out =
      WarpWithIntrinsics(ramp, depth, Pose7(0.1, 0, 0), Intrinsics(30, 25, 13.0, 9.0));
  for (int u : {0, 5, 20, 37})
    EXPECT_NEAR(Value(out.image[0][1][7][u]), u + 1.5, 1e-9) << "u " << u;
  // Pixels whose sample falls beyond the last column are not valid.
  EXPECT_EQ(Value(out.valid[0][0][7][38]), 0.0);  // 39.5 > 39
  EXPECT_EQ(Value(out.valid[0][0][7][37]), 1.0);
  // No depth, no validity.
  torch::Tensor holed = depth.clone();
  holed[0][0][3][4] = 0.0;
  EXPECT_EQ(Value(WarpWithIntrinsics(ramp, holed, Pose7(0.1, 0, 0), Intrinsics(30, 25, 13, 9))
                      .valid[0][0][3][4]),
            0.0);
}

TEST(ViewSynthesis, SsimIsOneForEqualImagesAndLowerForDifferentOnes) {
  const torch::Tensor a = (Texture(16, 16, 2) + 1) / 2;
  EXPECT_NEAR(Value(Ssim(a, a).min()), 1.0, 1e-9);
  const torch::Tensor b = (Texture(16, 16, 3) + 1) / 2;
  EXPECT_LT(Value(Ssim(a, b).mean()), 0.5);
  // The photometric error: 0 for equal images, the L1 alone with ssim_weight 0.
  EXPECT_NEAR(Value(PhotometricError(a, a, 0.85).abs().max()), 0.0, 1e-12);
  EXPECT_NEAR(Value(PhotometricError(a, b, 0.0).mean()), Value((a - b).abs().mean()), 1e-12);
}

// A pair rendered from one continuous scene: a slanted textured plane Z = 2 + 0.3 X + 0.2 Y in
// the source camera's frame, its texture a sum of sines of the plane point (X, Y), seen by the
// source camera and by a target camera with source_from_target `truth` (X_source = R X_target +
// t). Both images sample the same continuous function, so the only differences between the
// target and the warped source are interpolation and the edges of the view.
struct Pair {
  torch::Tensor source, target, depth, intrinsics;
};
torch::Tensor Shade(const torch::Tensor& x, const torch::Tensor& y, double gain) {
  // Periods of 25-40 px at full size, so the 4x smaller scale is not aliased.
  const torch::Tensor r = 0.5 + 0.25 * torch::sin(4 * x + 1) + 0.2 * torch::cos(3 * y - x);
  const torch::Tensor g = 0.5 + 0.3 * torch::sin(3 * y + 2.5 * x);
  const torch::Tensor b = 0.5 + 0.25 * torch::cos(4.5 * x - 1.5 * y + 0.5);
  return (torch::stack({r, g, b}).unsqueeze(0) * gain) * 2 - 1;  // [1, 3, H, W] in [-1, 1]
}
Pair MakePair(const torch::Tensor& truth, double gain = 1.0) {
  const int h = 48, w = 64;
  const double fx = 40, fy = 40, cx = 31.5, cy = 23.5;
  Pair p;
  p.intrinsics = Intrinsics(fx, fy, cx, cy);
  const torch::Tensor v = torch::arange(h, torch::kDouble).view({h, 1}).expand({h, w});
  const torch::Tensor u = torch::arange(w, torch::kDouble).view({1, w}).expand({h, w});
  const torch::Tensor rx = (u - cx) / fx, ry = (v - cy) / fy;
  // Source: Z = 2 + 0.3 Z rx + 0.2 Z ry.
  const torch::Tensor zs = 2 / (1 - 0.3 * rx - 0.2 * ry);
  p.source = Shade(zs * rx, zs * ry, 1.0);
  // Target: the point z * r_t in the target frame is R z r_t + t in the source frame.
  const torch::Tensor t = truth[0].slice(0, 0, 3);
  const torch::Tensor R = geometry::QuaternionWxyzToRotation(truth.slice(1, 3, 7))[0];
  const torch::Tensor rays = torch::stack({rx, ry, torch::ones_like(rx)}).view({3, -1});
  const torch::Tensor rr = torch::mm(R, rays);  // [3, N]
  const double tx = t[0].item<double>(), ty = t[1].item<double>(), tz = t[2].item<double>();
  const torch::Tensor z = (2 + 0.3 * tx + 0.2 * ty - tz) / (rr[2] - 0.3 * rr[0] - 0.2 * rr[1]);
  const torch::Tensor xs = z * rr[0] + tx, ys = z * rr[1] + ty;
  p.target = Shade(xs.view({h, w}), ys.view({h, w}), gain);
  p.depth = z.view({1, 1, h, w}).contiguous();
  return p;
}

TEST(ViewSynthesis, LossIsLowestAtTheTrueMotion) {
  const torch::Tensor truth = Pose7(0.04, -0.03, 0.05, 0.02);
  const Pair p = MakePair(truth);
  LossOptions o;
  auto loss = [&](const torch::Tensor& pose) {
    return Value(ViewSynthesisLoss(p.source, p.target, p.depth, pose, p.intrinsics, o).loss);
  };
  const double at_truth = loss(truth), still = loss(Pose7(0, 0, 0, 0));
  // At the truth: interpolation, the smaller scales' resampling, and the pixels that leave the
  // view (charged the error of no motion).
  EXPECT_LT(at_truth, 0.25 * still);
  for (const torch::Tensor& wrong : {Pose7(0.0, -0.03, 0.05, 0.02), Pose7(0.04, -0.03, 0.05, 0.0),
                                     Pose7(0.04, 0.0, 0.05, 0.02)}) {
    EXPECT_GT(loss(wrong), at_truth + 1e-3);
  }
}

// A pose that warps every pixel out of the source's view explains nothing: it must score what no
// motion scores, not better (averaged over the explained pixels alone it scored 0).
TEST(ViewSynthesis, APoseThatSendsEveryPixelOutOfViewIsNoBetterThanNoMotion) {
  const torch::Tensor truth = Pose7(0.04, -0.03, 0.05, 0.02);
  const Pair p = MakePair(truth);
  for (bool automask : {true, false}) {
    LossOptions o;
    o.automask = automask;
    auto loss = [&](const torch::Tensor& pose) {
      return Value(ViewSynthesisLoss(p.source, p.target, p.depth, pose, p.intrinsics, o).loss);
    };
    const double still = loss(Pose7(0, 0, 0, 0));
    const double away = loss(Pose7(40.0, 0.0, 0.0, 0.0));  // 20x the depth to the side
    EXPECT_GT(still, 0.02) << "automask " << automask;
    EXPECT_GE(away, 0.999 * still) << "automask " << automask;
    EXPECT_LT(loss(truth), 0.2 * still) << "automask " << automask;
  }
}

TEST(ViewSynthesis, GainCompensationDividesOutABrightnessChange) {
  const torch::Tensor truth = Pose7(0.04, -0.03, 0.05, 0.02);
  const Pair p = MakePair(truth, /*gain=*/0.7);
  LossOptions with;
  LossOptions without;
  without.gain_compensation = false;
  const double a =
      Value(ViewSynthesisLoss(p.source, p.target, p.depth, truth, p.intrinsics, with).loss);
  const double b =
      Value(ViewSynthesisLoss(p.source, p.target, p.depth, truth, p.intrinsics, without).loss);
  // a: at the truth, with the pixels that leave the view charged the error of no motion.
  EXPECT_LT(a, 8e-3);
  EXPECT_GT(b, 5 * a + 5e-3) << a;
}

TEST(ViewSynthesis, GradientDescentOnThePoseRecoversTheMotion) {
  // Rotation of 2.9 degrees about y (about 2 px at fx 40) and a translation; start at rest.
  const torch::Tensor truth = Pose7(0.03, -0.02, 0.04, 0.05);
  const Pair p = MakePair(truth);
  LossOptions o;
  torch::Tensor pose = Pose7(0, 0, 0, 0).clone().requires_grad_(true);
  torch::optim::Adam opt({pose}, torch::optim::AdamOptions(2e-3));
  for (int i = 0; i < 300; ++i) {
    opt.zero_grad();
    ViewSynthesisLoss(p.source, p.target, p.depth, pose, p.intrinsics, o).loss.backward();
    opt.step();
  }
  const torch::Tensor q = pose.detach().slice(1, 3, 7) / pose.detach().slice(1, 3, 7).norm();
  const double angle = 2 * std::asin(std::min(1.0, Value(q[0][2].abs())));
  EXPECT_NEAR(angle, 0.05, 0.01);
  EXPECT_NEAR(Value(pose[0][0]), 0.03, 0.01);
  EXPECT_NEAR(Value(pose[0][1]), -0.02, 0.01);
}

}  // namespace
}  // namespace bodyslam::cyclevo
