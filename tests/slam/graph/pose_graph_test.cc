// The Ceres pose graph: loop correction of drift, the gauge, information weighting, robust loops.
#include "bodyslam/slam/graph/pose_graph.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::slam {
namespace {

using geometry::Pose3;

constexpr int kPoses = 40;
constexpr double kRadius = 0.05;  // metres: 40 steps of ~7.9 mm around a 5 cm circle

std::vector<Pose3> CircleTruth() {
  std::vector<Pose3> poses;
  for (int i = 0; i < kPoses; ++i) {
    const double a = 2 * M_PI * i / kPoses;
    poses.push_back(geometry::MakePose(
        geometry::ExpSO3(Eigen::Vector3d(0, -a, 0)),
        Eigen::Vector3d(kRadius * std::cos(a), 0.002 * std::sin(3 * a), kRadius * std::sin(a))));
  }
  return poses;
}

Matrix6d Information(double t_sigma, double r_sigma_deg) {
  const double r = r_sigma_deg * M_PI / 180.0;
  return InformationFromCovariance(
      StepCovariance(t_sigma * t_sigma * Eigen::Matrix3d::Identity(), r), 0, 0);
}

// Odometry i -> i+1 with drift: every step's error is drawn with the standard deviations its
// information states (0.5 mm per axis, 0.3 degrees per axis), so the errors accumulate as a
// random walk; the initial estimates are their composition from the exact first pose.
struct DriftGraph {
  PoseGraph graph;
  std::vector<Pose3> truth;
};

constexpr double kStepSigmaT = 0.5e-3, kStepSigmaDeg = 0.3;

// With `biased`, every step also turns 0.4 degrees too far and is 3% too long: a systematic
// drift (like a monocular scale drift) that the stated information does not account for.
DriftGraph MakeDriftGraph(uint32_t seed, bool biased = false) {
  DriftGraph g;
  g.truth = CircleTruth();
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  const Matrix6d info = Information(kStepSigmaT, kStepSigmaDeg);
  const double r_sigma = kStepSigmaDeg * M_PI / 180.0;
  Pose3 estimate = g.truth[0];
  g.graph.AddPose(0, estimate);
  for (int i = 0; i + 1 < kPoses; ++i) {
    const Pose3 rel = geometry::RelativePose(g.truth[i], g.truth[i + 1]);
    Eigen::Vector3d w = r_sigma * Eigen::Vector3d(n(rng), n(rng), n(rng));
    Eigen::Vector3d t = rel.translation() + kStepSigmaT * Eigen::Vector3d(n(rng), n(rng), n(rng));
    if (biased) {
      w += Eigen::Vector3d(0.2, 1.0, 0.1).normalized() * 0.4 * M_PI / 180.0;
      t += 0.03 * rel.translation();
    }
    const Pose3 drifted = geometry::MakePose(geometry::ExpSO3(w) * rel.linear(), t);
    estimate = geometry::Orthonormalize(estimate * drifted);
    g.graph.AddPose(i + 1, estimate);
    g.graph.AddEdge({i, i + 1, drifted, info, EdgeKind::kOdometry});
  }
  return g;
}

double PositionRmse(const PoseGraph& graph, const std::vector<Pose3>& truth) {
  double sum = 0;
  for (int i = 0; i < static_cast<int>(truth.size()); ++i)
    sum += (graph.Pose(i).translation() - truth[i].translation()).squaredNorm();
  return std::sqrt(sum / truth.size());
}

TEST(PoseGraph, LoopEdgeCorrectsDrift) {
  double sum_without = 0, sum_with = 0;
  for (const uint32_t seed : {1u, 2u, 3u, 4u}) {
    DriftGraph without = MakeDriftGraph(seed);
    DriftGraph with = MakeDriftGraph(seed);
    const double initial = PositionRmse(without.graph, without.truth);
    const PoseGraphSummary s0 = without.graph.Optimize(PoseGraphOptions{});
    const double rmse_without = PositionRmse(without.graph, without.truth);

    // The revisit: keyframe 0 seen from keyframe 39, measured well (PnP on a revisit).
    const Pose3 loop = geometry::RelativePose(with.truth[kPoses - 1], with.truth[0]);
    with.graph.AddEdge({kPoses - 1, 0, loop, Information(0.2e-3, 0.1), EdgeKind::kLoop});
    const Pose3 first_before = with.graph.Pose(0);
    const PoseGraphSummary s1 = with.graph.Optimize(PoseGraphOptions{});
    const double rmse_with = PositionRmse(with.graph, with.truth);
    std::printf(
        "[ seed %u ] position RMSE: initial %.2f mm, optimised without loop %.2f mm, with "
        "loop %.2f mm (loop chi2 %.1f)\n%s\n",
        seed, initial * 1e3, rmse_without * 1e3, rmse_with * 1e3, s1.loop_chi2.at(0),
        s1.Report().c_str());
    EXPECT_TRUE(s0.usable);
    EXPECT_TRUE(s1.usable);
    EXPECT_EQ(s1.loop_edges, 1);
    EXPECT_EQ(s1.loop_edges_rejected, 0);
    EXPECT_EQ(s1.edges, kPoses);
    EXPECT_LT(s1.final_cost, s1.initial_cost);
    // Odometry alone is self-consistent: optimising changes nothing, the drift stays.
    EXPECT_NEAR(rmse_without, initial, 1e-6);
    EXPECT_LT(rmse_with, 0.8 * rmse_without) << "seed " << seed;
    // The gauge: the first pose is held exactly.
    EXPECT_TRUE(with.graph.Pose(0).matrix().isApprox(first_before.matrix(), 1e-12));
    EXPECT_EQ(s1.gauge_id, 0);
    sum_without += rmse_without;
    sum_with += rmse_with;
  }
  // Over the seeds the loop removes more than half of the drift. (One loop turns a random walk
  // into a bridge pinned at both ends: for a pure position random walk the RMS error falls to
  // sqrt(1/3) = 0.58 of the walk's; the rotation part is corrected better.)
  EXPECT_LT(sum_with, 0.5 * sum_without);
}

TEST(PoseGraph, LoopEdgeCorrectsSystematicDrift) {
  DriftGraph without = MakeDriftGraph(3, /*biased=*/true);
  without.graph.Optimize(PoseGraphOptions{});
  const double rmse_without = PositionRmse(without.graph, without.truth);
  for (const std::string loss : {"cauchy", "none"}) {
    DriftGraph with = MakeDriftGraph(3, /*biased=*/true);
    const Pose3 loop = geometry::RelativePose(with.truth[kPoses - 1], with.truth[0]);
    with.graph.AddEdge({kPoses - 1, 0, loop, Information(0.2e-3, 0.1), EdgeKind::kLoop});
    PoseGraphOptions o;
    o.loop_loss = ValueOf(loss, kLoopLossNames, "loop_loss");
    const PoseGraphSummary s = with.graph.Optimize(o);
    const double rmse_with = PositionRmse(with.graph, with.truth);
    std::printf(
        "[ systematic drift, loop loss %s ] position RMSE without loop %.2f mm, with loop "
        "%.2f mm (loop chi2 %.1f)\n",
        loss.c_str(), rmse_without * 1e3, rmse_with * 1e3, s.loop_chi2.at(0));
    EXPECT_EQ(s.loop_edges_rejected, 0);
    EXPECT_LT(rmse_with, 0.6 * rmse_without) << loss;
  }
}

TEST(PoseGraph, HighInformationEdgeIsKeptMoreExactly) {
  // Two measurements of the same relative pose; with R_a = I fixed the optimum of the translation
  // is the information-weighted mean.
  for (const bool swap : {false, true}) {
    PoseGraph g;
    g.AddPose(0, Pose3::Identity());
    g.AddPose(1, geometry::MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.02, 0, 0)));
    const double w_a = swap ? 1.0 : 1e4, w_b = swap ? 1e4 : 1.0;
    Matrix6d info_a = Matrix6d::Identity() * 1e4, info_b = info_a;
    info_a.topLeftCorner<3, 3>() *= w_a;
    info_b.topLeftCorner<3, 3>() *= w_b;
    const Pose3 ma = geometry::MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.010, 0, 0));
    const Pose3 mb = geometry::MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0.011, 0, 0));
    g.AddEdge({0, 1, ma, info_a, EdgeKind::kOdometry});
    g.AddEdge({0, 1, mb, info_b, EdgeKind::kOdometry});
    const PoseGraphSummary s = g.Optimize(PoseGraphOptions{});
    ASSERT_TRUE(s.usable) << s.Report();
    const double expected = (w_a * 0.010 + w_b * 0.011) / (w_a + w_b);
    EXPECT_NEAR(g.Pose(1).translation().x(), expected, 1e-9) << "swap " << swap;
    EXPECT_NEAR(g.Pose(1).translation().y(), 0.0, 1e-12);
    EXPECT_TRUE(g.Pose(0).matrix().isIdentity(0));
  }
}

