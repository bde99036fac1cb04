// Dense direct alignment (dense_alignment.h) and its frame-to-keyframe tracking in the scale
// estimator (scale.method: dense), on frames with a known relative pose.
#include "bodyslam/slam/odometry/dense_alignment.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/odometry/scale_estimator.h"
#include "test_scene.h"

namespace bodyslam::slam {
namespace {

using geometry::Pose3;

constexpr double kDeg = M_PI / 180.0;

// 3.4 mm and 2.5 degrees, as in scale_estimator_test.cc.
Pose3 TrueRefFromCur() {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, 1.0, 0.2).normalized();
  return geometry::MakePose(geometry::ExpSO3(axis * 2.5 * kDeg),
                            Eigen::Vector3d(2.0e-3, -1.0e-3, 2.5e-3));
}

cv::Mat Gray(const cv::Mat& bgr, double gain = 1.0) {
  cv::Mat gray;
  cv::cvtColor(bgr, gray, cv::COLOR_BGR2GRAY);
  if (gain != 1.0) gray.convertTo(gray, CV_8UC1, gain);
  return gray;
}

struct Errors {
  double t_mm, r_deg;
};

Errors ErrorsOf(const Pose3& cur_from_ref, const Pose3& truth_ref_from_cur) {
  const Pose3 ref_from_cur = geometry::InversePose(cur_from_ref);
  return {
      (ref_from_cur.translation() - truth_ref_from_cur.translation()).norm() * 1e3,
      geometry::RotationAngleBetween(ref_from_cur.linear(), truth_ref_from_cur.linear()) / kDeg};
}

DenseAlignment AlignPair(const DenseAlignmentOptions& o, double cur_gain, bool textured = true) {
  const testing::TexturedSurface surface(42, textured);
  const io::Intrinsics in = testing::SceneIntrinsics();
  const testing::SceneView ref = surface.Render(Pose3::Identity(), in, 1.0);
  const testing::SceneView cur = surface.Render(TrueRefFromCur(), in, 1.0);
  const DensePyramid pr = BuildDensePyramid(Gray(ref.bgr), ref.depth, in, o, 1e-3, 1.0);
  const DensePyramid pc = BuildDensePyramid(Gray(cur.bgr, cur_gain), cur.depth, in, o, 1e-3, 1.0);
  return AlignDense(pr, pc, Pose3::Identity(), o);
}

TEST(DenseAlignment, RecoversAKnownMotionFromIdentity) {
  for (const std::string terms : {"both", "photometric", "geometric"}) {
    DenseAlignmentOptions o;
    o.terms = ValueOf(terms, kDenseTermsNames, "terms");
    const DenseAlignment a = AlignPair(o, 1.0);
    ASSERT_TRUE(a.ok) << terms << ": " << a.reason;
    const Errors e = ErrorsOf(a.cur_from_ref, TrueRefFromCur());
    std::printf(
        "[ %s ] translation error %.4f mm, rotation error %.4f deg, overlap %.3f, "
        "%d iterations\n",
        terms.c_str(), e.t_mm, e.r_deg, a.overlap, a.iterations);
    // ORB + PnP on this pair: ~0.05 mm and ~0.03 deg (scale_estimator_test.cc).
    EXPECT_LT(e.t_mm, 0.02) << terms;
    EXPECT_LT(e.r_deg, 0.01) << terms;
    EXPECT_GT(a.overlap, 0.7);
  }
}

TEST(DenseAlignment, EstimatesTheExposureChange) {
  // The current frame 30 % brighter: the exposure offset a of (D1) is log(1.3) for pixels far
  // above the +1 of log(1 + gray) (the scene's gray levels are mostly 60-200), and the pose
  // stays as accurate as without the change.
  DenseAlignmentOptions o;
  o.terms = DenseTerms::kPhotometric;
  const DenseAlignment a = AlignPair(o, 1.3);
  ASSERT_TRUE(a.ok) << a.reason;
  const Errors e = ErrorsOf(a.cur_from_ref, TrueRefFromCur());
  std::printf("exposure offset %.4f (log 1.3 = %.4f), falloff %.3f, errors %.4f mm %.4f deg\n",
              a.exposure_offset, std::log(1.3), a.falloff, e.t_mm, e.r_deg);
  EXPECT_NEAR(a.exposure_offset, std::log(1.3), 0.03);
  EXPECT_LT(e.t_mm, 0.05);
  EXPECT_LT(e.r_deg, 0.02);
}

TEST(DenseAlignment, GeometryAloneAlignsAnUntexturedSurface) {
  // Uniform albedo: only the shading and the depth carry the motion.
  DenseAlignmentOptions o;
  o.terms = DenseTerms::kGeometric;
  const DenseAlignment a = AlignPair(o, 1.0, /*textured=*/false);
  ASSERT_TRUE(a.ok) << a.reason;
  const Errors e = ErrorsOf(a.cur_from_ref, TrueRefFromCur());
  EXPECT_LT(e.t_mm, 0.05);
  EXPECT_LT(e.r_deg, 0.02);
}

TEST(DenseAlignment, FailsCleanlyWithoutOverlapOrDepth) {
  const testing::TexturedSurface surface(42);
  const io::Intrinsics in = testing::SceneIntrinsics();
  DenseAlignmentOptions o;
  const testing::SceneView ref = surface.Render(Pose3::Identity(), in);
  const DensePyramid pr = BuildDensePyramid(Gray(ref.bgr), ref.depth, in, o, 1e-3, 1.0);
  // A guess that turns the camera away by 90 degrees: nothing of the reference is in view.
  const Pose3 away = geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(0, 90 * kDeg, 0)),
                                        Eigen::Vector3d::Zero());
  const DenseAlignment a = AlignDense(pr, pr, away, o);
  EXPECT_FALSE(a.ok);
  EXPECT_NE(a.reason.find("min_overlap"), std::string::npos) << a.reason;
  const DensePyramid no_depth = BuildDensePyramid(Gray(ref.bgr), cv::Mat(), in, o, 1e-3, 1.0);
  const DenseAlignment b = AlignDense(no_depth, pr, Pose3::Identity(), o);
  EXPECT_FALSE(b.ok);
  EXPECT_NE(b.reason.find("no usable depth"), std::string::npos) << b.reason;
}

