// `bodyslam infer` end to end on real endoscopic frames: the JHU sinus sample in ../shared
// (35 frames of 1920x1080 in-vivo video with SfM poses; no depth maps, so pose-only mode with the
// shipped CycleVO network). Skipped when ../shared is absent.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "bodyslam/slam/loop/frame_loop.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {
namespace fs = std::filesystem;

TEST(RealFrames, JhuSinusPoseOnlyRunsEndToEndWithSfmAte) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path seq_dir = shared / "data" / "jhu_sinus";
  if (!fs::exists(seq_dir / "intrinsics.yaml")) GTEST_SKIP() << seq_dir << " is absent";
  const fs::path checkpoint = bodyslam::testing::SourceDir() / "checkpoints" / "cyclevo_synth.pt";
  ASSERT_TRUE(fs::exists(checkpoint)) << "the shipped pose network " << checkpoint;

  InferOptions o;
  o.pose.checkpoint = checkpoint;
  o.depth.backend = depth::Backend::kNone;
  o.map.enabled = false;
  o.runtime.threads = 2;
  const fs::path out = bodyslam::testing::TempDir("jhu");
  const InferSummary s = RunInfer(o, seq_dir, out);

  const io::Sequence seq = io::Sequence::Open(seq_dir);
  const io::Trajectory traj = io::ReadTumTrajectory(out / "trajectory.txt");
  ASSERT_EQ(traj.size(), 35u);
  ASSERT_EQ(s.frames, 35);
  EXPECT_TRUE(traj[0].world_from_cam.matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  double path = 0;
  for (size_t i = 0; i < traj.size(); ++i) {
    EXPECT_TRUE(traj[i].world_from_cam.matrix().allFinite()) << "frame " << i;
    EXPECT_DOUBLE_EQ(traj[i].timestamp, seq.Timestamp(i)) << "frame " << i;
    if (i > 0)
      path +=
          (traj[i].world_from_cam.translation() - traj[i - 1].world_from_cam.translation()).norm();
  }
  EXPECT_GT(path, 0) << "the network gave no motion at all";

  // Sim3 ATE against the SfM trajectory (arbitrary scale: only Sim3 is meaningful), every frame
  // associated (the trajectory carries the ground truth's timestamps).
  eval::TrajectoryEvalOptions eo;
  eo.align = eval::Alignment::kSim3;
  const eval::TrajectoryEvalResult r = eval::EvaluateTrajectory(seq.groundtruth(), traj, eo);
  double gt_path = 0;
  for (size_t i = 1; i < seq.size(); ++i)
    gt_path += (seq.groundtruth()[i].world_from_cam.translation() -
                seq.groundtruth()[i - 1].world_from_cam.translation())
                   .norm();
  std::printf(
      "[jhu sinus] CycleVO alone: Sim3 ATE %.4f SfM units (%.1f%% of the SfM path %.3f), "
      "RTE %.4f, RRE %.3f deg, %zu pairs, %.1f fps\n",
      r.ate_stats.rmse, 100 * r.ate_stats.rmse / gt_path, gt_path, r.rte_stats.rmse,
      r.rre_stats.rmse, r.pairs, s.fps);
  RecordProperty("sim3_ate_sfm_units", std::to_string(r.ate_stats.rmse));
  EXPECT_EQ(r.ate_stats.n, 35u);
  EXPECT_TRUE(std::isfinite(r.ate_stats.rmse));
  EXPECT_GT(r.scale, 0);
}

}  // namespace
}  // namespace bodyslam::slam
