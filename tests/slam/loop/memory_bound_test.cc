// Bounded memory of `bodyslam infer` with the map (issue 8, point 5): on a sequence that sweeps the
// same tube back and forth several times, what the loop keeps must be bounded by the scene, not by
// the number of frames: TSDF blocks, frames kept for re-integration (map.reintegrate_keep), loop
// candidates (graph.loops.store_closed), frames held waiting for the scale (scale_wait_frames);
// and every loop edge must join frames that really are close (ground truth).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>

#include "bodyslam/core/file_util.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/loop/frame_loop.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {
namespace fs = std::filesystem;

// Renders once per build tree (atomic rename, as loop_closure_test.cc does).
fs::path Rendered(const sim::SynthOptions& o, const std::string& name) {
  const fs::path dir = fs::path(BODYSLAM_BINARY_DIR) / "test_data" / name;
  if (!fs::exists(dir / "intrinsics.yaml")) {
    const fs::path tmp = dir.string() + ".tmp." + std::to_string(::getpid());
    sim::RenderSynthetic(o, tmp);
    std::error_code ec;
    fs::rename(tmp, dir, ec);
    if (ec) fs::remove_all(tmp);
  }
  return dir;
}

// `frames` frames of `src` in ping-pong order (0..r-1, r-2..1, 0, ...) as hard links, with the
// ground truth to match (as scripts/memory_check.sh builds its long sequences).
fs::path PingPong(const fs::path& src, size_t frames, const fs::path& dst) {
  const io::Sequence seq = io::Sequence::Open(src);
  const size_t r = seq.size(), period = 2 * r - 2;
  fs::create_directories(dst / "rgb");
  fs::create_directories(dst / "depth");
  io::Trajectory gt;
  const double dt = seq.Timestamp(1) - seq.Timestamp(0);
  for (size_t i = 0; i < frames; ++i) {
    const size_t k = i % period < r ? i % period : period - i % period;
    char name[32];
    std::snprintf(name, sizeof(name), "%06zu.png", i);
    char src_name[32];
    std::snprintf(src_name, sizeof(src_name), "%06zu.png", k);
    fs::create_hard_link(src / "rgb" / src_name, dst / "rgb" / name);
    fs::create_hard_link(src / "depth" / src_name, dst / "depth" / name);
    gt.push_back({static_cast<double>(i) * dt, seq.groundtruth()[k].world_from_cam});
  }
  io::WriteTumTrajectory(dst / "groundtruth.txt", gt);
  io::Intrinsics intr = seq.intrinsics();
  intr.num_frames = static_cast<int>(frames);
  io::WriteIntrinsics(dst / "intrinsics.yaml", intr);
  return dst;
}

InferOptions MappedOracle() {
  InferOptions o;
  o.pose.source = PoseSourceKind::kGroundTruth;
  o.pose.groundtruth_scale = 10.0;
  o.pose.groundtruth_length_noise = 0.1;
  o.pose.groundtruth_direction_noise_deg = 2.0;
  o.pose.groundtruth_rotation_noise_deg = 0.5;
  o.pose.groundtruth_seed = 4;
  o.depth.backend = depth::Backend::kSequence;
  o.graph.odometry_rotation_sigma_deg = 0.5;
  o.map.preview_width = 0;
  o.map.tsdf.voxel_size = 0.002;
  o.output.write_depth = false;
  o.output.write_cloud = false;
  o.runtime.threads = 2;
  return o;
}