// Clean odometry plus one wrong loop (claiming that pose 20, 10 cm away, coincides with pose 0).
PoseGraph WrongLoopGraph(const std::vector<Pose3>& truth) {
  PoseGraph g;
  for (int i = 0; i < kPoses; ++i) g.AddPose(i, truth[i]);
  for (int i = 0; i + 1 < kPoses; ++i)
    g.AddEdge({i, i + 1, geometry::RelativePose(truth[i], truth[i + 1]),
               Information(kStepSigmaT, kStepSigmaDeg), EdgeKind::kOdometry});
  g.AddEdge({20, 0, Pose3::Identity(), Information(0.2e-3, 0.1), EdgeKind::kLoop});
  return g;
}

TEST(PoseGraph, GateRejectsALoopInconsistentWithOdometry) {
  const std::vector<Pose3> truth = CircleTruth();
  PoseGraph g = WrongLoopGraph(truth);
  const PoseGraphSummary s = g.Optimize(PoseGraphOptions{});
  std::printf("[ wrong loop ] chi2 against the odometry chain %.1f\n", s.loop_chi2.at(0));
  EXPECT_EQ(s.loop_edges_rejected, 1);
  EXPECT_GT(s.loop_chi2.at(0), PoseGraphOptions{}.loop_gate_chi2);
  EXPECT_LT(PositionRmse(g, truth), 1e-9);
}

