// Unit tests of the trajectory metrics on synthetic trajectories with known answers.
#include "bodyslam/eval/trajectory_metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/eval/error_stats.h"
#include "bodyslam/geometry/pose.h"

namespace bodyslam::eval {
namespace {

io::StampedPose Pose(double t, const Eigen::Vector3d& p,
                     const Eigen::Matrix3d& R = Eigen::Matrix3d::Identity()) {
  io::StampedPose s;
  s.timestamp = t;
  s.world_from_cam = geometry::MakePose(R, p);
  return s;
}

// A curved 3-D path with rotating cameras, 0.1 s apart.
io::Trajectory Helix(int n) {
  io::Trajectory traj;
  for (int i = 0; i < n; ++i) {
    const double a = 0.15 * i;
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(a, Eigen::Vector3d(0.2, 1.0, 0.3).normalized()).toRotationMatrix();
    traj.push_back(Pose(0.1 * i, Eigen::Vector3d(std::cos(a), std::sin(a), 0.05 * i), R));
  }
  return traj;
}

TEST(EvoRotationAngle, MatchesAngleAxis) {
  for (double angle : {0.0, 1e-7, 1e-4, 1e-3, 0.3, 1.5, 3.0, M_PI}) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(angle, Eigen::Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
    EXPECT_NEAR(EvoRotationAngle(R), angle, 1e-12) << angle;
  }
  // Each branch of the quaternion choice (largest diagonal element): half turns about x, y, z.
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Matrix3d R =
        Eigen::AngleAxisd(2.9, Eigen::Vector3d::Unit(axis)).toRotationMatrix();
    EXPECT_NEAR(EvoRotationAngle(R), 2.9, 1e-12);
  }
}

TEST(AssociateTrajectories, NearestWithinMaxDiffLikeEvo) {
  io::Trajectory ref, est;
  for (int i = 0; i < 10; ++i) ref.push_back(Pose(1.0 + 0.1 * i, Eigen::Vector3d::Zero()));
  // Estimate: jittered stamps, pose 3 dropped, pose 7 off by 0.02 s (outside 0.01).
  for (int i : {0, 1, 2, 4, 5, 6, 7, 8, 9}) {
    const double jitter = (i == 7) ? 0.02 : ((i % 2) ? 0.004 : -0.003);
    est.push_back(Pose(1.0 + 0.1 * i + jitter, Eigen::Vector3d::Zero()));
  }
  // est (9 poses) is shorter: each est pose finds its nearest ref pose.
  const auto pairs = AssociateTrajectories(ref, est, 0.01);
  const std::vector<std::pair<size_t, size_t>> expected = {{0, 0}, {1, 1}, {2, 2}, {4, 3},
                                                           {5, 4}, {6, 5}, {8, 7}, {9, 8}};
  EXPECT_EQ(pairs, expected);
  // A time offset of -0.02 s on the estimate makes its pose 7 (stamp + 0.02) coincide with ref 7;
  // with a 1 ms window that is the only match.
  const auto shifted = AssociateTrajectories(ref, est, 0.001, -0.02);
  ASSERT_EQ(shifted.size(), 1u);
  EXPECT_EQ(shifted[0].first, 7u);
  EXPECT_EQ(shifted[0].second, 6u);
  // Nothing within the window is an error.
  EXPECT_THROW(AssociateTrajectories(ref, est, 0.01, 5.0), Error);
}

TEST(AssociateTrajectories, LongerEstimateIsSearchedAndTiesTakeTheFirst) {
  io::Trajectory ref, est;
  ref.push_back(Pose(0.5, Eigen::Vector3d::Zero()));
  ref.push_back(Pose(1.0, Eigen::Vector3d::Zero()));
  for (double t : {0.495, 0.505, 0.9, 1.0, 1.2}) est.push_back(Pose(t, Eigen::Vector3d::Zero()));
  const auto pairs = AssociateTrajectories(ref, est, 0.01);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0].second, 0u);  // 0.495 and 0.505 are equally near (within rounding): first
  EXPECT_EQ(pairs[1].second, 3u);
}

TEST(RpePairs, ByFramesAndByPathLikeEvoFilters) {
  const auto frames = PairsByFrames(10, 3);
  const std::vector<std::pair<size_t, size_t>> expected_frames = {{0, 3}, {3, 6}, {6, 9}};
  EXPECT_EQ(frames, expected_frames);
  io::Trajectory line;
  for (int i = 0; i < 12; ++i) line.push_back(Pose(i, Eigen::Vector3d(i, 0, 0)));
  // Path reaches 2.5 m at index 3 (3 m), then 3 m more at 6 and 9: pairs (3,6), (6,9).
  const auto path = PairsByPath(line, 2.5);
  const std::vector<std::pair<size_t, size_t>> expected_path = {{3, 6}, {6, 9}};
  EXPECT_EQ(path, expected_path);
}

TEST(EvaluateTrajectory, Sim3AlignmentRecoversAKnownSimilarity) {
  const io::Trajectory gt = Helix(40);
  // est = S^-1 (gt): scale 0.5, rotated and shifted; sim3 alignment must undo it exactly.
  geometry::Sim3 s;
  s.scale = 0.5;
  s.rotation =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -0.4, 1).normalized()).toRotationMatrix();
  s.translation = Eigen::Vector3d(3, -1, 2);
  io::Trajectory est;
  for (const auto& p : gt) {
    io::StampedPose q = p;
    q.world_from_cam = s.ApplyToPose(p.world_from_cam);
    est.push_back(q);
  }
  TrajectoryEvalOptions o;
  o.align = Alignment::kSim3;
  const auto r = EvaluateTrajectory(gt, est, o);
  EXPECT_EQ(r.pairs, 40u);
  EXPECT_NEAR(r.scale, 2.0, 1e-12);
  EXPECT_LT(r.ate_stats.max, 1e-12);
  EXPECT_LT(r.ape_rot_stats.max, 1e-9);
  EXPECT_LT(r.rre_stats.max, 1e-9);
  // se3 cannot fix the scale: the error stays large.
  o.align = Alignment::kSe3;
  EXPECT_GT(EvaluateTrajectory(gt, est, o).ate_stats.rmse, 0.1);
}

