#include "bodyslam/models/cyclevo/losses.h"

#include <cmath>
#include <map>

#include "support/test_support.h"
#include "tiny_config.h"

namespace bodyslam::cyclevo {
namespace {

using testing::PatternFrames;
using testing::TinyNetworkOptions;

torch::Tensor Rz(double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return torch::tensor({{c, -s, 0.0}, {s, c, 0.0}, {0.0, 0.0, 1.0}}, torch::kDouble);
}
torch::Tensor Rx(double angle) {
  const double c = std::cos(angle), s = std::sin(angle);
  return torch::tensor({{1.0, 0.0, 0.0}, {0.0, c, -s}, {0.0, s, c}}, torch::kDouble);
}

double Value(const torch::Tensor& t) { return t.item<double>(); }

// ---------------------------------------------------------------------------------------------
// Individual losses against hand-computed values

TEST(CycleVOLosses, LsganHandComputed) {
  const torch::Tensor p = torch::tensor({{0.5, 2.0}, {1.0, -1.0}}, torch::kDouble);
  // real: ((-0.5)^2 + 1^2 + 0^2 + (-2)^2) / 4 = 5.25 / 4
  EXPECT_DOUBLE_EQ(Value(LsganLoss(p, true)), 5.25 / 4);
  // fake: (0.25 + 4 + 1 + 1) / 4 = 6.25 / 4
  EXPECT_DOUBLE_EQ(Value(LsganLoss(p, false)), 6.25 / 4);
  const torch::Tensor real = torch::tensor({0.0, 1.0}, torch::kDouble);  // (1 + 0) / 2 = 0.5
  const torch::Tensor fake = torch::tensor({3.0}, torch::kDouble);       // 9
  EXPECT_DOUBLE_EQ(Value(DiscriminatorLoss(real, fake)), 0.5 * (0.5 + 9.0));
}

TEST(CycleVOLosses, ImageL1HandComputed) {
  const torch::Tensor a = torch::tensor({{1.0, -1.0}, {0.5, 0.0}}, torch::kDouble);
  const torch::Tensor b = torch::tensor({{0.0, 1.0}, {0.5, -0.25}}, torch::kDouble);
  EXPECT_DOUBLE_EQ(Value(ImageL1(a, b)), (1.0 + 2.0 + 0.0 + 0.25) / 4);
}

TEST(CycleVOLosses, ChordalOfKnownRotations) {
  // ||I - R(theta)||_F = 2 sqrt(2) |sin(theta / 2)|: 2 at 90 degrees, 2 sqrt(2) at 180.
  const torch::Tensor R =
      torch::stack({torch::eye(3, torch::kDouble), torch::eye(3, torch::kDouble)});
  const torch::Tensor R_hat = torch::stack({Rz(M_PI / 2), Rx(M_PI)});
  EXPECT_NEAR(Value(ChordalLoss(R, R_hat, false)), (2.0 + 2.0 * std::sqrt(2.0)) / 2, 1e-9);
  EXPECT_NEAR(Value(ChordalLoss(R, R_hat, true)), (4.0 + 8.0) / 2, 1e-9);
  // Symmetric, and a small angle: 2 sqrt(2) sin(0.05).
  const torch::Tensor a = Rz(0.1).unsqueeze(0), b = Rz(0.0).unsqueeze(0);
  EXPECT_NEAR(Value(ChordalLoss(a, b, false)), 2.0 * std::sqrt(2.0) * std::sin(0.05), 1e-9);
  EXPECT_NEAR(Value(ChordalLoss(b, a, false)), Value(ChordalLoss(a, b, false)), 1e-15);
}

TEST(CycleVOLosses, ChordalIsZeroWithFiniteGradientForEqualRotations) {
  const torch::Tensor R = torch::stack({Rz(0.3), Rx(-1.2)}).requires_grad_(true);
  const torch::Tensor R_hat = torch::stack({Rz(0.3), Rx(-1.2)}).requires_grad_(true);
  const torch::Tensor loss = ChordalLoss(R, R_hat, false);
  EXPECT_LT(Value(loss), 1e-5);  // sqrt(1e-12) = 1e-6
  loss.backward();
  EXPECT_TRUE(torch::isfinite(R.grad()).all().item<bool>());
  EXPECT_TRUE(torch::isfinite(R_hat.grad()).all().item<bool>());
  EXPECT_EQ(Value(R.grad().abs().max()), 0.0);
}

TEST(CycleVOLosses, TranslationL1SumsComponentsAndAveragesTheBatch) {
  const torch::Tensor t = torch::tensor({{1.0, 2.0, 3.0}, {0.5, -0.5, 0.0}}, torch::kDouble);
  const torch::Tensor t_hat = torch::tensor({{0.0, 0.0, 0.0}, {0.0, 0.0, 0.5}}, torch::kDouble);
  EXPECT_DOUBLE_EQ(Value(TranslationL1(t, t_hat)), (6.0 + 1.5) / 2);
}

TEST(CycleVOLosses, AuthorsVariantsHandComputed) {
  // Quaternions are normalised first: (1,0,0,0) vs (0,3,0,0) -> |(1,-1,0,0)| = sqrt(2).
  const torch::Tensor q =
      torch::tensor({{1.0, 0.0, 0.0, 0.0}, {0.0, 0.0, 2.0, 0.0}}, torch::kDouble);
  const torch::Tensor q_hat =
      torch::tensor({{0.0, 3.0, 0.0, 0.0}, {0.0, 0.0, 0.5, 0.0}}, torch::kDouble);
  EXPECT_NEAR(Value(QuaternionDistance(q, q_hat)), (std::sqrt(2.0) + 0.0) / 2, 1e-6);
  // (1,0,0) vs (0,2,0): MSE (1 + 4) / 3, cosine 0 -> 5/3 + 1. (1,1,0) vs (2,2,0): 2/3 + 0.
  const torch::Tensor t = torch::tensor({{1.0, 0.0, 0.0}, {1.0, 1.0, 0.0}}, torch::kDouble);
  const torch::Tensor t_hat = torch::tensor({{0.0, 2.0, 0.0}, {2.0, 2.0, 0.0}}, torch::kDouble);
  EXPECT_NEAR(Value(TranslationMseCosine(t, t_hat)), ((5.0 / 3 + 1.0) + 2.0 / 3) / 2, 1e-9);
}

TEST(CycleVOLosses, PoseCycleFollowsTheOptions) {
  const RelativePose real = PoseFromMatrix(
      torch::cat(
          {torch::cat({Rz(M_PI / 2), torch::tensor({{1.0}, {2.0}, {3.0}}, torch::kDouble)}, 1),
           torch::tensor({{0.0, 0.0, 0.0, 1.0}}, torch::kDouble)},
          0)
          .unsqueeze(0));
  const RelativePose rec = IdentityPose(1, torch::TensorOptions().dtype(torch::kDouble));
  LossOptions options;  // chordal + l1
  PoseCycleTerms terms = PoseCycleLoss(real, rec, options);
  EXPECT_NEAR(Value(terms.rotation), 2.0, 1e-9);
  EXPECT_NEAR(Value(terms.translation), 6.0, 1e-9);
  options.rotation_loss = RotationLoss::kChordalSquared;
  EXPECT_NEAR(Value(PoseCycleLoss(real, rec, options).rotation), 4.0, 1e-9);
  options.rotation_loss = RotationLoss::kQuaternion;  // (cos 45, 0, 0, sin 45) vs (1, 0, 0, 0)
  EXPECT_NEAR(Value(PoseCycleLoss(real, rec, options).rotation),
              std::sqrt(std::pow(1 - std::sqrt(0.5), 2) + 0.5), 1e-6);
  options.translation_loss =
      TranslationLoss::kMseCosine;  // (1,2,3) vs 0: MSE 14/3, cosine 0 (eps) -> + 1
  EXPECT_NEAR(Value(PoseCycleLoss(real, rec, options).translation), 14.0 / 3 + 1.0, 1e-6);
}

TEST(CycleVOLosses, DetachTargetsStopsTheGradientIntoTheRealPose) {
  torch::manual_seed(11);
  const torch::Tensor raw_real = torch::randn({3, 7}, torch::kDouble).requires_grad_(true);
  const torch::Tensor raw_rec = torch::randn({3, 7}, torch::kDouble).requires_grad_(true);
  LossOptions options;
  for (const bool detach : {false, true}) {
    options.detach_targets = detach;
    const PoseCycleTerms terms =
        PoseCycleLoss(PoseFromVector7(raw_real), PoseFromVector7(raw_rec), options);
    (terms.rotation + terms.translation).backward();
    EXPECT_EQ(raw_real.grad().defined() && raw_real.grad().abs().sum().item<double>() > 0, !detach);
    EXPECT_GT(raw_rec.grad().abs().sum().item<double>(), 0.0);
    raw_real.mutable_grad() = torch::Tensor();
    raw_rec.mutable_grad() = torch::Tensor();
  }
}

// ---------------------------------------------------------------------------------------------
// The generator step

struct TinyModels {
  explicit TinyModels(const NetworkOptions& options)
      : g_ab(options), g_ba(options), d_a(options), d_b(options) {}
  Generator g_ab, g_ba;
  Discriminator d_a, d_b;
};

TEST(CycleVOStep, TotalIsTheWeightedSumOfIndependentlyComputedTerms) {
  torch::manual_seed(21);
  TinyModels m(TinyNetworkOptions());
  const torch::Tensor f1 = PatternFrames(2, 32, 0.0), f2 = PatternFrames(2, 32, 1.5);
  LossOptions options;
  options.lambda1 = 3.0;
  options.lambda2 = 0.7;
  options.adversarial_weight = 1.3;
  options.identity_weight = 0.4;
  options.pair_weight = 2.5;
  options.static_weight = 0.6;
  const GeneratorLosses l = ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, options);