TEST(PoseGraph, RobustLossLimitsAWrongLoop) {
  const std::vector<Pose3> truth = CircleTruth();
  double rmse[2];
  for (int robust = 0; robust < 2; ++robust) {
    PoseGraph g = WrongLoopGraph(truth);
    PoseGraphOptions o;
    o.loop_gate_chi2 = 0;   // no gate: only the loss protects the trajectory
    o.loop_loss_scale = 1;  // Cauchy beyond one standard deviation of the allowed discrepancy
    o.loop_loss = robust ? LoopLoss::kCauchy : LoopLoss::kNone;
    const PoseGraphSummary s = g.Optimize(o);
    ASSERT_TRUE(s.usable);
    EXPECT_EQ(s.loop_edges_rejected, 0);
    rmse[robust] = PositionRmse(g, truth);
  }
  std::printf(
      "[ wrong loop, no gate ] position RMSE without robust loss %.2f mm, with Cauchy "
      "%.2f mm\n",
      rmse[0] * 1e3, rmse[1] * 1e3);
  EXPECT_GT(rmse[0], 0.02);  // the plain loss folds the circle
  EXPECT_LT(rmse[1], 0.25 * rmse[0]);
}

TEST(PoseGraph, GaugeIsTheFirstPoseWithAnEdge) {
  PoseGraph g;
  const Pose3 p1 = geometry::MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(1, 2, 3));
  g.AddPose(0, Pose3::Identity());  // no edge: not part of the problem
  g.AddPose(1, p1);
  g.AddPose(2, Pose3::Identity());
  const Pose3 m =
      geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(0, 0.1, 0)), Eigen::Vector3d(0.01, 0, 0));
  g.AddEdge({1, 2, m, Matrix6d::Identity() * 1e4, EdgeKind::kOdometry});
  const PoseGraphSummary s = g.Optimize(PoseGraphOptions{});
  EXPECT_EQ(s.gauge_id, 1);
  EXPECT_TRUE(g.Pose(1).isApprox(p1, 1e-12));
  EXPECT_TRUE(g.Pose(2).isApprox(p1 * m, 1e-8));
}

