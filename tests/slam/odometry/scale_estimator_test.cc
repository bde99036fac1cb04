// The scale source on a synthetic pseudo-RGB-D pair with a known relative pose.
#include "bodyslam/slam/odometry/scale_estimator.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "bodyslam/core/config.h"
#include "bodyslam/geometry/rotation.h"
#include "test_scene.h"

namespace bodyslam::slam {
namespace {

using geometry::Pose3;

// A colon-scale motion (DESIGN.md "Scene scale"): 3.4 mm and 2.5 degrees.
Pose3 TruePrevFromCur() {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();
  return geometry::MakePose(geometry::ExpSO3(axis * 2.5 * M_PI / 180.0),
                            Eigen::Vector3d(2.0e-3, -1.0e-3, 2.5e-3));
}

struct Pair {
  testing::SceneView prev, cur;
};

const Pair& TexturedPair() {
  static const Pair pair = [] {
    const testing::TexturedSurface surface(42);
    const io::Intrinsics in = testing::SceneIntrinsics();
    return Pair{surface.Render(Pose3::Identity(), in, 1.0),
                surface.Render(TruePrevFromCur(), in, 1.0)};
  }();
  return pair;
}

void ExpectCloseToTruth(const ScaleResult& r, const std::string& method) {
  ASSERT_TRUE(r.measurement) << method << ": " << r.reason;
  EXPECT_TRUE(r.reason.empty());
  const Pose3 truth = TruePrevFromCur();
  const Pose3& est = r.measurement->prev_from_cur;
  const double t_err = (est.translation() - truth.translation()).norm();
  const double rel = t_err / truth.translation().norm();
  const double r_err_deg =
      geometry::RotationAngleBetween(est.linear(), truth.linear()) * 180.0 / M_PI;
  std::printf(
      "[ %s ] translation error %.4f mm (%.2f%%), rotation error %.4f deg, inliers %d / %d "
      "candidates, rmse %.3f px, %.1f ms\n",
      method.c_str(), t_err * 1e3, 100 * rel, r_err_deg, r.quality.inliers, r.quality.candidates,
      r.quality.rmse_px, r.seconds * 1e3);
  EXPECT_LT(rel, 0.03) << method;
  EXPECT_LT(r_err_deg, 0.2) << method;
  // The two poses are inverses of each other.
  EXPECT_LT((r.measurement->cur_from_prev * est).matrix().isIdentity(1e-9) ? 0 : 1, 1);
  EXPECT_GT(r.quality.inliers, 0);
}

TEST(ScaleEstimator, RecoversKnownMotionWithOrb) {
  ScaleEstimatorOptions o;
  o.method = ScaleMethod::kOrb;
  const ScaleEstimator est(o, testing::SceneIntrinsics());
  const Pair& p = TexturedPair();
  const ScaleResult r = est.Estimate(p.prev.bgr, p.prev.depth, p.cur.bgr, p.cur.depth);
  ExpectCloseToTruth(r, "orb");
  EXPECT_GE(r.quality.inliers, o.pnp.min_inliers);
  EXPECT_LT(r.quality.rmse_px, o.pnp.reprojection_px);
}

TEST(ScaleEstimator, RecoversKnownMotionWithSift) {
  ScaleEstimatorOptions o;
  o.method = ScaleMethod::kSift;
  const ScaleEstimator est(o, testing::SceneIntrinsics());
  const Pair& p = TexturedPair();
  ExpectCloseToTruth(est.Estimate(p.prev.bgr, p.prev.depth, p.cur.bgr, p.cur.depth), "sift");
}

TEST(ScaleEstimator, RecoversKnownMotionWithRgbdOdometry) {
  for (const std::string variant : {"rgbd", "rgbd_icp"}) {
    ScaleEstimatorOptions o;
    o.method = ScaleMethod::kRgbd;
    o.rgbd.variant = ValueOf(variant, kRgbdVariantNames, "variant");
    const ScaleEstimator est(o, testing::SceneIntrinsics());
    const Pair& p = TexturedPair();
    ExpectCloseToTruth(est.Estimate(p.prev.bgr, p.prev.depth, p.cur.bgr, p.cur.depth),
                       "rgbd/" + variant);
  }
}

TEST(ScaleEstimator, PreparedFramesGiveTheSameAnswer) {
  ScaleEstimatorOptions o;
  const ScaleEstimator est(o, testing::SceneIntrinsics());
  const Pair& p = TexturedPair();
  const PreparedFrame prev = est.Prepare(p.prev.bgr, p.prev.depth);
  const PreparedFrame cur = est.Prepare(p.cur.bgr, p.cur.depth);
  EXPECT_GT(prev.points_with_depth, 100);
  EXPECT_NEAR(prev.valid_depth_fraction, 1.0, 1e-9);
  const ScaleResult a = est.Estimate(prev, cur);
  const ScaleResult b = est.Estimate(p.prev.bgr, p.prev.depth, p.cur.bgr, p.cur.depth);
  ASSERT_TRUE(a.measurement && b.measurement);
  EXPECT_LT((a.measurement->prev_from_cur.matrix() - b.measurement->prev_from_cur.matrix()).norm(),
            1e-6);
}

TEST(ScaleEstimator, TexturelessPairGivesNoMeasurementWithReason) {
  const testing::TexturedSurface flat(1, /*textured=*/false);
  const io::Intrinsics in = testing::SceneIntrinsics();
  const testing::SceneView a = flat.Render(Pose3::Identity(), in);
  const testing::SceneView b = flat.Render(TruePrevFromCur(), in);
  for (const std::string method : {"orb", "sift", "rgbd"}) {
    ScaleEstimatorOptions o;
    o.method = ValueOf(method, kScaleMethodNames, "method");
    const ScaleEstimator est(o, in);
    const ScaleResult r = est.Estimate(a.bgr, a.depth, b.bgr, b.depth);
    EXPECT_FALSE(r.measurement) << method;
    EXPECT_NE(r.reason.find("texture-less"), std::string::npos) << method << ": " << r.reason;
  }
  // With sensor noise the frame passes the contrast test but has no stable features: still a
  // clean no-measurement, from the matching stage.
  const testing::SceneView an = flat.Render(Pose3::Identity(), in, 3.0);
  const testing::SceneView bn = flat.Render(TruePrevFromCur(), in, 3.0);
  ScaleEstimatorOptions o;
  const ScaleEstimator est(o, in);
  const ScaleResult r = est.Estimate(an.bgr, an.depth, bn.bgr, bn.depth);
  EXPECT_FALSE(r.measurement) << "inliers " << r.quality.inliers;
  EXPECT_FALSE(r.reason.empty());
  std::printf("[ noisy flat pair ] %s\n", r.reason.c_str());
}

TEST(ScaleEstimator, InvalidDepthGivesNoMeasurementWithReason) {
  const Pair& p = TexturedPair();
  const cv::Mat no_depth = cv::Mat::zeros(p.prev.depth.size(), CV_32FC1);
  for (const std::string method : {"orb", "rgbd"}) {
    ScaleEstimatorOptions o;
    o.method = ValueOf(method, kScaleMethodNames, "method");
    const ScaleEstimator est(o, testing::SceneIntrinsics());
    const ScaleResult r = est.Estimate(p.prev.bgr, no_depth, p.cur.bgr, p.cur.depth);
    EXPECT_FALSE(r.measurement) << method;
    EXPECT_NE(r.reason.find("invalid depth"), std::string::npos) << method << ": " << r.reason;
  }
}

TEST(ScaleEstimator, UnrelatedFramesGiveNoMeasurement) {
  // Two different textures: matches are random, PnP finds no consistent pose.
  const io::Intrinsics in = testing::SceneIntrinsics();
  const testing::SceneView a = testing::TexturedSurface(5).Render(Pose3::Identity(), in, 1.0);
  const testing::SceneView b = testing::TexturedSurface(6).Render(Pose3::Identity(), in, 1.0);
  const ScaleEstimator est(ScaleEstimatorOptions{}, in);
  const ScaleResult r = est.Estimate(a.bgr, a.depth, b.bgr, b.depth);
  EXPECT_FALSE(r.measurement) << "inliers " << r.quality.inliers << " of " << r.quality.candidates;
  EXPECT_FALSE(r.reason.empty());
}

TEST(ScaleEstimatorOptions, LoadsAndChecks) {
  const auto o = LoadOptions<ScaleEstimatorOptions>(
      ConfigSource::FromString("method: sift\npnp:\n  min_inliers: 30\nrgbd:\n  variant: icp\n"));
  EXPECT_EQ(o.method, ScaleMethod::kSift);
  EXPECT_EQ(o.pnp.min_inliers, 30);
  EXPECT_EQ(o.rgbd.variant, RgbdVariant::kIcp);
  try {
    LoadOptions<ScaleEstimatorOptions>(ConfigSource::FromString("pnp:\n  min_inliers: 2\n"));
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "pnp.min_inliers");
  }
  EXPECT_THROW(LoadOptions<ScaleEstimatorOptions>(ConfigSource::FromString("method: lk\n")),
               ConfigError);
}

}  // namespace
}  // namespace bodyslam::slam
