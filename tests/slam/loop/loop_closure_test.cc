// Loop closure end to end: a back-and-forth flight (sim path: back_and_forth) revisits the places
// of its first half; the frame loop detects the revisits, adds feature-verified loop edges and the
// pose graph removes most of the drift that noisy relative rotations build up.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <regex>
#include <sstream>

#include "bodyslam/core/file_util.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/loop/frame_loop.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {
namespace fs = std::filesystem;

// 64 frames at 160x128 (the 320x256 field of view): 31.5 frames out, 31.5 back, 2.5 mm per frame.
fs::path BackAndForthSequence() {
  sim::SynthOptions o;
  o.frames = 64;
  o.width = 160;
  o.height = 128;
  o.fx = o.fy = 90;
  o.seed = 6;
  o.path = sim::SynthPath::kBackAndForth;
  const fs::path dir = fs::path(BODYSLAM_BINARY_DIR) / "test_data" / "loop_seq_back_and_forth_s6";
  if (!fs::exists(dir / "intrinsics.yaml")) {
    const fs::path tmp = dir.string() + ".tmp." + std::to_string(::getpid());
    sim::RenderSynthetic(o, tmp);
    std::error_code ec;
    fs::rename(tmp, dir, ec);  // another process may have won the race
    if (ec) fs::remove_all(tmp);
  }
  return dir;
}

// Oracle poses whose relative rotations carry 0.5 degrees of noise per frame (what the pose
// graph's odometry edges are told), metric depth from the sequence, translations from the UKF.
InferOptions DriftingOptions(bool loops) {
  InferOptions o;
  o.pose.source = PoseSourceKind::kGroundTruth;
  o.pose.groundtruth_scale = 10.0;
  o.pose.groundtruth_length_noise = 0.1;
  o.pose.groundtruth_direction_noise_deg = 2.0;
  o.pose.groundtruth_rotation_noise_deg = 0.5;
  o.pose.groundtruth_seed = 4;
  o.depth.backend = depth::Backend::kSequence;
  o.map.enabled = false;
  o.output.write_depth = false;
  o.graph.odometry_rotation_sigma_deg = 0.5;
  o.graph.loops.enabled = loops;
  o.runtime.threads = 2;
  return o;
}

TEST(LoopClosureEndToEnd, RevisitsAreDetectedAndThePoseGraphRemovesTheDrift) {
  const fs::path seq_dir = BackAndForthSequence();
  const io::Sequence seq = io::Sequence::Open(seq_dir);
  ASSERT_EQ(seq.size(), 64u);
  const fs::path out_loops = bodyslam::testing::TempDir("with_loops");
  const fs::path out_none = bodyslam::testing::TempDir("without_loops");
  const InferSummary with = RunInfer(DriftingOptions(true), seq_dir, out_loops);
  const InferSummary without = RunInfer(DriftingOptions(false), seq_dir, out_none);

  eval::TrajectoryEvalOptions eo;
  eo.align = eval::Alignment::kSim3;
  const double ate_with =
      eval::EvaluateTrajectory(seq.groundtruth(), with.trajectory, eo).ate_stats.rmse;
  const double ate_without =
      eval::EvaluateTrajectory(seq.groundtruth(), without.trajectory, eo).ate_stats.rmse;
  // The flight ends where it started: the distance between the first and the last estimated
  // position is pure drift (the ground truth's is 0).
  const auto end_gap = [](const io::Trajectory& t) {
    return (t.back().world_from_cam.translation() - t.front().world_from_cam.translation()).norm();
  };
  std::printf(
      "[loop closure] %d loop edges, %d optimisations; Sim3 ATE %.3f mm with loops, "
      "%.3f mm without; start-end gap %.3f mm with, %.3f mm without\n",
      with.loop_edges, with.optimizations, ate_with * 1e3, ate_without * 1e3,
      end_gap(with.trajectory) * 1e3, end_gap(without.trajectory) * 1e3);
  EXPECT_EQ(without.loop_edges, 0);
  EXPECT_GE(with.loop_edges, 3);

  // Every loop edge joins two frames taken at nearly the same place (ground truth): the log says
  // "rgb/NNNNNN.png: loop closure keyframe a (frame k) -> keyframe b (frame j), ...".
  const std::string log = ReadFileToString(out_loops / "log.txt");
  const std::regex line(R"(\(frame (\d+)\) -> keyframe \d+ \(frame (\d+)\))");
  int parsed = 0;
  for (auto it = std::sregex_iterator(log.begin(), log.end(), line); it != std::sregex_iterator();
       ++it, ++parsed) {
    const size_t k = std::stoul((*it)[1]), j = std::stoul((*it)[2]);
    const double apart = (seq.groundtruth()[k].world_from_cam.translation() -
                          seq.groundtruth()[j].world_from_cam.translation())
                             .norm();
    EXPECT_LT(apart, 0.01) << "loop frame " << k << " -> " << j << " are " << apart * 1e3
                           << " mm apart";
    EXPECT_GT(k, j + 8) << "a loop is a revisit, not the previous keyframe";
  }
  EXPECT_EQ(parsed, with.loop_edges);

  // The loop edges must remove at least half of the drift. Measured (2026-12-12): 5 loop edges;
  // Sim3 ATE 0.62 mm with loops vs 2.16 mm without, start-end gap 1.20 mm vs 6.83 mm.
  EXPECT_LT(ate_with, 0.5 * ate_without);
  EXPECT_LT(end_gap(with.trajectory), 0.5 * end_gap(without.trajectory));
}

}  // namespace
}  // namespace bodyslam::slam