TEST(PoseGraph, RejectsBadInput) {
  PoseGraph g;
  g.AddPose(0, Pose3::Identity());
  g.AddPose(1, Pose3::Identity());
  EXPECT_THROW(g.AddPose(1, Pose3::Identity()), Error);
  EXPECT_THROW(g.AddEdge({0, 2, Pose3::Identity(), Matrix6d::Identity(), EdgeKind::kOdometry}),
               Error);
  EXPECT_THROW(g.AddEdge({1, 1, Pose3::Identity(), Matrix6d::Identity(), EdgeKind::kOdometry}),
               Error);
  Matrix6d negative = Matrix6d::Identity();
  negative(2, 2) = -1;
  EXPECT_THROW(g.AddEdge({0, 1, Pose3::Identity(), negative, EdgeKind::kOdometry}), Error);
  EXPECT_THROW(g.Pose(7), Error);
  // No edges: nothing to optimise.
  EXPECT_TRUE(g.Optimize(PoseGraphOptions{}).usable);
  PoseGraphOptions bad;
  bad.max_iterations = 0;
  EXPECT_THROW(g.Optimize(bad), ConfigError);
  EXPECT_THROW(LoadOptions<PoseGraphOptions>(ConfigSource::FromString("loop_loss: tukey\n")),
               ConfigError);
}

TEST(EdgeCovariance, ChainedCovarianceMatchesMonteCarlo) {
  const Pose3 s1 = geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(0.1, 0.3, -0.2)),
                                      Eigen::Vector3d(0.003, -0.001, 0.002));
  const Pose3 s2 = geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(-0.2, 0.1, 0.4)),
                                      Eigen::Vector3d(0.001, 0.004, 0.001));
  Eigen::Matrix3d c1;
  c1 << 4, 1, 0, 1, 2, 0.5, 0, 0.5, 3;
  c1 *= 1e-8;
  const Matrix6d cov1 = StepCovariance(c1, 0.01);
  const Matrix6d cov2 = StepCovariance(2e-8 * Eigen::Matrix3d::Identity(), 0.02);
  EdgeCovarianceAccumulator acc;
  acc.Add(s1, cov1);
  acc.Add(s2, cov2);
  EXPECT_EQ(acc.steps(), 2);
  EXPECT_TRUE(acc.kf_from_cur().isApprox(s1 * s2, 1e-12));

  // Samples in the convention of edge_covariance.h: p = p_true + dp, R = Exp(dtheta) R_true.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0, 1);
  const auto sample = [&](const Pose3& t, const Matrix6d& cov) {
    const Eigen::LLT<Matrix6d> llt(cov);
    Eigen::Matrix<double, 6, 1> z;
    for (int i = 0; i < 6; ++i) z(i) = n(rng);
    const Eigen::Matrix<double, 6, 1> d = llt.matrixL() * z;
    return geometry::MakePose(geometry::ExpSO3(d.tail<3>()) * t.linear(),
                              t.translation() + d.head<3>());
  };
  const Pose3 truth = s1 * s2;
  constexpr int kSamples = 40000;
  Matrix6d mc = Matrix6d::Zero();
  for (int k = 0; k < kSamples; ++k) {
    const Pose3 e = sample(s1, cov1) * sample(s2, cov2);
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = e.translation() - truth.translation();
    d.tail<3>() = geometry::LogSO3(e.linear() * truth.linear().transpose());
    mc += d * d.transpose();
  }
  mc /= kSamples;
  EXPECT_LT((mc - acc.covariance()).norm(), 0.05 * acc.covariance().norm())
      << "Monte Carlo\n"
      << mc << "\nfirst order\n"
      << acc.covariance();
}

}  // namespace
}  // namespace bodyslam::slam

