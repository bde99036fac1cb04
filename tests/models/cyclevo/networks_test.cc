#include "bodyslam/models/cyclevo/networks.h"

#include <cmath>
#include <set>

#include "bodyslam/core/config.h"
#include "bodyslam/models/cyclevo/options.h"
#include "support/test_support.h"
#include "tiny_config.h"

namespace bodyslam::cyclevo {
namespace {

using testing::PatternFrames;
using testing::TinyNetworkOptions;

std::string ConfigErrorKey(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.key();
  }
  return "<no error>";
}

// ---------------------------------------------------------------------------------------------
// Options

TEST(CycleVOOptions, DefaultsAreThePapers) {
  const NetworkOptions net;
  EXPECT_EQ(net.crop, 128);
  EXPECT_EQ(net.encoder_widths, (std::vector<int>{64, 128, 256}));
  EXPECT_EQ(net.residual_blocks, 9);
  EXPECT_EQ(net.pose_conv_width, 512);
  EXPECT_EQ(net.pose_hidden, 128);
  EXPECT_EQ(net.norm, Norm::kInstance);
  EXPECT_EQ(net.discriminator.variant, DiscriminatorVariant::kPatchGan);
  EXPECT_EQ(net.discriminator.n_layers, 3);
  EXPECT_EQ(net.LatentSize(), 32);
  EXPECT_EQ(net.translate, Translate::kDecoder);
  EXPECT_FALSE(net.coordinates);
  EXPECT_NO_THROW(net.Check());
  const LossOptions loss;
  EXPECT_EQ(loss.rotation_loss, RotationLoss::kChordal);
  EXPECT_EQ(loss.translation_loss, TranslationLoss::kL1);
  EXPECT_EQ(loss.identity_weight, 0.0);
  EXPECT_FALSE(loss.detach_targets);
  EXPECT_EQ(loss.pair_weight, 0.0);
  EXPECT_GT(loss.lambda2, 0.0);
  EXPECT_NO_THROW(loss.Check());
}

TEST(CycleVOOptions, CheckNamesTheBadKey) {
  LossOptions loss;
  loss.lambda2 = -1;
  EXPECT_EQ(ConfigErrorKey([&] { loss.Check(); }), "lambda2");
  EXPECT_EQ(ConfigErrorKey([&] { CheckSection("loss", loss); }), "loss.lambda2");
  loss = LossOptions{};
  loss.lambda1 = -0.5;
  EXPECT_EQ(ConfigErrorKey([&] { loss.Check(); }), "lambda1");
  EXPECT_EQ(ConfigErrorKey([&] {
              LoadOptions<LossOptions>(ConfigSource::FromString("rotation_loss: euler\n"));
            }),
            "rotation_loss");

  NetworkOptions net;
  net.crop = 130;  // not a multiple of 4
  EXPECT_EQ(ConfigErrorKey([&] { net.Check(); }), "crop");
  net = NetworkOptions{};
  net.encoder_widths = {64};
  EXPECT_EQ(ConfigErrorKey([&] { net.Check(); }), "encoder_widths");
  net = NetworkOptions{};
  net.crop = 16;
  net.discriminator.n_layers = 4;  // 16 >> 4 = 1: no room for the 4x4 convs
  EXPECT_EQ(ConfigErrorKey([&] { net.Check(); }), "discriminator.n_layers");
  net = NetworkOptions{};
  net.discriminator.base_width = 0;
  EXPECT_EQ(ConfigErrorKey([&] { net.Check(); }), "discriminator.base_width");
}

TEST(CycleVOOptions, LoadsFromYaml) {
  const ConfigSource source = ConfigSource::FromString(
      "lambda2: 0\nrotation_loss: quaternion\ntranslation_loss: mse_cosine\nidentity_weight: 5\n");
  const LossOptions loss = LoadOptions<LossOptions>(source);
  EXPECT_EQ(loss.lambda2, 0.0);
  EXPECT_EQ(loss.lambda1, 10.0);
  EXPECT_EQ(loss.rotation_loss, RotationLoss::kQuaternion);
  EXPECT_EQ(loss.translation_loss, TranslationLoss::kMseCosine);
  EXPECT_EQ(loss.identity_weight, 5.0);
  EXPECT_THROW(LoadOptions<LossOptions>(ConfigSource::FromString("rotation_loss: euler\n")),
               ConfigError);
  const NetworkOptions net = LoadOptions<NetworkOptions>(
      ConfigSource::FromString("residual_blocks: 3\ndiscriminator:\n  variant: authors\n"));
  EXPECT_EQ(net.residual_blocks, 3);
  // The crop is data.crop (one key for one value), not a model key.
  EXPECT_THROW(LoadOptions<NetworkOptions>(ConfigSource::FromString("crop: 64\n")), ConfigError);
  EXPECT_EQ(net.discriminator.variant, DiscriminatorVariant::kAuthors);
}

// ---------------------------------------------------------------------------------------------
// Poses

TEST(CycleVOPose, FromVector7NormalisesAndCanonicalisesTheQuaternion) {
  // 90 degrees about z, scaled by 2 and with the sign flipped (w < 0): the same rotation.
  const double c = std::sqrt(0.5);
  const torch::Tensor raw =
      torch::tensor({{1.0, 2.0, 3.0, -2 * c, 0.0, 0.0, -2 * c}}, torch::kDouble);
  const RelativePose pose = PoseFromVector7(raw);
  EXPECT_TRUE(torch::allclose(pose.q, torch::tensor({{c, 0.0, 0.0, c}}, torch::kDouble)));
  const torch::Tensor Rz =
      torch::tensor({{{0.0, -1.0, 0.0}, {1.0, 0.0, 0.0}, {0.0, 0.0, 1.0}}}, torch::kDouble);
  EXPECT_TRUE(torch::allclose(pose.R, Rz, 1e-12, 1e-12)) << pose.R;
  EXPECT_TRUE(torch::allclose(pose.t, torch::tensor({{1.0, 2.0, 3.0}}, torch::kDouble)));
  const torch::Tensor M = torch::tensor(
      {{{0.0, -1.0, 0.0, 1.0}, {1.0, 0.0, 0.0, 2.0}, {0.0, 0.0, 1.0, 3.0}, {0.0, 0.0, 0.0, 1.0}}},
      torch::kDouble);
  EXPECT_TRUE(torch::allclose(pose.M, M, 1e-12, 1e-12)) << pose.M;
  EXPECT_TRUE(torch::allclose(pose.Vector7(),
                              torch::tensor({{1.0, 2.0, 3.0, c, 0.0, 0.0, c}}, torch::kDouble)));
}

TEST(CycleVOPose, FromMatrixRoundTrips) {
  torch::manual_seed(7);
  const RelativePose a = PoseFromVector7(torch::randn({5, 7}, torch::kDouble));
  const RelativePose b = PoseFromMatrix(a.M);
  EXPECT_TRUE(torch::allclose(a.q, b.q, 1e-9, 1e-9));
  EXPECT_TRUE(torch::allclose(a.M, b.M, 1e-9, 1e-9));
  const RelativePose id = IdentityPose(3, torch::TensorOptions().dtype(torch::kFloat));
  EXPECT_TRUE(torch::allclose(id.M, torch::eye(4).expand({3, 4, 4})));
}

// ---------------------------------------------------------------------------------------------
// Networks

TEST(CycleVONetworks, ShapesAtThePaperConfig) {
  torch::manual_seed(1);
  torch::NoGradGuard no_grad;
  const NetworkOptions options;  // crop 128, widths 64/128/256, 9 residual blocks
  Generator g(options);
  Discriminator d(options);
  const torch::Tensor f1 = PatternFrames(1, 128, 0.0), f2 = PatternFrames(1, 128, 1.0);
  const torch::Tensor z = g->encoder->forward(torch::cat({f1, f2}, 1));
  EXPECT_EQ(z.sizes(), (std::vector<int64_t>{1, 256, 32, 32}));
  const RelativePose pose = g->Pose(f1, f2);
  EXPECT_EQ(pose.t.sizes(), (std::vector<int64_t>{1, 3}));
  EXPECT_EQ(pose.q.sizes(), (std::vector<int64_t>{1, 4}));
  EXPECT_EQ(pose.R.sizes(), (std::vector<int64_t>{1, 3, 3}));
  EXPECT_EQ(pose.M.sizes(), (std::vector<int64_t>{1, 4, 4}));
  const torch::Tensor fake = g->Translate(f1, pose);
  EXPECT_EQ(fake.sizes(), f1.sizes());
  // 70x70 PatchGAN on 128: 64, 32, 16 (stride 2), 15, 14 (stride 1).
  EXPECT_EQ(d->forward(fake).sizes(), (std::vector<int64_t>{1, 1, 14, 14}));
  NetworkOptions authors = options;
  authors.discriminator.variant = DiscriminatorVariant::kAuthors;
  EXPECT_EQ(Discriminator(authors)->forward(fake).sizes(), (std::vector<int64_t>{1, 1, 8, 8}));
}

TEST(CycleVONetworks, ShapesAtASmallConfig) {
  torch::manual_seed(2);
  torch::NoGradGuard no_grad;
  const NetworkOptions options = TinyNetworkOptions();
  Generator g(options);
  const torch::Tensor f1 = PatternFrames(2, 32, 0.0), f2 = PatternFrames(2, 32, 1.0);
  EXPECT_EQ(g->encoder->forward(torch::cat({f1, f1}, 1)).sizes(),
            (std::vector<int64_t>{2, 32, 8, 8}));
  const RelativePose pose = g->Pose(f1, f2);
  EXPECT_EQ(pose.M.sizes(), (std::vector<int64_t>{2, 4, 4}));
  const torch::Tensor fake = g->Translate(f1, pose);
  EXPECT_EQ(fake.sizes(), f1.sizes());
  EXPECT_LE(fake.abs().max().item<double>(), 1.0);  // Tanh output
  EXPECT_EQ(Discriminator(options)->forward(fake).sizes(), (std::vector<int64_t>{2, 1, 6, 6}));

  // One downsampling, no residual blocks, no norm: still the input size back.
  NetworkOptions other = options;
  other.encoder_widths = {8, 16};
  other.residual_blocks = 0;
  other.norm = Norm::kNone;
  other.crop = 24;
  Generator g2(other);
  const torch::Tensor f = PatternFrames(2, 24, 0.0);
  EXPECT_EQ(g2->Translate(f, g2->Pose(f, f)).sizes(), f.sizes());
  EXPECT_EQ(g2->encoder->forward(torch::cat({f, f}, 1)).sizes(),
            (std::vector<int64_t>{2, 16, 12, 12}));
}

// model.coordinates: the encoder sees where each pixel is. On a uniform pair the features of a
// plain encoder are the same at every interior position (convolutions cannot tell positions
// apart); with coordinates they vary across the image.
TEST(CycleVONetworks, CoordinatesTellTheEncoderWhereAPixelIs) {
  const torch::Tensor xy = PixelCoordinates(torch::zeros({2, 3, 4, 5}));
  ASSERT_EQ(xy.sizes(), (std::vector<int64_t>{2, 2, 4, 5}));
  EXPECT_FLOAT_EQ(xy[1][0][3][0].item<float>(), -1.f);  // x at the first column
  EXPECT_FLOAT_EQ(xy[1][0][0][4].item<float>(), 1.f);   // ... and at the last
  EXPECT_FLOAT_EQ(xy[0][1][3][2].item<float>(), 1.f);   // y at the last row
  EXPECT_NEAR(xy[0][0][2][2].item<float>(), 0.f, 1e-6);

  torch::manual_seed(3);
  torch::NoGradGuard no_grad;
  NetworkOptions options = TinyNetworkOptions();
  options.norm = Norm::kNone;
  const torch::Tensor uniform = torch::full({1, 6, 32, 32}, 0.25);
  // Interior positions of the 8x8 feature map, away from the padded borders.
  auto interior_spread = [&](Encoder& e) {
    const torch::Tensor z = e->forward(uniform).slice(2, 3, 5).slice(3, 3, 5);
    return (z.amax({2, 3}) - z.amin({2, 3})).max().item<double>();
  };
  Encoder plain(options);
  options.coordinates = true;
  Encoder with_xy(options);
  EXPECT_TRUE(with_xy->inputs().coordinates);
  EXPECT_LT(interior_spread(plain), 1e-6);
  EXPECT_GT(interior_spread(with_xy), 1e-4);
  EXPECT_EQ(with_xy->forward(uniform).sizes(), plain->forward(uniform).sizes());
}

// model.pose_pool: `moments` and `flatten` see where on the map a feature is, so moving a
// feature to another place changes the pose; the average pool (`mean`) cannot see the difference.
// That is what separates a roll from its opposite: the same local motions in other places.
TEST(CycleVONetworks, PosePoolsThatSeePositionsTellThemApart) {
  torch::manual_seed(4);
  torch::NoGradGuard no_grad;
  NetworkOptions options = TinyNetworkOptions();  // z is 32 x 8 x 8, the tail's map 4 x 4
  // One feature blob at (2, 2) or at (2, 6): the stride-2 conv sees the same neighbourhood, so
  // its output map is the same map shifted by two positions.
  const torch::Tensor blob = torch::rand({1, 32, 1, 1}) + 0.5;
  torch::Tensor z = torch::zeros({1, 32, 8, 8}), moved = torch::zeros({1, 32, 8, 8});
  z.slice(2, 2, 3).slice(3, 2, 3).copy_(blob);
  moved.slice(2, 2, 3).slice(3, 6, 7).copy_(blob);
  PoseTail mean(options);
  EXPECT_EQ(mean->pool(), PosePool::kMean);
  EXPECT_LT((mean->Raw(z) - mean->Raw(moved)).abs().max().item<double>(), 1e-7);
  const std::vector<std::pair<PosePool, int64_t>> pools = {{PosePool::kMoments, 3},
                                                           {PosePool::kFlatten, 4 * 4}};
  for (const auto& [pool, per_channel] : pools) {
    SCOPED_TRACE(NameOf(pool, kPosePoolNames));
    options.pose_pool = pool;
    PoseTail tail(options);
    EXPECT_NE(tail->pool(), PosePool::kMean);
    EXPECT_EQ(tail->named_parameters()["hidden.weight"].size(1),
              options.pose_conv_width * per_channel);
    EXPECT_GT((tail->Raw(z) - tail->Raw(moved)).abs().max().item<double>(), 1e-5);
    // At initialisation its outputs are near the identity, as the averaging tail's.
    EXPECT_NEAR(tail->forward(z).q[0][0].item<double>(), 1.0, 0.05);
  }
  EXPECT_THROW(LoadOptions<NetworkOptions>(ConfigSource::FromString("pose_pool: max\n")),
               ConfigError);
}

TEST(CycleVONetworks, RejectsWrongInputs) {
  torch::manual_seed(3);
  Generator g(TinyNetworkOptions());
  const torch::Tensor gray = torch::zeros({1, 1, 32, 32});
  EXPECT_THROW(g->Pose(gray, gray), c10::Error);
  const torch::Tensor f = PatternFrames(2, 32, 0.0);
  EXPECT_THROW(g->Translate(f, torch::zeros({2, 6})), c10::Error);
  NetworkOptions bad = TinyNetworkOptions();
  bad.crop = 30;
  EXPECT_THROW(Generator{bad}, ConfigError);
}

TEST(CycleVONetworks, PoseTailGivesRotations) {
  torch::manual_seed(4);
  NetworkOptions options = TinyNetworkOptions();
  options.init = Init::kTorch;  // larger weights than N(0, 0.02): rotations far from the identity
  Generator g(options);
  {
    // Spread the outputs further so the test covers large rotations and negative w.
    torch::NoGradGuard no_grad;
    for (auto& p : g->pose_tail->parameters()) p.mul_(3.0);
  }
  torch::NoGradGuard no_grad;
  const torch::Tensor f1 = torch::rand({8, 3, 32, 32}) * 2 - 1;
  const torch::Tensor f2 = torch::rand({8, 3, 32, 32}) * 2 - 1;
  const RelativePose pose = g->Pose(f1, f2);
  const torch::Tensor R = pose.R.to(torch::kDouble);
  const torch::Tensor I = torch::eye(3, torch::kDouble).expand({8, 3, 3});
  EXPECT_LT((R.matmul(R.transpose(1, 2)) - I).abs().max().item<double>(), 1e-5);
  EXPECT_LT((torch::linalg::det(R) - 1.0).abs().max().item<double>(), 1e-5);
  EXPECT_LT((pose.q.norm(2, 1) - 1.0).abs().max().item<double>(), 1e-5);
  EXPECT_GE(pose.q.select(1, 0).min().item<double>(), 0.0);
  // Rotations are really away from the identity (the test would be vacuous otherwise).
  EXPECT_GT((R - I).abs().max().item<double>(), 0.1);
  // M = [R t; 0 0 0 1].
  EXPECT_TRUE(torch::equal(pose.M.slice(1, 0, 3).slice(2, 0, 3), pose.R));
  EXPECT_TRUE(torch::equal(pose.M.slice(1, 0, 3).select(2, 3), pose.t));
  EXPECT_TRUE(
      torch::equal(pose.M.select(1, 3), torch::tensor({0.f, 0.f, 0.f, 1.f}).expand({8, 4})));
}

TEST(CycleVONetworks, PoseTailStartsNearTheIdentityWithNormalInit) {
  torch::manual_seed(5);
  Generator g(TinyNetworkOptions());
  torch::NoGradGuard no_grad;
  const torch::Tensor f = PatternFrames(2, 32, 0.0);
  const RelativePose pose = g->Pose(f, f);
  EXPECT_LT((pose.R - torch::eye(3).expand({2, 3, 3})).abs().max().item<double>(), 0.05);
}

TEST(CycleVONetworks, TranslationDependsOnThePose) {
  torch::manual_seed(6);
  Generator g(TinyNetworkOptions());
  const torch::Tensor f = PatternFrames(2, 32, 0.0);
  const torch::Tensor pose7 =
      torch::tensor({{0.1f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f}, {0.f, 0.2f, 0.f, 0.9f, 0.1f, 0.f, 0.f}})
          .requires_grad_(true);
  const torch::Tensor out = g->Translate(f, pose7);
  out.sum().backward();
  ASSERT_TRUE(pose7.grad().defined());
  EXPECT_GT(pose7.grad().abs().sum().item<double>(), 0.0);
  torch::NoGradGuard no_grad;
  const torch::Tensor other = g->Translate(f, pose7 + 0.5);
  EXPECT_GT((other - out).abs().max().item<double>(), 1e-6);
}

TEST(CycleVONetworks, NoLazilyCreatedParameters) {
  torch::manual_seed(7);
  Generator g(TinyNetworkOptions());
  const auto names_before = g->named_parameters().keys();
  const torch::Tensor f = PatternFrames(1, 32, 0.0);
  g->Translate(f, g->Pose(f, f));
  const auto names_after = g->named_parameters().keys();
  EXPECT_EQ(names_before, names_after);
  // Every parameter lives in one of the four named parts.
  for (const std::string& name : names_after) {
    const std::string part = name.substr(0, name.find('.'));
    EXPECT_TRUE(
        std::set<std::string>({"encoder", "pose_tail", "conditioning", "decoder"}).count(part))
        << name;
  }
  // The pose tail's parameters by hand: conv 3x3 32->16 (+bias), Linear 16->16, Linear 16->7.
  int64_t pose_params = 0;
  for (const auto& p : g->pose_tail->parameters()) pose_params += p.numel();
  EXPECT_EQ(pose_params, (9 * 32 * 16 + 16) + (16 * 16 + 16) + (16 * 7 + 7));
  // The conditioning: 1x1 conv (32 + 7) -> 32 with bias.
  int64_t cond_params = 0;
  for (const auto& p : g->conditioning->parameters()) cond_params += p.numel();
  EXPECT_EQ(cond_params, (32 + 7) * 32 + 32);
}

TEST(CycleVONetworks, FrozenParametersRestoresRequiresGrad) {
  Discriminator d(TinyNetworkOptions());
  {
    FrozenParameters frozen({d.ptr().get()});
    for (const auto& p : d->parameters()) EXPECT_FALSE(p.requires_grad());
  }
  for (const auto& p : d->parameters()) EXPECT_TRUE(p.requires_grad());
}

// ---------------------------------------------------------------------------------------------
// Translate mode `warp`

// [1, 1, H, W] images whose value is the pixel's column u (or row v): bilinear sampling of a
// linear ramp is exact, so a warped ramp reads out where each pixel was sampled.
torch::Tensor ColumnRamp(int64_t h, int64_t w) {
  return torch::arange(w, torch::kDouble).view({1, 1, 1, w}).expand({1, 1, h, w}).contiguous();
}
torch::Tensor RowRamp(int64_t h, int64_t w) {
  return torch::arange(h, torch::kDouble).view({1, 1, h, 1}).expand({1, 1, h, w}).contiguous();
}

TEST(CycleVOWarp, IdentityMotionReturnsTheSource) {
  torch::manual_seed(11);
  const torch::Tensor source = torch::rand({2, 3, 16, 20}, torch::kDouble);
  const torch::Tensor depth = 0.5 + torch::rand({2, 1, 16, 20}, torch::kDouble);
  const torch::Tensor pose7 =
      torch::tensor({{0., 0., 0., 1., 0., 0., 0.}, {0., 0., 0., 1., 0., 0., 0.}}, torch::kDouble);
  const torch::Tensor out = WarpFrame(source, depth, pose7, 12.0);
  EXPECT_LT((out - source).abs().max().item<double>(), 1e-9);
}

TEST(CycleVOWarp, RotationAndTranslationMoveKnownPixels) {
  const int64_t h = 17, w = 21;  // principal point (10, 8)
  const double f = 15.0, cx = 10.0, cy = 8.0;
  const torch::Tensor source = torch::cat({ColumnRamp(h, w), RowRamp(h, w)}, 1);
  const torch::Tensor depth = torch::full({1, 1, h, w}, 2.0, torch::kDouble);
  // A rotation of 5 degrees about the camera's y axis: the centre ray (0, 0, 1) becomes
  // (sin a, 0, cos a), seen at u = cx + f tan a.
  const double a = 5.0 * M_PI / 180.0;
  const torch::Tensor rot =
      torch::tensor({{0., 0., 0., std::cos(a / 2), 0., std::sin(a / 2), 0.}}, torch::kDouble);
  const torch::Tensor r = WarpFrame(source, depth, rot, f);
  EXPECT_NEAR(r[0][0][8][10].item<double>(), cx + f * std::tan(a), 1e-9);
  EXPECT_NEAR(r[0][1][8][10].item<double>(), cy, 1e-9);
  // Moving 0.5 along +z (source_from_target: the source camera is behind the target): the
  // point of target pixel (14, 8) at depth 2 is at depth 2.5 in the source, so it is seen
  // closer to the centre, at u = cx + (14 - cx) * 2 / 2.5.
  const torch::Tensor fwd = torch::tensor({{0., 0., 0.5, 1., 0., 0., 0.}}, torch::kDouble);
  const torch::Tensor z = WarpFrame(source, depth, fwd, f);
  EXPECT_NEAR(z[0][0][8][14].item<double>(), cx + (14 - cx) * 2.0 / 2.5, 1e-9);
  EXPECT_NEAR(z[0][1][12][10].item<double>(), cy + (12 - cy) * 2.0 / 2.5, 1e-9);
  // A sideways move x = 0.2 shifts a point at depth 2 by f * 0.2 / 2 pixels.
  const torch::Tensor side = torch::tensor({{0.2, 0., 0., 1., 0., 0., 0.}}, torch::kDouble);
  EXPECT_NEAR(WarpFrame(source, depth, side, f)[0][0][8][10].item<double>(), cx + f * 0.1, 1e-9);
}

TEST(CycleVOWarp, GeneratorWarpsWithItsDepthAndPassesGradientToThePose) {
  torch::manual_seed(12);
  NetworkOptions o = TinyNetworkOptions();
  o.translate = Translate::kWarp;
  o.warp_focal = 20;
  Generator g(o);
  const torch::Tensor f = PatternFrames(2, 32, 0.0);
  const torch::Tensor pose7 = torch::tensor({{0.01f, 0.f, 0.02f, 1.f, 0.f, 0.01f, 0.f},
                                             {0.f, 0.01f, 0.f, 1.f, 0.01f, 0.f, 0.f}})
                                  .requires_grad_(true);
  const torch::Tensor out = g->Translate(f, pose7);
  ASSERT_EQ(out.sizes(), f.sizes());
  const torch::Tensor depth = g->TargetDepth(f, pose7);
  ASSERT_EQ(depth.sizes(), (std::vector<int64_t>{2, 1, 32, 32}));
  EXPECT_GE(depth.min().item<double>(), kWarpMinDepth - 1e-6);
  EXPECT_LE(depth.max().item<double>(), kWarpMaxDepth + 1e-3);
  EXPECT_LT((out - WarpFrame(f, depth, pose7, 20.0)).abs().max().item<double>(), 1e-5);
  out.sum().backward();
  ASSERT_TRUE(pose7.grad().defined());
  EXPECT_GT(pose7.grad().slice(1, 0, 3).abs().sum().item<double>(), 0.0);  // t
  EXPECT_GT(pose7.grad().slice(1, 3, 7).abs().sum().item<double>(), 0.0);  // q
  for (const auto& p : g->decoder->parameters()) {
    ASSERT_TRUE(p.grad().defined());
  }
  // The identity motion leaves the frame as it is, whatever the depth.
  torch::NoGradGuard no_grad;
  const torch::Tensor identity =
      torch::tensor({{0.f, 0.f, 0.f, 1.f, 0.f, 0.f, 0.f}}).expand({2, 7});
  EXPECT_LT((g->Translate(f, identity) - f).abs().max().item<double>(), 1e-5);
  // The decoder variant refuses TargetDepth.
  Generator paper(TinyNetworkOptions());
  EXPECT_THROW(paper->TargetDepth(f, identity), c10::Error);
}

}  // namespace
}  // namespace bodyslam::cyclevo