TEST(DenseAlignment, ComparePosesPrefersTheTrueMotion) {
  // The true pose against the pose 1 mm off along the optical axis (what a network's wrong
  // step looks like): the true one explains the pair better, whichever is fitted first.
  const testing::TexturedSurface surface(42);
  const io::Intrinsics in = testing::SceneIntrinsics();
  DenseAlignmentOptions o;
  const testing::SceneView ref = surface.Render(Pose3::Identity(), in, 1.0);
  const testing::SceneView cur = surface.Render(TrueRefFromCur(), in, 1.0);
  const DensePyramid pr = BuildDensePyramid(Gray(ref.bgr), ref.depth, in, o, 1e-3, 1.0);
  const DensePyramid pc = BuildDensePyramid(Gray(cur.bgr), cur.depth, in, o, 1e-3, 1.0);
  const Pose3 truth = geometry::InversePose(TrueRefFromCur());
  Pose3 off = truth;
  off.translation().z() += 1e-3;
  const DensePoseCosts c1 = ComparePoses(pr, pc, truth, off, o);
  const DensePoseCosts c2 = ComparePoses(pr, pc, off, truth, o);
  EXPECT_LT(c1.a, c1.b);
  EXPECT_GT(c2.a, c2.b);
}

TEST(DenseAlignment, HalvesFramesWiderThanMaxWidth) {
  // 1280x1024 frames (4x the scene camera): aligned at 640x512 (max_width 640), with the
  // intrinsics halved, and the motion still recovered.
  const testing::TexturedSurface surface(42);
  io::Intrinsics in = testing::SceneIntrinsics();
  in.width *= 4;
  in.height *= 4;
  in.fx *= 4;
  in.fy *= 4;
  in.cx = 0.5 * (in.width - 1);
  in.cy = 0.5 * (in.height - 1);
  DenseAlignmentOptions o;
  const testing::SceneView ref = surface.Render(Pose3::Identity(), in, 1.0);
  const testing::SceneView cur = surface.Render(TrueRefFromCur(), in, 1.0);
  const DensePyramid pr = BuildDensePyramid(Gray(ref.bgr), ref.depth, in, o, 1e-3, 1.0);
  const DensePyramid pc = BuildDensePyramid(Gray(cur.bgr), cur.depth, in, o, 1e-3, 1.0);
  ASSERT_EQ(pr.levels[0].width, 640);
  EXPECT_DOUBLE_EQ(pr.levels[0].fx, 0.5 * in.fx);
  EXPECT_DOUBLE_EQ(pr.levels[0].cx, 0.5 * (in.cx + 0.5) - 0.5);
  EXPECT_EQ(static_cast<int>(pr.levels.size()), o.levels);
  const DenseAlignment a = AlignDense(pr, pc, Pose3::Identity(), o);
  ASSERT_TRUE(a.ok) << a.reason;
  const Errors e = ErrorsOf(a.cur_from_ref, TrueRefFromCur());
  EXPECT_LT(e.t_mm, 0.02);
  EXPECT_LT(e.r_deg, 0.01);
}

TEST(DenseAlignment, OptionsNameTheBadKey) {
  EXPECT_THROW(
      {
        try {
          LoadOptions<ScaleEstimatorOptions>(
              ConfigSource::FromString("method: dense\ndense:\n  terms: icp\n"));
        } catch (const ConfigError& e) {
          EXPECT_NE(std::string(e.what()).find("dense.terms"), std::string::npos) << e.what();
          throw;
        }
      },
      ConfigError);
  DenseAlignmentOptions d;
  d.keyframe_overlap = 0.1;  // below min_overlap
  EXPECT_THROW(d.Check(), ConfigError);
}

