// The real default pipeline (issue 17): configs/infer.yaml as shipped, i.e. the shipped network
// checkpoints/cyclevo_synth.pt, oracle depth (depth.backend: sequence), the scale UKF with its
// default noise, pose graph and map, on a short synthetic sequence whose light changes (slow
// gain drift and auto-exposure-like jumps, sim.gain_*). Not oracle poses with white noise.
#include <gtest/gtest.h>
#include <torch/torch.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

#include "bodyslam/core/config.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/loop/frame_loop.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {
namespace fs = std::filesystem;

// 60 frames at 160x128 (fx 90: the field of view of the default 320x256 / fx 180 camera, at a
// quarter of the rendering time), seed 63 (never used for tuning anything), motion unlike the
// seed the old constants were calibrated on (5 mm per frame, twice sim.speed's default), the
// light gain drifting (sim.gain_drift 0.3) and jumping twice (sim.gain_jumps 2).
fs::path LightingChangeSequence() {
  const fs::path dir = fs::path(BODYSLAM_BINARY_DIR) / "test_data" / "default_pipeline_gain_s63";
  if (fs::exists(dir / "intrinsics.yaml")) return dir;
  sim::SynthOptions o;
  o.frames = 60;
  o.width = 160;
  o.height = 128;
  o.fx = o.fy = 90;
  o.seed = 63;
  o.speed = 0.005;
  o.gain_drift = 0.3;
  o.gain_jumps = 2;
  const fs::path tmp = dir.string() + ".tmp." + std::to_string(::getpid());
  sim::RenderSynthetic(o, tmp);
  std::error_code ec;
  fs::rename(tmp, dir, ec);  // another process may have won the race: fine
  if (ec) fs::remove_all(tmp);
  return dir;
}

InferOptions DefaultOptions() {
  InferOptions o = LoadOptions<InferOptions>(
      ConfigSource::FromFile(bodyslam::testing::SourceDir() / "configs" / "infer.yaml"));
  o.output.write_depth = false;
  o.map.preview_width = 0;
  o.runtime.threads = 2;
  return o;
}

double SimAte(const io::Sequence& seq, const io::Trajectory& est) {
  eval::TrajectoryEvalOptions eo;
  eo.align = eval::Alignment::kSim3;
  return eval::EvaluateTrajectory(seq.groundtruth(), est, eo).ate_stats.rmse;
}

// The fused loop must be at least as good as the better of its inputs alone (CycleVO alone:
// pose-only, Sim3-scaled; the measurement alone: pose.source: feature), within 1.05x, and reach
// issue 17's ATE target of 0.25 % of the path. The pipeline shipped before the dense tracker
// (ORB + PnP measurements, the fixed filter constants calibrated on one seed, no lock-out
// recovery: commit 6b409d5's configs/infer.yaml) must fail the target: the bound tells them apart.
TEST(DefaultPipeline, FusedLoopBeatsEitherInputUnderALightingChangeAndFastMotion) {
  const fs::path seq_dir = LightingChangeSequence();
  const io::Sequence seq = io::Sequence::Open(seq_dir);
  double path = 0;
  for (size_t i = 1; i < seq.size(); ++i)
    path += (seq.groundtruth()[i].world_from_cam.translation() -
             seq.groundtruth()[i - 1].world_from_cam.translation())
                .norm();

  const InferOptions fused = DefaultOptions();
  ASSERT_EQ(fused.pose.source, PoseSourceKind::kCycleVo);
  ASSERT_EQ(fused.depth.backend, depth::Backend::kSequence);
  const InferSummary s_fused = RunInfer(fused, seq_dir, bodyslam::testing::TempDir("fused"));
  InferOptions feature = DefaultOptions();
  feature.pose.source = PoseSourceKind::kFeature;
  feature.map.enabled = false;
  const InferSummary s_feature = RunInfer(feature, seq_dir, bodyslam::testing::TempDir("feature"));
  InferOptions cyclevo = DefaultOptions();
  cyclevo.depth.backend = depth::Backend::kNone;
  cyclevo.map.enabled = false;
  const InferSummary s_cyclevo = RunInfer(cyclevo, seq_dir, bodyslam::testing::TempDir("cyclevo"));

  // The pipeline as it was: ORB + PnP, fixed constants calibrated on one seed, no lock-out
  // recovery.
  InferOptions old = DefaultOptions();
  old.map.enabled = false;
  old.scale.method = ScaleMethod::kOrb;
  old.ukf.noise = NoiseMode::kFixed;
  old.ukf.rotation_sigma_deg = 0.73;
  old.ukf.translation_sigma_rel = 0.0;
  old.ukf.translation_sigma_abs = 0.00028;
  old.ukf.measurement_sigma = 0.00035;
  old.ukf.measurement_rotation_sigma_deg = 0.37;
  old.ukf.max_rejections = 0;
  const InferSummary s_old = RunInfer(old, seq_dir, bodyslam::testing::TempDir("old"));

  const double ate_fused = SimAte(seq, s_fused.trajectory);
  const double ate_old = SimAte(seq, s_old.trajectory);
  const double ate_feature = SimAte(seq, s_feature.trajectory);
  const double ate_cyclevo = SimAte(seq, s_cyclevo.trajectory);
  std::printf(
      "path %.1f mm, %d/%d measurements; Sim3 ATE: default loop %.3f mm (%.2f%% of path), "
      "feature odometry alone %.3f mm, CycleVO alone %.3f mm; ratio %.3f; the old fixed filter "
      "%.3f mm (%.2f%% of path)\n",
      path * 1e3, s_fused.measurements, s_fused.frames - 1, ate_fused * 1e3, 100 * ate_fused / path,
      ate_feature * 1e3, ate_cyclevo * 1e3, ate_fused / std::min(ate_feature, ate_cyclevo),
      ate_old * 1e3, 100 * ate_old / path);
  // The dense tracker measures every pair (ORB + PnP: a third of them, fast motion and
  // changing light).
  EXPECT_EQ(s_fused.measurements, s_fused.frames - 1);
  // Measured (2026-12-18, the dense tracker): default loop 0.039 mm (0.013 % of the path), the
  // tracker alone 1.153 mm (its first pair, 5 mm from identity with no motion to start from and
  // no PnP pose, lands in a wrong minimum; in the loop the network's step starts it), CycleVO
  // alone 4.230 mm; the old pipeline 5.123 mm (1.7 %).
  EXPECT_LT(ate_fused, 1.05 * std::min(ate_feature, ate_cyclevo));
  EXPECT_LT(ate_fused, 0.0025 * path);
  EXPECT_GT(ate_old, 0.0025 * path);
  EXPECT_GT(s_fused.mesh_triangles, 0u);
}

}  // namespace
}  // namespace bodyslam::slam
