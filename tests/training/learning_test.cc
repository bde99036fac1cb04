// Does CycleVO learn pose? A tiny network trained for a few hundred steps on one synthetic
// sequence, scored on another it never saw, against the trivial baseline that repeats the first
// ground-truth step (issue #4's acceptance; checkpoints/README.md has the longer runs).
#include <torch/torch.h>
#include <unistd.h>

#include "bodyslam/io/trajectory.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/training/trainer.h"
#include "bodyslam/training/validation.h"
#include "support/test_support.h"

namespace bodyslam::training {
namespace {
namespace fs = std::filesystem;

// The data of scripts/make_data.sh at a quarter of its area (80x64, fx 45: the field of view of
// its 160x128 frames). `rotating`: strong rotation (sim.wobble_deg 20, period 20: 2-6 degrees per
// frame) and a light-gain drift, the sequences of configs/cyclevo_vs_tiny.yaml.
fs::path Render(const fs::path& dir, int64_t seed, int frames, bool rotating = false) {
  sim::SynthOptions o;
  o.frames = frames;
  o.width = 80;
  o.height = 64;
  o.fx = o.fy = 45;
  o.seed = seed;
  if (rotating) {
    o.wobble_deg = 20;
    o.wobble_period = 20;
    o.gain_drift = 0.2;
  }
  sim::RenderSynthetic(o, dir);
  return dir;
}

// configs/cyclevo_tiny.yaml's network and objective (translate: warp, the paired loss alone).
// Measured (2026-12-12): ATE 8.66 mm vs 11.04 mm, RTE 0.600 mm vs 0.590 mm (fused layers).
CycleVoTrainConfig TinyWarpConfig(const fs::path& train, const fs::path& val) {
  CycleVoTrainConfig c;
  c.data.train = {train};
  c.data.val = {val};
  c.data.crop = 32;
  c.data.resize_shorter = 32;
  c.data.workers = 1;
  c.model.encoder_widths = {8, 16, 32};
  c.model.residual_blocks = 2;
  c.model.pose_conv_width = 32;
  c.model.pose_hidden = 32;
  c.model.discriminator.base_width = 8;
  c.model.discriminator.n_layers = 2;
  c.model.translate = cyclevo::Translate::kWarp;
  c.model.warp_focal = 22.5;  // fx 45 at 80x64, halved by resize_shorter 32
  c.loss.pair_weight = 10;
  c.loss.lambda1 = 0;
  c.loss.lambda2 = 0;
  c.loss.adversarial_weight = 0;
  c.train.batch_size = 4;
  c.train.steps = 300;
  c.train.seed = 0;
  c.train.pool_size = 10;
  c.train.sample_every = 0;
  c.train.checkpoint_every = 300;
  c.train.val_every = 0;
  c.runtime.threads = 1;
  c.runtime.log_level = log::Level::kWarning;
  return c;
}

TEST(Learning, TinyWarpRecipeBeatsTheFirstStepBaselineOnAnUnseenSequence) {
  torch::manual_seed(0);
  const fs::path dir = bodyslam::testing::TempDir();
  const fs::path train = Render(dir / "train", 11, 120);
  // Seed 21, 100 frames: the trajectory of data/synth/val_0 (the trajectory depends on the seed
  // and the frame count only, not on the image size).
  const fs::path val = Render(dir / "val", 21, 100);
  const CycleVoTrainConfig config = TinyWarpConfig(train, val);
  TrainRequest request;
  request.run_dir = dir / "run";
  const TrainSummary summary = TrainCycleVo(config, request);
  ASSERT_EQ(summary.final_step, config.train.steps);

  // The network after its last step (no selection on the sequence it is scored on).
  std::vector<std::string> lines;
  const ValidationScore net =
      ValidatePoseFile(request.run_dir / "checkpoints" / "last.pt", {val}, Device::kCpu, &lines);
  const ValidationSet set({val},
                          models::PoseInputSpec{config.data.crop, config.data.resize_shorter});
  const ValidationScore first_step = set.ScoreBaseline(ValidationSet::Baseline::kFirstStep, &lines);
  for (const auto& line : lines) std::printf("%s\n", line.c_str());
  // The acceptance point (issue #4) is the ATE. The RTE is only close to the baseline's: float
  // rounding alone moves it by ~9 % over the 300 steps (0.551 mm with LibTorch's layers, 0.600
  // mm with the fused ones of cyclevo/fast_layers.h, baseline 0.590 mm; ATE 8.78 / 8.66 vs 11.04
  // mm), so it is held to "not more than 5 % worse", not to "better".
  EXPECT_LT(net.ate, first_step.ate);
  EXPECT_LT(net.rte, 1.05 * first_step.rte);
}

// The view-synthesis preset (configs/cyclevo_vs.yaml's objective) at test size: configs/
// cyclevo_vs_tiny.yaml, crop 48.
CycleVoTrainConfig TinyViewSynthesisConfig(const fs::path& train, const fs::path& val) {
  CycleVoTrainConfig c;
  c.data.train = {train};
  c.data.val = {val};
  c.data.crop = 48;
  c.data.depth = DataDepth::kSequence;
  c.data.augment = true;
  c.data.workers = 1;
  c.model.encoder_widths = {16, 32, 64};
  c.model.pose_conv_width = 64;
  c.model.pose_hidden = 64;
  c.model.translate = cyclevo::Translate::kDepth;
  c.model.translation_unit_m = 0.01;
  c.loss.lambda1 = 0;
  c.loss.lambda2 = 0;
  c.loss.adversarial_weight = 0;
  c.loss.photometric_weight = 1;
  c.train.batch_size = 4;
  c.train.steps = 1000;
  c.train.seed = 0;
  c.train.lr = 1e-4;
  c.train.beta1 = 0.9;
  c.train.sample_every = 0;
  c.train.checkpoint_every = 1000;
  c.train.val_every = 0;
  c.runtime.threads = 1;
  c.runtime.log_level = log::Level::kWarning;
  return c;
}

// Fails if rotation stops being learned: the rotation error of the chained network poses on an
// unseen rotating sequence must be well below that of predicting no rotation at all (the
// straight-line baseline has none), which is what the previous objectives scored (RRE within
// 3 % of no rotation, issue #16). Measured (2026-12-18, the same settings through `bodyslam
// train`): RRE 1.69 deg against 3.95 for no rotation, ATE 6.4 mm against 34.7 mm for the repeated
// first step; at step 400 the network was still worse than no rotation (RRE 5.99), so the
// bounds fail for a network that has not learned rotation. About a minute on one core.
TEST(Learning, ViewSynthesisLearnsRotationOnAnUnseenSequence) {
  torch::manual_seed(0);
  const fs::path dir = bodyslam::testing::TempDir();
  const fs::path train = Render(dir / "train", 301, 160, /*rotating=*/true);
  const fs::path val = Render(dir / "val", 302, 80, /*rotating=*/true);
  const CycleVoTrainConfig config = TinyViewSynthesisConfig(train, val);
  TrainRequest request;
  request.run_dir = dir / "run";
  const TrainSummary summary = TrainCycleVo(config, request);
  ASSERT_EQ(summary.final_step, config.train.steps);

  std::vector<std::string> lines;
  const ValidationScore net =
      ValidatePoseFile(request.run_dir / "checkpoints" / "last.pt", {val}, Device::kCpu, &lines);
  const ValidationSet set({val},
                          models::PoseInputSpec{config.data.crop, config.data.resize_shorter});
  const ValidationScore no_rotation =
      set.ScoreBaseline(ValidationSet::Baseline::kStraightLine, &lines);
  const ValidationScore first_step = set.ScoreBaseline(ValidationSet::Baseline::kFirstStep, &lines);
  for (const auto& line : lines) std::printf("%s\n", line.c_str());
  EXPECT_LT(net.rre_deg, 0.6 * no_rotation.rre_deg);
  EXPECT_LT(net.ate, 0.5 * first_step.ate);
}

// Of an unseen sequence's pairs where the camera advances (its step along its own view axis is
// forward) and of those where it withdraws, how many the network's step points the same way.
struct DirectionScore {
  int advancing = 0, advancing_right = 0, withdrawing = 0, withdrawing_right = 0;
};

DirectionScore ScoreDirection(const fs::path& pose_file, const fs::path& sequence) {
  models::PoseEstimator estimator = models::PoseEstimator::Load(pose_file, Device::kCpu);
  const ValidationSet set({sequence}, estimator.input());
  std::vector<geometry::Pose3> prev_from_cur;
  set.Evaluate([&](const uint8_t* prev, const uint8_t* cur, int n) {
    std::vector<geometry::Pose3> poses = estimator.EstimateCropped(prev, cur, n);
    prev_from_cur.insert(prev_from_cur.end(), poses.begin(), poses.end());
    return poses;
  });
  const io::Trajectory gt = io::ReadTumTrajectory(sequence / "groundtruth.txt");
  DirectionScore score;
  for (size_t k = 0; k < prev_from_cur.size(); ++k) {
    const double truth =
        geometry::RelativePose(gt[k].world_from_cam, gt[k + 1].world_from_cam).translation().z();
    const bool right = (prev_from_cur[k].translation().z() > 0) == (truth > 0);
    (truth > 0 ? score.advancing : score.withdrawing) += 1;
    (truth > 0 ? score.advancing_right : score.withdrawing_right) += right ? 1 : 0;
  }
  return score;
}

// Fails if the shipped network cannot tell the scope withdrawing from advancing: on an unseen
// sequence that advances and then withdraws along the same path (data/synth_vs's camera, 160x128
// with fx 90), its step must point the right way along the view axis on nearly every pair of both
// halves. Every network shipped before 2026-12-25 predicted an advance on every withdrawing pair
// (0 of 60 here): it was trained without data.reverse, on sequences that mostly advance.
TEST(Learning, TheShippedNetworkTellsWithdrawingFromAdvancing) {
  const fs::path checkpoint = bodyslam::testing::SourceDir() / "checkpoints" / "cyclevo_synth.pt";
  ASSERT_TRUE(fs::exists(checkpoint)) << "the shipped pose network " << checkpoint;
  sim::SynthOptions o;
  o.frames = 120;
  o.width = 160;
  o.height = 128;
  o.fx = o.fy = 90;
  o.seed = 305;
  o.path = sim::SynthPath::kBackAndForth;
  o.speed = 0.003;
  o.wobble_deg = 12;
  o.wobble_period = 25;
  const fs::path dir = bodyslam::testing::TempDir();
  sim::RenderSynthetic(o, dir / "back");

  const DirectionScore score = ScoreDirection(checkpoint, dir / "back");
  std::printf("advancing: %d of %d pairs the right way; withdrawing: %d of %d\n",
              score.advancing_right, score.advancing, score.withdrawing_right, score.withdrawing);
  ASSERT_GT(score.advancing, 40);
  ASSERT_GT(score.withdrawing, 40);
  EXPECT_GE(score.advancing_right, 0.9 * score.advancing);
  EXPECT_GE(score.withdrawing_right, 0.9 * score.withdrawing);
}

}  // namespace
}  // namespace bodyslam::training