// Frames through a lens with barrel distortion: for each distorted pixel, the pinhole render at
// its undistorted position (image bilinear, depth nearest: z does not change).
testing::SceneView Distort(const testing::SceneView& pinhole, const io::Intrinsics& in,
                           const std::vector<double>& distortion) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
  std::vector<cv::Point2f> pixels, undistorted;
  for (int y = 0; y < in.height; ++y)
    for (int x = 0; x < in.width; ++x) pixels.emplace_back(x, y);
  cv::undistortPoints(pixels, undistorted, K, distortion, cv::noArray(), K);
  cv::Mat map_x(in.height, in.width, CV_32FC1), map_y(in.height, in.width, CV_32FC1);
  for (int i = 0; i < static_cast<int>(pixels.size()); ++i) {
    map_x.at<float>(i / in.width, i % in.width) = undistorted[i].x;
    map_y.at<float>(i / in.width, i % in.width) = undistorted[i].y;
  }
  testing::SceneView out;
  cv::remap(pinhole.bgr, out.bgr, map_x, map_y, cv::INTER_LINEAR);
  cv::remap(pinhole.depth, out.depth, map_x, map_y, cv::INTER_NEAREST, cv::BORDER_CONSTANT,
            cv::Scalar(0));
  return out;
}

TEST(DenseTracking, UndoesLensDistortion) {
  const testing::TexturedSurface surface(42);
  const io::Intrinsics pinhole = testing::SceneIntrinsics();
  const std::vector<double> distortion = {-0.25, 0.08, 0.0, 0.0, 0.0};
  const testing::SceneView ref =
      Distort(surface.Render(Pose3::Identity(), pinhole, 1.0), pinhole, distortion);
  const testing::SceneView cur =
      Distort(surface.Render(TrueRefFromCur(), pinhole, 1.0), pinhole, distortion);
  const auto error_mm = [&](const io::Intrinsics& in) {
    ScaleEstimatorOptions o;
    o.method = ScaleMethod::kDense;
    const ScaleEstimator est(o, in);
    const ScaleResult r =
        est.Estimate(est.Prepare(ref.bgr, ref.depth), est.Prepare(cur.bgr, cur.depth));
    if (!r.measurement) return 1e9;
    return (r.measurement->prev_from_cur.translation() - TrueRefFromCur().translation()).norm() *
           1e3;
  };
  io::Intrinsics with = pinhole;
  with.distortion = distortion;
  const double undone = error_mm(with), ignored = error_mm(pinhole);
  std::printf("translation error %.4f mm with the distortion undone, %.4f mm ignored\n", undone,
              ignored);
  // Measured: 0.0006 mm undone, 0.037 mm ignored.
  EXPECT_LT(undone, 0.005);
  EXPECT_GT(ignored, 3 * undone);
}

// A camera flying over the surface and back: frame-to-keyframe tracking keeps the error of the
// chained poses at the level of one alignment, where frame-to-frame alignment (keyframe_overlap
// 1: every frame a keyframe) adds one alignment's error per frame.
TEST(DenseTracking, KeyframesKeepTheChainFromDrifting) {
  const testing::TexturedSurface surface(7);
  const io::Intrinsics in = testing::SceneIntrinsics();
  constexpr int kFrames = 24;
  std::vector<Pose3> world_from_cam;
  std::vector<testing::SceneView> views;
  for (int k = 0; k < kFrames; ++k) {
    // Out for 12 frames, back for 12, with a rotation wobble of ~1.5 deg per frame.
    const double s = k < kFrames / 2 ? k : kFrames - 1 - k;
    const Eigen::Vector3d w(0.012 * std::sin(0.5 * k), 0.02 * std::sin(0.3 * k), 0.01 * k / 3.0);
    world_from_cam.push_back(geometry::MakePose(
        geometry::ExpSO3(w), Eigen::Vector3d(0.6e-3 * s, 0.3e-3 * s, 0.4e-3 * s)));
    views.push_back(surface.Render(world_from_cam.back(), in, 1.0));
  }
  const auto end_error = [&](double keyframe_overlap) {
    ScaleEstimatorOptions o;
    o.method = ScaleMethod::kDense;
    o.dense.keyframe_overlap = keyframe_overlap;
    const ScaleEstimator est(o, in);
    PreparedFrame prev = est.Prepare(views[0].bgr, views[0].depth);
    Pose3 world_from_est = world_from_cam[0];
    double worst_mm = 0;
    for (int k = 1; k < kFrames; ++k) {
      PreparedFrame cur = est.Prepare(views[k].bgr, views[k].depth);
      const ScaleResult r = est.Estimate(prev, cur);
      EXPECT_TRUE(r.measurement) << k << ": " << r.reason;
      if (!r.measurement) return 1e9;
      world_from_est = world_from_est * r.measurement->prev_from_cur;
      worst_mm = std::max(
          worst_mm, (world_from_est.translation() - world_from_cam[k].translation()).norm() * 1e3);
      prev = std::move(cur);
    }
    return worst_mm;
  };
  const double tracked = end_error(DenseAlignmentOptions().keyframe_overlap);
  const double frame_to_frame = end_error(1.0);
  std::printf("largest position error: %.4f mm tracked, %.4f mm frame to frame\n", tracked,
              frame_to_frame);
  EXPECT_LT(tracked, 0.6 * frame_to_frame);
  EXPECT_LT(tracked, 0.05);
}

}  // namespace
}  // namespace bodyslam::slam