  // Recompute DESIGN's step by hand with the same modules (everything is deterministic).
  torch::NoGradGuard no_grad;
  const RelativePose m12 = m.g_ab->Pose(f1, f2), m21 = m.g_ba->Pose(f2, f1);
  const torch::Tensor fake2 = m.g_ab->Translate(f1, m12), fake1 = m.g_ba->Translate(f2, m21);
  const torch::Tensor rec1 = m.g_ba->Translate(fake2, m21), rec2 = m.g_ab->Translate(fake1, m12);
  const RelativePose m12_hat = m.g_ab->Pose(rec1, f2), m21_hat = m.g_ba->Pose(rec2, f1);
  const double adv_ab = Value((m.d_b->forward(fake2) - 1).square().mean());
  const double adv_ba = Value((m.d_a->forward(fake1) - 1).square().mean());
  const double img = Value((rec1 - f1).abs().mean() + (rec2 - f2).abs().mean());
  const auto chordal = [](const torch::Tensor& a, const torch::Tensor& b) {
    return Value((a - b).square().sum({1, 2}).add(1e-12).sqrt().mean());
  };
  const auto l1 = [](const torch::Tensor& a, const torch::Tensor& b) {
    return Value((a - b).abs().sum(1).mean());
  };
  const double rot = chordal(m12.R, m12_hat.R) + chordal(m21.R, m21_hat.R);
  const double trans = l1(m12.t, m12_hat.t) + l1(m21.t, m21_hat.t);
  const RelativePose id = IdentityPose(2, f1.options());
  const double idt = 0.5 * Value((m.g_ba->Translate(f1, id) - f1).abs().mean() +
                                 (m.g_ab->Translate(f2, id) - f2).abs().mean());
  const double pair = Value((fake2 - f2).abs().mean() + (fake1 - f1).abs().mean());
  // The static pairs: a quarter of the batch of 2, so its first pair, each with itself.
  const torch::Tensor a = f1.slice(0, 0, 1), b = f2.slice(0, 0, 1);
  const RelativePose still_ab = m.g_ab->Pose(a, a), still_ba = m.g_ba->Pose(b, b);
  const RelativePose id1 = IdentityPose(1, f1.options());
  const double still = chordal(id1.R, still_ab.R) + l1(id1.t, still_ab.t) +
                       chordal(id1.R, still_ba.R) + l1(id1.t, still_ba.t);

