// Odometry edges weighted by the scale filter's covariance: a loop correction goes where the
// filter was unsure (prediction-only frames), not where it had measurements.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/filter/scale_filter.h"
#include "bodyslam/slam/graph/edge_covariance.h"
#include "bodyslam/slam/graph/pose_graph.h"

namespace bodyslam::slam {
namespace {

using geometry::Pose3;

TEST(UkfInformation, LoopCorrectionGoesToPredictionOnlyFrames) {
  constexpr int kFrames = 40;
  constexpr double kRadius = 0.02;  // 40 steps of ~3.1 mm around a 2 cm circle
  std::vector<Pose3> truth;
  for (int i = 0; i < kFrames; ++i) {
    const double a = 2 * M_PI * i / kFrames;
    truth.push_back(
        geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(0, -a, 0)),
                           Eigen::Vector3d(kRadius * std::cos(a), 0, kRadius * std::sin(a))));
  }
  // The filter: CycleVO-like input u (network units, exact direction), a measurement on every
  // frame but 10..17. Its covariance is small with a measurement, large without.
  UkfOptions uo;
  // Fixed noise: the measurements here are exact, and the adaptive estimates would (rightly)
  // find both inputs noise-free; this test is about the graph using the filter's covariance.
  uo.noise = NoiseMode::kFixed;
  uo.measurement_sigma = 0.3e-3;
  ScaleFilter filter(uo);
  std::vector<Eigen::Matrix3d> cov;
  std::vector<Pose3> rel;
  for (int i = 0; i + 1 < kFrames; ++i) {
    rel.push_back(geometry::RelativePose(truth[i], truth[i + 1]));
    const Eigen::Vector3d t = rel.back().translation();
    const bool measured = i < 10 || i > 17;
    const ScaleFilterResult r = filter.Step(
        t / 0.004, measured ? std::optional<Measurement>(Measurement{t, 100, 1, 1}) : std::nullopt);
    cov.push_back(r.covariance);
  }
  ASSERT_GT(cov[12].trace(), 3 * cov[5].trace());

  // Odometry as the frame loop would have it: the prediction-only frames 10..17 got the scale
  // wrong by 20% (their translation is 1.2x too long); the others are exact.
  const double rot_sigma = 0.2 * M_PI / 180.0;
  double rmse[2];
  for (int weighted = 0; weighted < 2; ++weighted) {
    PoseGraph g;
    Pose3 estimate = truth[0];
    g.AddPose(0, estimate);
    for (int i = 0; i + 1 < kFrames; ++i) {
      Pose3 m = rel[i];
      if (i >= 10 && i <= 17) m.translation() *= 1.2;
      estimate = estimate * m;
      g.AddPose(i + 1, estimate);
      EdgeCovarianceAccumulator acc;  // one frame per keyframe here
      acc.Add(m, StepCovariance(weighted ? cov[i] : cov[0], rot_sigma));
      g.AddEdge({i, i + 1, m, InformationFromCovariance(acc.covariance()), EdgeKind::kOdometry});
    }
    Matrix6d loop_info = InformationFromCovariance(
        StepCovariance(0.1e-3 * 0.1e-3 * Eigen::Matrix3d::Identity(), 0.1 * M_PI / 180));
    g.AddEdge({kFrames - 1, 0, geometry::RelativePose(truth[kFrames - 1], truth[0]), loop_info,
               EdgeKind::kLoop});
    const PoseGraphSummary s = g.Optimize(PoseGraphOptions{});
    ASSERT_TRUE(s.usable) << s.Report();
    ASSERT_EQ(s.loop_edges_rejected, 0) << "chi2 " << s.loop_chi2.at(0);
    double sum = 0;
    for (int i = 0; i < kFrames; ++i)
      sum += (g.Pose(i).translation() - truth[i].translation()).squaredNorm();
    rmse[weighted] = std::sqrt(sum / kFrames);
  }
  std::printf(
      "[ UKF information ] position RMSE after the loop: uniform information %.3f mm, "
      "UKF-covariance information %.3f mm\n",
      rmse[0] * 1e3, rmse[1] * 1e3);
  // Measured: 1.31 mm uniform, 0.73 mm weighted (the filter's covariance is ~5x larger on the
  // prediction-only frames; the rotations, weighted alike in both, take part of the correction).
  EXPECT_LT(rmse[1], 0.7 * rmse[0]);
}

}  // namespace
}  // namespace bodyslam::slam
