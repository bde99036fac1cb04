// The scale source on frames of `bodyslam synth` (sim::RenderSynthetic): a colon-like tube with
// lighting from the camera, specular highlights, vignetting and sensor noise, exact depth and
// poses.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <vector>

#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/odometry/scale_estimator.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

TEST(ScaleEstimatorSynth, RecoversTheRenderedMotion) {
  sim::SynthOptions so;
  so.frames = 7;
  so.seed = 3;
  const auto dir = bodyslam::testing::TempDir("odometry_synth");
  sim::RenderSynthetic(so, dir);
  const io::Sequence seq = io::Sequence::Open(dir);
  ASSERT_TRUE(seq.has_depth() && seq.has_groundtruth());
  for (const std::string method : {"orb", "sift", "rgbd"}) {
    ScaleEstimatorOptions o;
    o.method = ValueOf(method, kScaleMethodNames, "method");
    const ScaleEstimator est(o, seq.intrinsics());
    std::vector<double> t_rel, r_deg;
    PreparedFrame prev = est.Prepare(seq.Rgb(0), seq.Depth(0));
    for (size_t i = 1; i < seq.size(); ++i) {
      PreparedFrame cur = est.Prepare(seq.Rgb(i), seq.Depth(i));
      const ScaleResult r = est.Estimate(prev, cur);
      const geometry::Pose3 truth = geometry::RelativePose(seq.groundtruth()[i - 1].world_from_cam,
                                                           seq.groundtruth()[i].world_from_cam);
      if (r.measurement) {
        const geometry::Pose3& e = r.measurement->prev_from_cur;
        t_rel.push_back((e.translation() - truth.translation()).norm() /
                        truth.translation().norm());
        r_deg.push_back(geometry::RotationAngleBetween(e.linear(), truth.linear()) * 180 / M_PI);
        std::printf(
            "[ %s %s ] |t| %.2f mm, translation error %.1f%%, rotation error %.3f deg, "
            "%d inliers, rmse %.2f px\n",
            method.c_str(), seq.FrameName(i).c_str(), truth.translation().norm() * 1e3,
            100 * t_rel.back(), r_deg.back(), r.quality.inliers, r.quality.rmse_px);
      } else {
        std::printf("[ %s %s ] no measurement: %s\n", method.c_str(), seq.FrameName(i).c_str(),
                    r.reason.c_str());
      }
      prev = std::move(cur);
    }
    const int pairs = static_cast<int>(seq.size()) - 1;
    EXPECT_GE(static_cast<int>(t_rel.size()), pairs - 1) << method << ": too many failures";
    // Measured medians 2-4% (orb, sift, rgbd); single rgbd pairs reach 33% (the light moves with
    // the camera, breaking brightness constancy). 6% leaves room for renderer changes.
    EXPECT_LT(Median(t_rel), 0.06) << method;
    EXPECT_LT(Median(r_deg), 0.5) << method;
  }
}

}  // namespace
}  // namespace bodyslam::slam