  const double tol = 1e-5;
  EXPECT_NEAR(Value(l.adversarial_ab), adv_ab, tol);
  EXPECT_NEAR(Value(l.adversarial_ba), adv_ba, tol);
  EXPECT_NEAR(Value(l.image_cycle), img, tol);
  EXPECT_NEAR(Value(l.pose_rotation), rot, tol);
  EXPECT_NEAR(Value(l.pose_translation), trans, tol);
  EXPECT_NEAR(Value(l.pose_cycle), rot + trans, tol);
  EXPECT_NEAR(Value(l.identity), idt, tol);
  EXPECT_NEAR(Value(l.pair), pair, tol);
  EXPECT_NEAR(Value(l.static_pose), still, tol);
  EXPECT_GT(still, 1e-3);  // untrained networks do not read the identity on a still pair
  EXPECT_NEAR(Value(l.total),
              1.3 * (adv_ab + adv_ba) + 3.0 * img + 0.7 * (rot + trans) + 0.4 * idt + 2.5 * pair +
                  0.6 * still,
              tol * 10);
  EXPECT_TRUE(torch::allclose(l.fake2, fake2, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(l.rec1, rec1, 1e-5, 1e-6));
  EXPECT_TRUE(torch::allclose(l.pose12_hat.M, m12_hat.M, 1e-5, 1e-6));
}

TEST(CycleVOStep, Lambda2ZeroStillLogsThePoseCycleWithoutAGraph) {
  torch::manual_seed(22);
  TinyModels m(TinyNetworkOptions());
  const torch::Tensor f1 = PatternFrames(2, 32, 0.0), f2 = PatternFrames(2, 32, 1.5);
  LossOptions options;
  options.lambda2 = 0.0;
  const GeneratorLosses l = ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, options);
  EXPECT_GT(Value(l.pose_cycle), 0.0);
  EXPECT_FALSE(l.pose_cycle.requires_grad());
  EXPECT_NEAR(Value(l.total),
              Value(l.adversarial_ab + l.adversarial_ba + options.lambda1 * l.image_cycle), 1e-6);
  EXPECT_EQ(Value(l.identity), 0.0);
}

// Every parameter of both generators gets a non-zero gradient from the generator loss and the
// discriminators none; the discriminator loss on the detached fakes then reaches every D
// parameter and leaves the generators' gradients as they were.
TEST(CycleVOStep, GradientsReachWhatTrainsAndNothingElse) {
  torch::manual_seed(23);
  TinyModels m(TinyNetworkOptions());
  const torch::Tensor f1 = PatternFrames(2, 32, 0.0), f2 = PatternFrames(2, 32, 1.5);
  const GeneratorLosses l =
      ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, LossOptions{});
  l.total.backward();
  std::map<std::string, torch::Tensor> g_grads;
  for (const auto* g : {&m.g_ab, &m.g_ba}) {
    for (const auto& p : (*g)->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_TRUE(torch::isfinite(p.value().grad()).all().item<bool>()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
      g_grads[(g == &m.g_ab ? "ab." : "ba.") + p.key()] = p.value().grad().clone();
    }
  }
  for (const auto* d : {&m.d_a, &m.d_b}) {
    for (const auto& p : (*d)->named_parameters()) {
      EXPECT_TRUE(p.value().requires_grad()) << p.key();  // restored after the step
      EXPECT_FALSE(p.value().grad().defined()) << p.key();
    }
  }

  const torch::Tensor loss_d =
      DiscriminatorLoss(m.d_a->forward(f1), m.d_a->forward(l.fake1.detach())) +
      DiscriminatorLoss(m.d_b->forward(f2), m.d_b->forward(l.fake2.detach()));
  loss_d.backward();
  for (const auto* d : {&m.d_a, &m.d_b}) {
    for (const auto& p : (*d)->named_parameters()) {
      ASSERT_TRUE(p.value().grad().defined()) << p.key();
      EXPECT_GT(p.value().grad().abs().sum().item<double>(), 0.0) << p.key();
    }
  }
  for (const auto* g : {&m.g_ab, &m.g_ba}) {
    for (const auto& p : (*g)->named_parameters()) {
      EXPECT_TRUE(torch::equal(p.value().grad(), g_grads[(g == &m.g_ab ? "ab." : "ba.") + p.key()]))
          << p.key();
    }
  }
}

TEST(CycleVOStep, AdamLowersTheGeneratorLossOnAFixedBatch) {
  torch::manual_seed(24);
  TinyModels m(TinyNetworkOptions());
  const torch::Tensor f1 = PatternFrames(2, 32, 0.0), f2 = PatternFrames(2, 32, 1.5);
  std::vector<torch::Tensor> params = m.g_ab->parameters();
  for (const auto& p : m.g_ba->parameters()) params.push_back(p);
  torch::optim::Adam adam(params, torch::optim::AdamOptions(2e-4).betas({0.5, 0.999}));
  const LossOptions options;
  std::vector<double> totals;
  for (int step = 0; step < 6; ++step) {
    adam.zero_grad();
    const GeneratorLosses l = ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, options);
    totals.push_back(Value(l.total));
    l.total.backward();
    adam.step();
  }
  torch::NoGradGuard no_grad;
  const double after =
      Value(ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, options).total);
  EXPECT_LT(after, totals.front()) << "losses: " << totals.front() << " ... " << totals.back();
  EXPECT_LT(totals[1], totals[0]);  // the very first step already helps
}

