// The scale source of the SLAM loop (paper section 3.3; docs/architecture.md "bodyslam infer: one
// frame"): a metric relative pose between the previous and the current pseudo-RGB-D frame (image +
// metric depth), from
//   orb | sift: features matched with the ratio test, the previous frame's keypoints
//               back-projected with its depth, cv::solvePnPRansac against the current keypoints;
//   rgbd:       OpenCV contrib's dense RGB-D odometry (cv::rgbd::RgbdOdometry, Steinbruecker et
//               al. 2011; or its ICP / RGB-D+ICP variants), scored on ORB matches;
//   dense:      our dense direct alignment (dense_alignment.h: log intensity with the pair's
//               exposure and light falloff, and depth), tracked frame to keyframe: each frame is
//               aligned with the last keyframe (starting from the last pair's motion), so that
//               within a keyframe the measured steps add up to one alignment instead of drifting;
//               a new keyframe when the overlap falls below dense.keyframe_overlap, and the
//               previous frame as the reference when the keyframe fails.
// Both give cur_from_prev; the result also carries prev_from_cur (its inverse), which is what the
// scale filter fuses. Every failure is a clean "no measurement" with a reason. `dense` keeps
// the tracking state (keyframe, last motion) in the estimator: Estimate(prev, cur) continues
// the track when prev is the frame the last call ended at, and restarts from prev otherwise.
// Lens distortion (io::Intrinsics::distortion) is undone for the feature methods (back-projection
// and PnP) and for `dense` (image and depth remapped to the pinhole camera of the same K before
// the pyramids); OpenCV's `rgbd` method assumes undistorted images. An estimator is not thread-safe
// (OpenCV's detectors keep state): use one per thread.
//
//   ScaleEstimator estimator(options, intrinsics);
//   PreparedFrame prev = estimator.Prepare(prev_bgr, prev_depth), cur = ...;
//   ScaleResult r = estimator.Estimate(prev, cur);   // prepare each frame once, reuse it
//   if (r.measurement) use r.measurement->prev_from_cur and r.quality
//   else log r.reason
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/slam/odometry/dense_alignment.h"
#include "bodyslam/slam/odometry/features.h"
#include "bodyslam/slam/odometry/pnp.h"

namespace bodyslam::slam {

enum class RgbdVariant { kRgbd, kIcp, kRgbdIcp };
inline constexpr EnumName<RgbdVariant> kRgbdVariantNames[] = {
    {"rgbd", RgbdVariant::kRgbd}, {"icp", RgbdVariant::kIcp}, {"rgbd_icp", RgbdVariant::kRgbdIcp}};

enum class ScaleMethod { kOrb, kSift, kRgbd, kDense };
inline constexpr EnumName<ScaleMethod> kScaleMethodNames[] = {{"orb", ScaleMethod::kOrb},
                                                              {"sift", ScaleMethod::kSift},
                                                              {"rgbd", ScaleMethod::kRgbd},
                                                              {"dense", ScaleMethod::kDense}};

struct RgbdOdometryOptions {
  RgbdVariant variant = RgbdVariant::kRgbd;
  double max_depth_diff = 0.01;
  std::vector<int> iterations = {7, 7, 7, 10};
  double max_points_part = 0.3;
  double max_rotation_deg = 15;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct ScaleEstimatorOptions {
  ScaleMethod method = ScaleMethod::kOrb;
  double min_depth = 1e-3;
  double max_depth = 1.0;
  double min_texture = 1.0;
  double min_valid_depth_fraction = 0.05;
  double max_translation = 0.05;
  int every = 1;
  FeatureOptions features;
  PnpOptions pnp;
  RgbdOdometryOptions rgbd;
  DenseAlignmentOptions dense;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct ScaleMeasurement {
  geometry::Pose3 cur_from_prev = geometry::Pose3::Identity();  // as PnP / OpenCV give it
  geometry::Pose3 prev_from_cur = geometry::Pose3::Identity();  // its inverse (what the UKF fuses)
  // The estimator's own covariance of prev_from_cur's translation (m^2), where it has one
  // (dense: from the alignments' Gauss-Newton Hessians); zero = none.
  Eigen::Matrix3d translation_covariance = Eigen::Matrix3d::Zero();
};

struct ScaleResult {
  std::optional<ScaleMeasurement> measurement;  // nullopt: no measurement, see reason
  std::string reason;                           // empty when there is a measurement
  // Quality (filled as far as the estimator got). For rgbd: matches/candidates from ORB, inliers
  // = matches whose reprojection under the dense pose is within pnp.reprojection_px (at least 1
  // when there is a measurement, so that an unconfirmed pose gets the filter's largest R).
  // For dense: candidates = the finest level's correspondences, inliers = those inside the
  // Huber threshold of either term, rmse_px = 0 (the information grows with the pixel count).
  PoseQuality quality;
  double seconds = 0;  // wall time of Estimate()
};

class ScaleEstimator {
 public:
  // Checks options (ConfigError) and intrinsics (Error).
  ScaleEstimator(const ScaleEstimatorOptions& options, const io::Intrinsics& intrinsics);
  ~ScaleEstimator();
  ScaleEstimator(ScaleEstimator&&) noexcept;
  ScaleEstimator& operator=(ScaleEstimator&&) noexcept;

  // image: CV_8UC3 BGR or CV_8UC1; depth_m: CV_32FC1 metres (0 / NaN invalid), the image's size.
  PreparedFrame Prepare(const cv::Mat& image, const cv::Mat& depth_m) const;

  // prev/cur prepared by this estimator. prior_cur_from_prev: an initial guess from elsewhere
  // (the pose network's step); dense aligns from it, and from the feature matches' PnP pose, too
  // where a track starts (no motion of a last pair to start from) or the keyframe fails, and
  // keeps the result that explains the images best.
  ScaleResult Estimate(const PreparedFrame& prev, const PreparedFrame& cur,
                       const geometry::Pose3* prior_cur_from_prev = nullptr) const;
  ScaleResult Estimate(const cv::Mat& prev_image, const cv::Mat& prev_depth_m,
                       const cv::Mat& cur_image, const cv::Mat& cur_depth_m) const;

  // method dense: which of two relative poses (cur_from_prev) explains the pair's images
  // better (dense_alignment.h ComparePoses); nullopt for the other methods.
  std::optional<DensePoseCosts> ComparePoses(const PreparedFrame& prev, const PreparedFrame& cur,
                                             const geometry::Pose3& a_cur_from_prev,
                                             const geometry::Pose3& b_cur_from_prev) const;

  const ScaleEstimatorOptions& options() const { return options_; }

 private:
  ScaleResult EstimateRgbd(const PreparedFrame& prev, const PreparedFrame& cur) const;
  ScaleResult EstimateDense(const PreparedFrame& prev, const PreparedFrame& cur,
                            const geometry::Pose3* prior_cur_from_prev) const;
  struct Impl;
  ScaleEstimatorOptions options_;
  io::Intrinsics intrinsics_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyslam::slam
