// pose.source: feature (the feature odometry alone) and output.write_steps (steps.csv).
#include <gtest/gtest.h>

#include <sstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/loop/frame_loop.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {
namespace fs = std::filesystem;

TEST(FeatureMode, ComposesTheMeasuredPosesAndWritesSteps) {
  sim::SynthOptions so;
  so.frames = 12;
  so.width = 160;
  so.height = 128;
  so.fx = so.fy = 90;
  so.seed = 8;
  const fs::path seq_dir = bodyslam::testing::TempDir("feature_seq");
  sim::RenderSynthetic(so, seq_dir);
  InferOptions o;
  o.pose.source = PoseSourceKind::kFeature;  // no checkpoint needed
  o.depth.backend = depth::Backend::kSequence;
  o.map.enabled = false;
  o.output.write_depth = false;
  o.output.write_steps = true;
  o.runtime.threads = 2;
  const fs::path out = bodyslam::testing::TempDir("feature_out");
  const InferSummary s = RunInfer(o, seq_dir, out);
  ASSERT_EQ(s.frames, 12);
  EXPECT_GT(s.measurements, 8);

  // steps.csv: a header and one row per frame pair; where there is a measurement the step used
  // is the measurement (columns z and rmeas equal t and r).
  std::istringstream csv(ReadFileToString(out / "steps.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line.rfind("frame,u_x,", 0), 0u) << line;
  const io::Trajectory traj = io::ReadTumTrajectory(out / "trajectory.txt");
  const io::Sequence seq = io::Sequence::Open(seq_dir);
  int rows = 0, measured = 0;
  while (std::getline(csv, line)) {
    std::vector<double> v;
    std::istringstream ls(line);
    for (std::string cell; std::getline(ls, cell, ',');) v.push_back(std::stod(cell));
    ASSERT_EQ(v.size(), 24u) << line;
    const size_t k = static_cast<size_t>(v[0]);
    EXPECT_EQ(k, static_cast<size_t>(rows + 1));
    ++rows;
    if (v[7] == 0) continue;
    ++measured;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(v[8 + i], v[16 + i], 1e-8) << "frame " << k;   // z = t
      EXPECT_NEAR(v[11 + i], v[19 + i], 1e-7) << "frame " << k;  // rmeas = r
    }
    // The trajectory composes exactly these steps, and they are close to the truth: ORB + PnP at
    // 160x128 has per-axis errors of ~0.35 mm and ~0.37 deg at nominal quality, ~1.75x that at
    // the typical quality (scripts/slam_eval.sh's noise.json, seed 41), i.e. rms norms of ~1 mm
    // and ~1.1 deg; the bounds are twice those (this seed's largest: 0.86 mm, 1.31 deg).
    const geometry::Pose3 step =
        geometry::RelativePose(traj[k - 1].world_from_cam, traj[k].world_from_cam);
    EXPECT_NEAR(step.translation().x(), v[16], 1e-6);
    const geometry::Pose3 truth = geometry::RelativePose(seq.groundtruth()[k - 1].world_from_cam,
                                                         seq.groundtruth()[k].world_from_cam);
    EXPECT_LT((step.translation() - truth.translation()).norm(), 2e-3) << "frame " << k;
    EXPECT_LT(geometry::RotationDistance(step, truth) * 180 / M_PI, 2.5) << "frame " << k;
  }
  EXPECT_EQ(rows, 11);
  EXPECT_EQ(measured, s.measurements);
}

TEST(FeatureMode, WithoutDepthIsAConfigErrorNamingPoseSource) {
  try {
    LoadOptions<InferOptions>(ConfigSource::FromString(
        "pose: {source: feature}\ndepth: {backend: none}\nmap: {enabled: false}\n"));
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "pose.source");
  }
}

}  // namespace
}  // namespace bodyslam::slam