namespace bodyslam::slam {
namespace {

// A chain of poses along x with odometry edges that all say "1 m further, and 0.1 rad about z":
// the initial poses (straight, no rotation) disagree with every edge.
PoseGraph BentChain(int n) {
  PoseGraph graph;
  for (int i = 0; i < n; ++i)
    graph.AddPose(i, geometry::MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(i, 0, 0)));
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  for (int i = 0; i + 1 < n; ++i) {
    PoseGraphEdge e;
    e.from = i;
    e.to = i + 1;
    e.from_from_to = geometry::MakePose(R, Eigen::Vector3d(1, 0, 0));
    graph.AddEdge(e);
  }
  return graph;
}

TEST(PoseGraphWindow, OnlyTheNewestPosesMoveAndTheOldOnesAreTheGauge) {
  PoseGraph graph = BentChain(30);
  const std::map<int, geometry::Pose3> before = graph.Poses();
  PoseGraphOptions o;
  o.window = 8;
  const PoseGraphSummary s = graph.Optimize(o, OptimizeScope::kWindow);
  ASSERT_TRUE(s.usable);
  EXPECT_EQ(s.first_free_id, 22);
  EXPECT_EQ(s.free_poses, 8);
  EXPECT_EQ(s.gauge_id, 21);  // the only older pose with an edge into the window
  const std::map<int, geometry::Pose3> after = graph.Poses();
  for (int i = 0; i < 22; ++i)
    EXPECT_TRUE(after.at(i).isApprox(before.at(i), 0)) << "pose " << i << " moved";
  // The window follows its edges from the held pose 21: pose 22 is 0.1 rad further round.
  const geometry::Pose3 rel = geometry::InversePose(after.at(21)) * after.at(22);
  EXPECT_NEAR(Eigen::AngleAxisd(rel.linear()).angle(), 0.1, 1e-6);
  EXPECT_NEAR(Eigen::AngleAxisd(after.at(29).linear()).angle(), 0.8, 1e-6);
  // The whole graph: every pose but the first moves (the edges are consistent, so it bends the
  // chain exactly).
  PoseGraph whole = BentChain(30);
  const PoseGraphSummary w = whole.Optimize(o, OptimizeScope::kWholeGraph);
  EXPECT_EQ(w.first_free_id, 0);
  EXPECT_EQ(w.free_poses, 29);
  EXPECT_NEAR(Eigen::AngleAxisd(whole.Poses().at(29).linear()).angle(), 2.9, 1e-6);
}

TEST(PoseGraphWindow, ZeroWindowIsTheWholeGraph) {
  PoseGraph a = BentChain(12), b = BentChain(12);
  PoseGraphOptions o;
  o.window = 0;
  a.Optimize(o, OptimizeScope::kWindow);
  b.Optimize(o, OptimizeScope::kWholeGraph);
  for (int i = 0; i < 12; ++i) EXPECT_TRUE(a.Pose(i).isApprox(b.Pose(i), 0)) << i;
  o.window = -1;
  EXPECT_THROW(a.Optimize(o), ConfigError);
}

}  // namespace
}  // namespace bodyslam::slam