TEST(CycleVOStep, TheStaticPairTermTeachesTheIdentityOnAFrameWithItself) {
  torch::manual_seed(25);
  TinyModels m(TinyNetworkOptions());
  const torch::Tensor f1 = PatternFrames(4, 32, 0.0), f2 = PatternFrames(4, 32, 1.5);
  {
    // Both pose tails start from a clear motion (t, q) instead of the identity.
    torch::NoGradGuard no_grad;
    const torch::Tensor motion = torch::tensor({0.3, -0.2, 0.4, 0.0, 0.2, -0.1, 0.15});
    for (Generator* g : {&m.g_ab, &m.g_ba})
      (*g)->named_parameters()["pose_tail.out.bias"].add_(motion);
  }
  std::vector<torch::Tensor> params = m.g_ab->parameters();
  for (const auto& p : m.g_ba->parameters()) params.push_back(p);
  torch::optim::Adam adam(params, torch::optim::AdamOptions(1e-3));
  LossOptions options;  // the static-pair term alone
  options.lambda1 = options.lambda2 = options.adversarial_weight = 0;
  options.static_weight = 1;
  const auto still = [&] {
    torch::NoGradGuard no_grad;
    const RelativePose p = m.g_ab->Pose(f2, f2);  // frames the term never saw still
    return Value(p.t.abs().sum(1).mean() +
                 (p.R - torch::eye(3, p.R.options())).abs().sum({1, 2}).mean());
  };
  const double before = still();
  ASSERT_GT(before, 0.5);
  for (int step = 0; step < 30; ++step) {
    adam.zero_grad();
    ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, options).total.backward();
    adam.step();
  }
  EXPECT_LT(still(), 0.25 * before) << "before " << before;
}