TEST(EvaluateTrajectory, RpeOfOneBadStepIsHandComputable) {
  // Straight line along x, one step of the estimate 0.1 m too long: with align none, RPE
  // translation is 0.1 for that pair and 0 elsewhere; ATE is 0.1 from that pose on.
  io::Trajectory gt, est;
  for (int i = 0; i < 6; ++i) {
    gt.push_back(Pose(i, Eigen::Vector3d(i, 0, 0)));
    est.push_back(Pose(i, Eigen::Vector3d(i + (i >= 3 ? 0.1 : 0.0), 0, 0)));
  }
  TrajectoryEvalOptions o;
  o.align = Alignment::kNone;
  const auto r = EvaluateTrajectory(gt, est, o);
  ASSERT_EQ(r.rte.size(), 5u);
  for (size_t k = 0; k < 5; ++k) EXPECT_NEAR(r.rte[k], k == 2 ? 0.1 : 0.0, 1e-12) << k;
  EXPECT_NEAR(r.rte_stats.rmse, std::sqrt(0.01 / 5), 1e-12);
  EXPECT_NEAR(r.ate_stats.mean, 0.1 * 3 / 6, 1e-12);
  EXPECT_NEAR(r.ate_stats.median, 0.05, 1e-12);
  // A rotation error of 2 degrees on the last pose: RRE of the last pair and APE rotation.
  est.back().world_from_cam.linear() =
      Eigen::AngleAxisd(2.0 * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto r2 = EvaluateTrajectory(gt, est, o);
  EXPECT_NEAR(r2.rre_deg.back(), 2.0, 1e-9);
  EXPECT_NEAR(r2.ape_rot_stats.max, 2.0, 1e-9);
}

TEST(SnippetAte, ScaledEstimateHasZeroErrorAndTheInverseScale) {
  const io::Trajectory gt = Helix(12);
  io::Trajectory est = gt;
  for (auto& p : est) p.world_from_cam.translation() *= 1.0 / 3.0;
  const SnippetResult s = SnippetAte(gt, est, 5);
  ASSERT_EQ(s.ate.size(), 10u);  // 11 relative poses -> starts 0 .. 9
  for (size_t i = 0; i < s.ate.size(); ++i) {
    EXPECT_LT(s.ate[i], 1e-12);
    EXPECT_NEAR(s.scales[i], 3.0, 1e-9);
    EXPECT_LT(s.re_deg[i], 1e-6);
  }
}

TEST(SnippetAte, ErrorIsRootSumOverPointCountLikeComputeAte) {
  // Three poses on a line, the estimate's last step off sideways by 0.3: one snippet (start 0,
  // two relative poses, 3 points). gt = (0,0,0), (1,0,0), (2,0,0); pred = (0,0,0), (1,0,0),
  // (2,0.3,0); s = sum(g.p)/sum(p.p) = 5 / 5.09; error = sqrt(sum |s p - g|^2) / 3.
  io::Trajectory gt, est;
  for (int i = 0; i < 3; ++i) gt.push_back(Pose(i, Eigen::Vector3d(i, 0, 0)));
  est = gt;
  est[2].world_from_cam.translation() = Eigen::Vector3d(2, 0.3, 0);
  const SnippetResult s = SnippetAte(gt, est, 5);
  ASSERT_EQ(s.ate.size(), 1u);
  const double scale = 5.0 / 5.09;
  const double sq = std::pow(scale - 1, 2) + std::pow(2 * scale - 2, 2) + std::pow(0.3 * scale, 2);
  EXPECT_NEAR(s.scales[0], scale, 1e-12);
  EXPECT_NEAR(s.ate[0], std::sqrt(sq) / 3, 1e-12);
}

TEST(ErrorStats, EvoStatistics) {
  const ErrorStats s = ComputeStats({4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(s.rmse, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));  // population
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_EQ(s.n, 4u);
  EXPECT_DOUBLE_EQ(ComputeStats({5, 1, 3}).median, 3);
  EXPECT_THROW(ComputeStats({}), Error);
  // numpy.quantile([1, 2, 3, 4, 10], [0.25, 0.75]) = [2, 4].
  EXPECT_DOUBLE_EQ(Quantile({10, 1, 3, 2, 4}, 0.25), 2.0);
  EXPECT_DOUBLE_EQ(Quantile({10, 1, 3, 2, 4}, 0.75), 4.0);
  EXPECT_DOUBLE_EQ(Quantile({1, 2}, 0.25), 1.25);
}

TEST(TrajectoryEvalOptions, CheckNamesTheKey) {
  try {
    LoadOptions<TrajectoryEvalOptions>(ConfigSource::FromString("align: affine\n"));
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "align");
  }
  TrajectoryEvalOptions o;
  o.delta = 1.5;  // frames must be integer
  EXPECT_THROW(o.Check(), ConfigError);
}

}  // namespace
}  // namespace bodyslam::eval
