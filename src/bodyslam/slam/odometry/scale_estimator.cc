#include "bodyslam/slam/odometry/scale_estimator.h"

#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/rgbd.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/timer.h"

namespace bodyslam::slam {

void RgbdOdometryOptions::Visit(OptionVisitor& v) {
  v.Enum("variant", variant, kRgbdVariantNames,
         "Dense odometry: photometric (RgbdOdometry), geometric (ICPOdometry) or both.\n"
         "rgbd = cv::rgbd::RgbdOdometry, icp = cv::rgbd::ICPOdometry, rgbd_icp = both terms\n"
         "(cv::rgbd::RgbdICPOdometry).");
  v.Field("max_depth_diff", max_depth_diff,
          "Correspondences with a larger depth difference are dropped (metres).");
  v.Field("iterations", iterations, "Gauss-Newton iterations per pyramid level (finest first).");
  v.Field("max_points_part", max_points_part, "Fraction of the pixels used per level.");
  v.Field("max_rotation_deg", max_rotation_deg,
          "Larger rotations per frame are rejected (by OpenCV).");
}

void RgbdOdometryOptions::Check() const {
  CHECK_OPTION_GT(max_depth_diff, 0);
  CheckOption(!iterations.empty() &&
                  std::all_of(iterations.begin(), iterations.end(), [](int i) { return i >= 1; }),
              "iterations", "needs at least one level, every count >= 1");
  CheckOption(max_points_part > 0 && max_points_part <= 1, "max_points_part", "must be in (0, 1]");
  CheckOption(max_rotation_deg > 0 && max_rotation_deg <= 180, "max_rotation_deg",
              "must be in (0, 180]");
}

void ScaleEstimatorOptions::Visit(OptionVisitor& v) {
  v.Enum("method", method, kScaleMethodNames,
         "Scale source: ORB or SIFT features + PnP RANSAC on the previous depth, OpenCV's "
         "dense RGB-D odometry, or dense direct alignment (intensity with exposure and light "
         "falloff, and depth) tracked frame to keyframe.");
  v.Field("min_depth", min_depth, "Smallest usable depth (metres).");
  v.Field("max_depth", max_depth, "Largest usable depth (metres).");
  v.Field("min_texture", min_texture,
          "Local contrast (std of image - 9x9 mean, gray levels) below which a frame is "
          "texture-less.\n"
          "LocalContrast; a texture-less frame gives no measurement.");
  v.Field("min_valid_depth_fraction", min_valid_depth_fraction,
          "Fraction of the previous frame's pixels that need a usable depth.");
  v.Field("max_translation", max_translation,
          "Longer translations per frame (metres) are implausible: no measurement.");
  v.Field("every", every,
          "infer: measure every N-th frame pair (1 = every pair: every frame's depth).\n"
          "The loop computes depth only for the frames that need it: the first of a measured\n"
          "pair, keyframes (map, loop detection) and the first frame. The estimator itself\n"
          "ignores it.");
  v.Section("features", features, "Keypoints and matching (orb/sift; rgbd's scoring).");
  v.Section("pnp", pnp, "PnP RANSAC (orb/sift; rgbd scores with its reprojection_px).");
  v.Section("rgbd", rgbd, "Dense RGB-D odometry.");
  v.Section("dense", dense, "Dense direct alignment (method: dense).");
}

void ScaleEstimatorOptions::Check() const {
  CHECK_OPTION_GE(min_depth, 0);
  CHECK_OPTION_GT(max_depth, min_depth);
  CHECK_OPTION_GE(min_texture, 0);
  CHECK_OPTION_IN(min_valid_depth_fraction, 0, 1);
  CHECK_OPTION_GT(max_translation, 0);
  CheckOption(every >= 1, "every", "must be >= 1 (1 = every frame pair)");
  CheckSection("features", features);
  CheckSection("pnp", pnp);
  CheckSection("rgbd", rgbd);
  CheckSection("dense", dense);
}

// method dense: the track of frame-to-keyframe alignment.
struct DenseTrack {
  std::shared_ptr<const DensePyramid> keyframe;  // the reference of the next alignment
  std::shared_ptr<const DensePyramid> last;      // the frame the last alignment ended at
  geometry::Pose3 last_from_keyframe = geometry::Pose3::Identity();
  geometry::Pose3 velocity = geometry::Pose3::Identity();  // cur_from_prev of the last pair
};

struct ScaleEstimator::Impl {
  std::unique_ptr<FeatureExtractor> features;
  cv::Ptr<cv::rgbd::Odometry> odometry;  // rgbd only
  DenseTrack track;                      // dense only
  // dense with lens distortion: the maps that undistort image and depth to the pinhole camera of
  // the same K (the features undistort their keypoints instead).
  cv::Mat undistort_x, undistort_y;
};

namespace {
const ScaleEstimatorOptions& Checked(const ScaleEstimatorOptions& o) {
  o.Check();
  return o;
}
}  // namespace

ScaleEstimator::ScaleEstimator(const ScaleEstimatorOptions& options,
                               const io::Intrinsics& intrinsics)
    : options_(Checked(options)), intrinsics_(intrinsics), impl_(std::make_unique<Impl>()) {
  intrinsics_.Check("ScaleEstimator intrinsics");
  const FeatureType type =
      options_.method == ScaleMethod::kSift ? FeatureType::kSift : FeatureType::kOrb;
  impl_->features = std::make_unique<FeatureExtractor>(type, options_.features, intrinsics_);
  const bool distorted = std::any_of(intrinsics_.distortion.begin(), intrinsics_.distortion.end(),
                                     [](double d) { return d != 0.0; });
  if (options_.method == ScaleMethod::kDense && distorted) {
    const cv::Mat K = (cv::Mat_<double>(3, 3) << intrinsics_.fx, 0, intrinsics_.cx, 0,
                       intrinsics_.fy, intrinsics_.cy, 0, 0, 1);
    cv::initUndistortRectifyMap(K, intrinsics_.distortion, cv::Mat(), K,
                                cv::Size(intrinsics_.width, intrinsics_.height), CV_32FC1,
                                impl_->undistort_x, impl_->undistort_y);
  }
  if (options_.method == ScaleMethod::kRgbd) {
    const cv::Mat K = (cv::Mat_<float>(3, 3) << intrinsics_.fx, 0, intrinsics_.cx, 0,
                       intrinsics_.fy, intrinsics_.cy, 0, 0, 1);
    const auto& r = options_.rgbd;
    const float min_d = static_cast<float>(options_.min_depth);
    const float max_d = static_cast<float>(options_.max_depth);
    const float diff = static_cast<float>(r.max_depth_diff);
    const float part = static_cast<float>(r.max_points_part);
    const double max_t = options_.max_translation;
    const double max_r = r.max_rotation_deg;
    // OpenCV's default per-level gradient threshold (10 gray levels), one per level.
    const std::vector<float> grad(r.iterations.size(), 10.f);
    if (r.variant == RgbdVariant::kRgbd) {
      auto o = cv::rgbd::RgbdOdometry::create(K, min_d, max_d, diff, r.iterations, grad, part);
      o->setMaxTranslation(max_t);
      o->setMaxRotation(max_r);
      impl_->odometry = o;
    } else if (r.variant == RgbdVariant::kIcp) {
      auto o = cv::rgbd::ICPOdometry::create(K, min_d, max_d, diff, part, r.iterations);
      o->setMaxTranslation(max_t);
      o->setMaxRotation(max_r);
      impl_->odometry = o;
    } else {
      auto o = cv::rgbd::RgbdICPOdometry::create(K, min_d, max_d, diff, part, r.iterations, grad);
      o->setMaxTranslation(max_t);
      o->setMaxRotation(max_r);
      impl_->odometry = o;
    }
  }
}

ScaleEstimator::~ScaleEstimator() = default;
ScaleEstimator::ScaleEstimator(ScaleEstimator&&) noexcept = default;
ScaleEstimator& ScaleEstimator::operator=(ScaleEstimator&&) noexcept = default;

PreparedFrame ScaleEstimator::Prepare(const cv::Mat& image, const cv::Mat& depth_m) const {
  if (image.cols != intrinsics_.width || image.rows != intrinsics_.height)
    throw Error(Str("ScaleEstimator: image is ", image.cols, "x", image.rows,
                    " but the intrinsics say ", intrinsics_.width, "x", intrinsics_.height));
  PreparedFrame frame =
      impl_->features->Prepare(image, depth_m, options_.min_depth, options_.max_depth);
  if (options_.method == ScaleMethod::kDense) {
    cv::Mat gray = frame.gray, depth = depth_m;
    if (!impl_->undistort_x.empty()) {
      cv::remap(frame.gray, gray, impl_->undistort_x, impl_->undistort_y, cv::INTER_LINEAR);
      if (!depth_m.empty())
        cv::remap(depth_m, depth, impl_->undistort_x, impl_->undistort_y, cv::INTER_NEAREST,
                  cv::BORDER_CONSTANT, cv::Scalar(0));
    }
    frame.dense = std::make_shared<const DensePyramid>(BuildDensePyramid(
        gray, depth, intrinsics_, options_.dense, options_.min_depth, options_.max_depth));
  }
  return frame;
}

ScaleResult ScaleEstimator::Estimate(const cv::Mat& prev_image, const cv::Mat& prev_depth_m,
                                     const cv::Mat& cur_image, const cv::Mat& cur_depth_m) const {
  return Estimate(Prepare(prev_image, prev_depth_m), Prepare(cur_image, cur_depth_m));
}

namespace {

ScaleMeasurement MeasurementFrom(const geometry::Pose3& cur_from_prev) {
  ScaleMeasurement m;
  m.cur_from_prev = geometry::Orthonormalize(cur_from_prev);
  m.prev_from_cur = geometry::InversePose(m.cur_from_prev);
  return m;
}

}  // namespace

ScaleResult ScaleEstimator::Estimate(const PreparedFrame& prev, const PreparedFrame& cur,
                                     const geometry::Pose3* prior_cur_from_prev) const {
  Stopwatch watch;
  ScaleResult r;
  const auto finish = [&](ScaleResult& res) -> ScaleResult {
    res.seconds = watch.Seconds();
    return res;
  };
  if (prev.depth.empty() || prev.valid_depth_fraction < options_.min_valid_depth_fraction) {
    r.reason = Str("invalid depth in the previous frame: ", 100.0 * prev.valid_depth_fraction,
                   "% of pixels usable < ", 100.0 * options_.min_valid_depth_fraction,
                   "% (min_valid_depth_fraction)");
    return finish(r);
  }
  // The dense method's depth term needs no texture.
  const bool needs_texture = options_.method != ScaleMethod::kDense;
  if (needs_texture &&
      (prev.texture < options_.min_texture || cur.texture < options_.min_texture)) {
    const bool p = prev.texture < options_.min_texture;
    r.reason = Str("texture-less ", p ? "previous" : "current", " frame: local contrast ",
                   p ? prev.texture : cur.texture, " < ", options_.min_texture, " (min_texture)");
    return finish(r);
  }
  if (options_.method == ScaleMethod::kRgbd) {
    r = EstimateRgbd(prev, cur);
  } else if (options_.method == ScaleMethod::kDense) {
    r = EstimateDense(prev, cur, prior_cur_from_prev);
  } else {
    const PnpResult pnp = SolveFramePnp(prev, cur, impl_->features->norm_type(),
                                        options_.features.ratio_test, intrinsics_, options_.pnp);
    r.quality = pnp.quality;
    if (!pnp.ok) {
      r.reason = pnp.reason;
      return finish(r);
    }
    r.measurement = MeasurementFrom(pnp.query_from_ref);
  }
  if (r.measurement) {
    const double t = r.measurement->cur_from_prev.translation().norm();
    if (!(t <= options_.max_translation)) {
      r.reason = Str("implausible translation ", t, " m > ", options_.max_translation,
                     " (max_translation)");
      r.measurement.reset();
    }
  }
  return finish(r);
}

ScaleResult ScaleEstimator::EstimateRgbd(const PreparedFrame& prev,
                                         const PreparedFrame& cur) const {
  ScaleResult r;
  if (cur.depth.empty() && options_.rgbd.variant != RgbdVariant::kRgbd) {
    r.reason = "the current frame has no depth (needed by ICP)";
    return r;
  }
  const auto mask_of = [&](const cv::Mat& depth) -> cv::Mat {
    if (depth.empty()) return cv::Mat();
    return (depth > options_.min_depth) & (depth < options_.max_depth);
  };
  cv::Mat cur_depth = cur.depth;
  if (cur_depth.empty()) cur_depth = cv::Mat::zeros(cur.gray.size(), CV_32FC1);
  cv::Mat Rt;
  bool ok = false;
  try {
    ok = impl_->odometry->compute(prev.gray, prev.depth, mask_of(prev.depth), cur.gray, cur_depth,
                                  mask_of(cur_depth), Rt);
  } catch (const cv::Exception& e) {
    r.reason = Str("RGB-D odometry failed: ", e.what());
    return r;
  }
  if (!ok || Rt.empty()) {
    r.reason =
        "RGB-D odometry did not converge (too few textured pixels with depth, or motion "
        "beyond max_translation / rgbd.max_rotation_deg)";
    return r;
  }
  Eigen::Matrix4d M;
  cv::cv2eigen(Rt, M);
  if (!M.allFinite()) {
    r.reason = "RGB-D odometry gave a non-finite pose";
    return r;
  }
  geometry::Pose3 cur_from_prev = geometry::Pose3::Identity();
  cur_from_prev.matrix() = M;
  r.measurement = MeasurementFrom(cur_from_prev);
  r.quality = ScorePose(prev, cur, impl_->features->norm_type(), options_.features.ratio_test,
                        intrinsics_, r.measurement->cur_from_prev, options_.pnp.reprojection_px);
  r.quality.inliers = std::max(r.quality.inliers, 1);
  return r;
}

namespace {

// The alignment from each guess; of those that succeed, the one whose pose explains the pair
// better (ComparePoses).
DenseAlignment AlignFromBest(const DensePyramid& ref, const DensePyramid& cur,
                             const std::vector<geometry::Pose3>& guesses,
                             const DenseAlignmentOptions& options) {
  DenseAlignment best;
  for (const geometry::Pose3& guess : guesses) {
    DenseAlignment a = AlignDense(ref, cur, guess, options);
    if (!a.ok) {
      if (!best.ok) best = std::move(a);
      continue;
    }
    if (!best.ok) {
      best = std::move(a);
      continue;
    }
    const DensePoseCosts costs = ComparePoses(ref, cur, best.cur_from_ref, a.cur_from_ref, options);
    if (costs.b < costs.a) best = std::move(a);
  }
  return best;
}

}  // namespace

ScaleResult ScaleEstimator::EstimateDense(const PreparedFrame& prev, const PreparedFrame& cur,
                                          const geometry::Pose3* prior_cur_from_prev) const {
  ScaleResult r;
  if (!prev.dense || !cur.dense) {
    r.reason = "frames not prepared by a dense estimator";
    return r;
  }
  DenseTrack& track = impl_->track;
  const bool new_track = track.last != prev.dense;  // first pair, a gap, or after a failure
  if (new_track) {
    track.keyframe = prev.dense;
    track.last_from_keyframe = geometry::Pose3::Identity();
  }
  // The pair's step from an alignment of the current frame with the reference.
  geometry::Pose3 prev_from_reference = track.last_from_keyframe;
  const auto step_of = [&](const DenseAlignment& a) {
    return a.cur_from_ref * geometry::InversePose(prev_from_reference);
  };
  const auto plausible = [&](const DenseAlignment& a) {
    return a.ok && step_of(a).translation().norm() <= options_.max_translation;
  };
  // Guesses of cur_from_prev: the last pair's motion, and where a track starts or the keyframe
  // failed, the wide guesses below.
  std::vector<geometry::Pose3> steps = {track.velocity};
  const auto guesses = [&] {
    std::vector<geometry::Pose3> g;
    for (const geometry::Pose3& step : steps) g.push_back(step * prev_from_reference);
    return g;
  };
  // Where a track starts: the prior, and the feature matches' PnP pose (a wide basin: the
  // features do not need the motion to be small).
  const auto add_wide_guesses = [&] {
    if (prior_cur_from_prev) steps.push_back(*prior_cur_from_prev);
    const PnpResult pnp = SolveFramePnp(prev, cur, impl_->features->norm_type(),
                                        options_.features.ratio_test, intrinsics_, options_.pnp);
    if (pnp.ok) steps.push_back(pnp.query_from_ref);
  };
  if (new_track) add_wide_guesses();
  DenseAlignment a = AlignFromBest(*track.keyframe, *cur.dense, guesses(), options_.dense);
  if (!plausible(a) && track.keyframe != prev.dense) {
    // The keyframe failed: the previous frame becomes the reference.
    track.keyframe = prev.dense;
    prev_from_reference = geometry::Pose3::Identity();
    if (!new_track) add_wide_guesses();
    a = AlignFromBest(*track.keyframe, *cur.dense, guesses(), options_.dense);
  }
  r.quality.candidates = a.correspondences;
  r.quality.inliers = a.inliers;
  r.quality.inlier_ratio =
      a.correspondences > 0 ? static_cast<double>(a.inliers) / a.correspondences : 0.0;
  if (!a.ok) {
    track.last.reset();
    r.reason = a.reason;
    return r;
  }
  const geometry::Pose3 cur_from_prev = step_of(a);
  r.measurement = MeasurementFrom(cur_from_prev);
  {
    // prev_from_cur = (exp(d) cur_from_prev)^-1 moves its translation by -R^T rho; against a
    // keyframe the previous frame's alignment error enters the step too (twice the variance).
    const Eigen::Matrix3d Rt = cur_from_prev.linear().transpose();
    const double pairs = track.keyframe == prev.dense ? 1.0 : 2.0;
    r.measurement->translation_covariance =
        pairs * Rt * a.covariance.topLeftCorner<3, 3>() * Rt.transpose();
  }
  if (!(cur_from_prev.translation().norm() <= options_.max_translation)) {
    track.last.reset();
    return r;  // Estimate() gives the reason
  }
  track.velocity = r.measurement->cur_from_prev;
  if (cur.dense->valid_depth_pixels == 0) {  // (scale.every > 1) it cannot be a reference
    track.last.reset();
    return r;
  }
  track.last = cur.dense;
  track.last_from_keyframe = a.cur_from_ref;
  if (std::min(a.overlap, a.coverage) < options_.dense.keyframe_overlap) {
    track.keyframe = cur.dense;
    track.last_from_keyframe = geometry::Pose3::Identity();
  }
  return r;
}

std::optional<DensePoseCosts> ScaleEstimator::ComparePoses(
    const PreparedFrame& prev, const PreparedFrame& cur, const geometry::Pose3& a_cur_from_prev,
    const geometry::Pose3& b_cur_from_prev) const {
  if (options_.method != ScaleMethod::kDense || !prev.dense || !cur.dense ||
      prev.dense->valid_depth_pixels == 0)
    return std::nullopt;
  return slam::ComparePoses(*prev.dense, *cur.dense, a_cur_from_prev, b_cur_from_prev,
                            options_.dense);
}

}  // namespace bodyslam::slam