TEST(CycleVOLosses, TheScaleInvariantDepthLossIgnoresTheScaleAndTheCellsWithoutDepth) {
  torch::manual_seed(31);
  // Depth [2, 1, 8, 8], constant over each 2x2 cell; the prediction at 4x4.
  const torch::Tensor cells = torch::rand({2, 1, 4, 4}) * 3 + 1;
  torch::Tensor depth = cells.repeat_interleave(2, 2).repeat_interleave(2, 3).clone();
  const torch::Tensor exact = -cells.log();
  EXPECT_NEAR(Value(ScaleInvariantDepthLoss(exact, depth)), 0.0, 1e-6);
  // Any offset of the log (a scale of the depth) costs nothing; a distortion does.
  EXPECT_NEAR(Value(ScaleInvariantDepthLoss(exact + 0.7, depth)), 0.0, 1e-6);
  const torch::Tensor wrong = exact + 0.3 * torch::randn({2, 1, 4, 4});
  const double cost = Value(ScaleInvariantDepthLoss(wrong, depth));
  EXPECT_GT(cost, 1e-3);
  // A cell with one pixel without depth is left out: whatever is predicted there costs nothing.
  depth[0][0][0][0] = 0;
  torch::Tensor off_there = exact.clone();
  off_there[0][0][0][0] += 5;
  EXPECT_NEAR(Value(ScaleInvariantDepthLoss(off_there, depth)), 0.0, 1e-6);
  // Hand-computed: one sample, two cells with depth, errors +a and -a: mean(d^2) - mean(d)^2 = a^2.
  const torch::Tensor two = torch::tensor({1.0f, 2.0f}).view({1, 1, 1, 2});
  const torch::Tensor pred = (-two.log() + torch::tensor({0.2f, -0.2f}).view({1, 1, 1, 2}));
  EXPECT_NEAR(Value(ScaleInvariantDepthLoss(pred, two)), 0.04, 1e-6);
}