TEST(BoundedMemory, BackAndForthSweepsKeepTheLoopsStateBoundedByTheScene) {
  sim::SynthOptions so;
  so.frames = 40;
  so.width = 128;
  so.height = 96;
  so.fx = so.fy = 72;
  so.seed = 8;
  so.path = sim::SynthPath::kBackAndForth;
  const fs::path one = Rendered(so, "memory_back_and_forth_s8");
  const fs::path dir = bodyslam::testing::TempDir("memory_bound");
  constexpr size_t kSweeps = 5;  // 5 x 40 frames: the tube swept out and back five times
  const fs::path many = PingPong(one, kSweeps * 39 + 1, dir / "pingpong");

  InferOptions o = MappedOracle();
  o.map.reintegrate_keep = 12;
  const InferSummary a = RunInfer(o, one, dir / "one");
  const InferSummary b = RunInfer(o, many, dir / "many");
  std::printf(
      "[memory] one sweep (%d frames): %zu blocks, %d keyframes, %zu loop candidates, "
      "%d loop edges, %zu kept frames; %zu sweeps (%d frames): %zu blocks, %d keyframes, "
      "%zu loop candidates, %d loop edges, %zu kept frames (peak %zu), %d re-integrations\n",
      a.frames, a.tsdf_blocks, a.keyframes, a.loop_candidates, a.loop_edges, a.stored_frames,
      kSweeps, b.frames, b.tsdf_blocks, b.keyframes, b.loop_candidates, b.loop_edges,
      b.stored_frames, b.peak_stored_frames, b.reintegrations);
  ASSERT_EQ(b.frames, static_cast<int>(kSweeps * 39 + 1));
  EXPECT_GT(b.keyframes, 3 * a.keyframes);  // keyframes keep coming on every sweep ...
  // ... but the map covers the same tube,
  EXPECT_GT(a.tsdf_blocks, 100u);
  EXPECT_LT(static_cast<double>(b.tsdf_blocks), 1.3 * static_cast<double>(a.tsdf_blocks));
  // the frames kept for re-integration are capped,
  EXPECT_LE(b.peak_stored_frames, 12u);
  EXPECT_GT(b.reintegrations, 0);
  // the loop candidates leave out the keyframes that closed a loop (their place is stored;
  // measured 2026-12-12: 50 of 91 keyframes stored, 19 in the single sweep; a revisit keyframe
  // that finds no loop is still stored),
  EXPECT_LT(static_cast<double>(b.loop_candidates), 0.7 * static_cast<double>(b.keyframes));
  EXPECT_LT(static_cast<double>(b.loop_candidates), 3.5 * static_cast<double>(a.keyframes));
  // and every loop edge joins frames taken close together.
  const io::Sequence seq = io::Sequence::Open(many);
  EXPECT_GE(b.loop_edges, 10);
  ASSERT_EQ(b.loop_frames.size(), static_cast<size_t>(b.loop_edges));
  for (const auto& [j, k] : b.loop_frames) {
    const double apart = (seq.groundtruth()[k].world_from_cam.translation() -
                          seq.groundtruth()[j].world_from_cam.translation())
                             .norm();
    EXPECT_LT(apart, 0.01) << "loop frame " << k << " -> " << j << ": " << apart * 1e3
                           << " mm apart";
  }
  // The drift stays small over the five sweeps (Sim3 ATE against the ground truth).
  eval::TrajectoryEvalOptions eo;
  eo.align = eval::Alignment::kSim3;
  const double ate = eval::EvaluateTrajectory(seq.groundtruth(), b.trajectory, eo).ate_stats.rmse;
  std::printf("[memory] %zu sweeps: Sim3 ATE %.3f mm\n", kSweeps, ate * 1e3);
  EXPECT_LT(ate, 0.003);
}

TEST(BoundedMemory, FramesWaitingForTheScaleAreCapped) {
  // 64x48: ORB finds (almost) nothing, so no scale measurement ever comes.
  sim::SynthOptions so;
  so.frames = 30;
  so.width = 64;
  so.height = 48;
  so.fx = so.fy = 36;
  so.seed = 3;
  const fs::path seq = Rendered(so, "memory_tiny_64x48_s3");
  const fs::path dir = bodyslam::testing::TempDir("scale_wait");
  InferOptions o = MappedOracle();
  o.pose.groundtruth_length_noise = 0;
  o.pose.groundtruth_direction_noise_deg = 0;
  o.pose.groundtruth_rotation_noise_deg = 0;
  o.scale_wait_frames = 8;
  const InferSummary capped = RunInfer(o, seq, dir / "capped");
  EXPECT_EQ(capped.measurements, 0);
  EXPECT_EQ(capped.peak_pending_frames, 8u);
  EXPECT_EQ(capped.trajectory.size(), 30u);
  // Without a scale the poses are not metric: nothing is fused into the map (a map in the pose
  // source's units is what filled gigabytes on a 5000-frame run).
  EXPECT_EQ(capped.tsdf_blocks, 0u);
  EXPECT_GT(capped.frames_not_fused_unscaled, 0u);
  o.scale_wait_frames = 0;  // wait for ever: the whole sequence is held
  const InferSummary unbounded = RunInfer(o, seq, dir / "unbounded");
  EXPECT_EQ(unbounded.peak_pending_frames, 30u);
  // Either way the trajectory is the oracle's times ukf.initial_scale.
  ASSERT_EQ(unbounded.trajectory.size(), 30u);
  for (size_t i = 0; i < 30; ++i)
    EXPECT_LT((capped.trajectory[i].world_from_cam.translation() -
               unbounded.trajectory[i].world_from_cam.translation())
                  .norm(),
              1e-5);
}

}  // namespace
}  // namespace bodyslam::slam
