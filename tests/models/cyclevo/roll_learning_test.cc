// Does the pose network learn roll, the rotation about the view axis, from view synthesis alone?
// Pairs of a textured plane seen before and after a pure rotation (pitch, yaw and roll each up to
// +-3 deg), the network (E + P) trained on ViewSynthesisLoss only, scored per axis on pairs it
// never saw. With model.pose_pool `mean` (the paper's average pool) the same run learns pitch and
// yaw but no roll (docs/cyclevo_training.md, "Where roll is lost").
#include <cmath>
#include <vector>

#include "bodyslam/models/cyclevo/losses.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "support/test_support.h"

namespace bodyslam::cyclevo {
namespace {
namespace F = torch::nn::functional;

constexpr int64_t kCanvas = 96;  // the texture is warped on a larger canvas, then both cropped
constexpr int64_t kCrop = 64;
constexpr double kFocal = 45;  // the 64 px crop's focal length: a 71 deg field of view
constexpr double kDepth = 5;   // the plane's z, in the model's unit
constexpr double kMaxDeg = 3;

struct Pairs {
  torch::Tensor prev, cur;  // [B, 3, kCrop, kCrop] in [-1, 1]
  torch::Tensor rotvec;     // [B, 3] prev_from_cur's rotation vector (rad): x pitch, y yaw, z roll
};

// Random texture (fine noise plus a coarse pattern) at `prev`, and `cur` the view of the same
// plane from the camera rotated by a random prev_from_cur rotation.
Pairs MakePairs(int64_t batch) {
  torch::Tensor tex = torch::randn({batch, 3, kCanvas, kCanvas});
  tex = F::avg_pool2d(tex, F::AvgPool2dFuncOptions(5).stride(1).padding(2)) * 3 +
        F::interpolate(torch::randn({batch, 3, kCanvas / 8, kCanvas / 8}),
                       F::InterpolateFuncOptions()
                           .size(std::vector<int64_t>{kCanvas, kCanvas})
                           .mode(torch::kBilinear)
                           .align_corners(false));
  tex = tex.clamp(-3, 3) / 3;
  const torch::Tensor rotvec = (torch::rand({batch, 3}) * 2 - 1) * (kMaxDeg * M_PI / 180);
  const torch::Tensor angle = rotvec.norm(2, 1, true).clamp_min(1e-12);
  const torch::Tensor q =
      torch::cat({torch::cos(angle / 2), rotvec / angle * torch::sin(angle / 2)}, 1);
  const torch::Tensor pose7 = torch::cat({torch::zeros({batch, 3}), q}, 1);
  const double c = (kCanvas - 1) / 2.0;
  const torch::Tensor k = torch::tensor({kFocal, kFocal, c, c}).view({1, 4}).repeat({batch, 1});
  const torch::Tensor cur =
      WarpWithIntrinsics(tex, torch::full({batch, 1, kCanvas, kCanvas}, kDepth), pose7, k).image;
  const int64_t m = (kCanvas - kCrop) / 2;
  auto crop = [&](const torch::Tensor& x) {
    return x.slice(2, m, m + kCrop).slice(3, m, m + kCrop);
  };
  return {crop(tex).contiguous(), crop(cur).contiguous(), rotvec};
}

torch::Tensor RotationVector(const torch::Tensor& q) {  // q [B, 4] wxyz, w >= 0
  const torch::Tensor v = q.slice(1, 1, 4);
  const torch::Tensor s = v.norm(2, 1, true).clamp_min(1e-12);
  return v / s * 2 * torch::atan2(s, q.slice(1, 0, 1));
}

struct AxisScore {
  double correlation, gain;  // gain: the least-squares slope of the estimate on the truth
};

// Trains E + P with `pool` for `steps` steps of 8 pairs and scores each axis on 128 new pairs.
std::vector<AxisScore> TrainOnRotations(const std::string& pool, int steps) {
  torch::manual_seed(0);
  NetworkOptions net;
  net.crop = kCrop;
  net.encoder_widths = {16, 32, 64};
  net.pose_conv_width = 128;
  net.pose_hidden = 128;
  net.pose_pool = ValueOf(pool, kPosePoolNames, "pose_pool");
  Encoder encoder(net);
  PoseTail tail(net);
  InitWeights(*encoder, net);
  InitWeights(*tail, net);
  tail->ResetOutputBias();
  std::vector<torch::Tensor> params = encoder->parameters();
  for (const auto& p : tail->parameters()) params.push_back(p);
  torch::optim::Adam adam(params, torch::optim::AdamOptions(2e-4).betas({0.9, 0.999}));
  LossOptions loss;  // configs/cyclevo_vs.yaml's: SSIM + L1, 3 scales, auto-mask, gain
  const double c = (kCrop - 1) / 2.0;
  const torch::Tensor k = torch::tensor({kFocal, kFocal, c, c}).view({1, 4}).repeat({8, 1});
  const torch::Tensor depth = torch::full({8, 1, kCrop, kCrop}, kDepth);
  const Pairs test = MakePairs(128);
  for (int step = 0; step < steps; ++step) {
    const Pairs batch = MakePairs(8);
    const RelativePose pose =
        tail->forward(encoder->forward(torch::cat({batch.prev, batch.cur}, 1)));
    const torch::Tensor total =
        ViewSynthesisLoss(batch.prev, batch.cur, depth, pose.Vector7(), k, loss).loss;
    adam.zero_grad();
    total.backward();
    adam.step();
  }
  torch::NoGradGuard no_grad;
  const torch::Tensor estimate =
      RotationVector(tail->forward(encoder->forward(torch::cat({test.prev, test.cur}, 1))).q);
  std::vector<AxisScore> scores;
  for (int axis = 0; axis < 3; ++axis) {
    const torch::Tensor e = estimate.select(1, axis).to(torch::kDouble);
    const torch::Tensor g = test.rotvec.select(1, axis).to(torch::kDouble);
    const torch::Tensor ec = e - e.mean(), gc = g - g.mean();
    const double corr = ((ec * gc).sum() / (ec.norm() * gc.norm()).clamp_min(1e-12)).item<double>();
    scores.push_back({corr, ((e * g).sum() / (g * g).sum()).item<double>()});
    std::printf("pool %s axis %d: correlation %.3f gain %.3f\n", pool.c_str(), axis, corr,
                scores.back().gain);
  }
  return scores;
}

// Fails if roll stops being learned. Measured (2026-12-24, this test): with `moments` after 500
// steps, roll correlation 0.88 and gain 0.73, pitch and yaw 0.96-0.97; the same run with `mean`
// (DISABLED_ below), roll correlation 0.24 and gain 0.007, pitch and yaw 0.97. The Python mirror
// (scripts/experiments/toy_vs.py at crop 64): 0.90 / 0.82 against 0.03 / -0.03. About 25 s on one
// core.
TEST(RollLearning, MomentsPoolLearnsRollFromViewSynthesis) {
  const std::vector<AxisScore> s = TrainOnRotations("moments", 500);
  for (int axis = 0; axis < 3; ++axis) {
    SCOPED_TRACE(axis);
    EXPECT_GT(s[axis].correlation, 0.7);
    EXPECT_GT(s[axis].gain, 0.5);
  }
}

// The paper's average pool on the same pairs (run with --gtest_also_run_disabled_tests): pitch
// and yaw are learned, roll is not.
TEST(RollLearning, DISABLED_MeanPoolLearnsNoRoll) {
  const std::vector<AxisScore> s = TrainOnRotations("mean", 500);
  EXPECT_GT(s[0].correlation, 0.7);
  EXPECT_GT(s[1].correlation, 0.7);
  EXPECT_LT(s[2].correlation, 0.5);
  EXPECT_LT(s[2].gain, 0.2);
}

}  // namespace
}  // namespace bodyslam::cyclevo