TEST(CycleVOStep, TheDepthHeadLearnsTheDepthFromThePosesEncoderPass) {
  torch::manual_seed(32);
  NetworkOptions o = TinyNetworkOptions();
  o.translate = Translate::kDepth;
  o.depth_head = true;
  TinyModels m(o);
  ASSERT_FALSE(m.g_ab->depth_head.is_empty());
  const torch::Tensor f1 = PatternFrames(4, 32, 0.0), f2 = PatternFrames(4, 32, 1.0);
  // A tilted plane: depth grows from left to right, so the head has something to learn.
  const torch::Tensor x = torch::linspace(0, 1, 32).view({1, 1, 1, 32});
  ViewGeometry geometry;
  geometry.depth1 = (2 + 3 * x).expand({4, 1, 32, 32}).contiguous();
  geometry.depth2 = geometry.depth1.clone();
  geometry.intrinsics = torch::tensor({30.0f, 30.0f, 15.5f, 15.5f}).repeat({4, 1});
  LossOptions options;  // the depth term alone
  options.lambda1 = options.lambda2 = options.adversarial_weight = 0;
  options.depth_weight = 1;
  std::vector<torch::Tensor> params = m.g_ab->parameters();
  for (const auto& p : m.g_ba->parameters()) params.push_back(p);
  torch::optim::Adam adam(params, torch::optim::AdamOptions(1e-3));
  const auto loss = [&] {
    return ComputeGeneratorLosses(m.g_ab, m.g_ba, m.d_a, m.d_b, f1, f2, options, geometry);
  };
  const double before = Value(loss().depth);
  ASSERT_GT(before, 1e-3);
  for (int step = 0; step < 60; ++step) {
    adam.zero_grad();
    loss().total.backward();
    adam.step();
  }
  const GeneratorLosses after = loss();
  EXPECT_LT(Value(after.depth), 0.25 * before) << "before " << before;
  EXPECT_NEAR(Value(after.total), Value(after.depth), 1e-6);  // the only weighted term
  // The same pose as Pose(): the head reads the encoder pass, it does not change it.
  torch::NoGradGuard no_grad;
  EXPECT_TRUE(torch::allclose(m.g_ab->PoseWithDepth(f1, f2).pose.M, m.g_ab->Pose(f1, f2).M));
}

}  // namespace
}  // namespace bodyslam::cyclevo
