#include "bodyslam/slam/odometry/pnp.h"

#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

void PnpOptions::Visit(OptionVisitor& v) {
  v.Field("reprojection_px", reprojection_px, "RANSAC inlier threshold (pixels).");
  v.Field("iterations", iterations, "RANSAC iterations.");
  v.Field("confidence", confidence, "RANSAC confidence.");
  v.Field("refine", refine,
          "Levenberg-Marquardt refinement on the RANSAC inliers (cv::solvePnPRefineLM).");
  v.Field("min_inliers", min_inliers, "Fewer inliers give no measurement.");
  v.Field("min_inlier_ratio", min_inlier_ratio,
          "Inliers / matches with depth below this give no measurement.");
}

void PnpOptions::Check() const {
  CHECK_OPTION_GT(reprojection_px, 0);
  CHECK_OPTION_GE(iterations, 1);
  CheckOption(confidence > 0 && confidence < 1, "confidence", "must be in (0, 1)");
  CheckOption(min_inliers >= 4, "min_inliers", "must be >= 4 (PnP needs 4 points)");
  CHECK_OPTION_IN(min_inlier_ratio, 0, 1);
}

namespace {

struct Correspondences {
  std::vector<cv::Point3f> object;  // in the reference camera
  std::vector<cv::Point2f> image;   // in the query image
};

Correspondences Gather(const PreparedFrame& ref, const PreparedFrame& query, int norm_type,
                       double ratio, PoseQuality& q) {
  q.keypoints_ref = static_cast<int>(ref.keypoints.size());
  q.keypoints_query = static_cast<int>(query.keypoints.size());
  const std::vector<cv::DMatch> matches =
      MatchDescriptors(query.descriptors, ref.descriptors, norm_type, ratio);
  q.matches = static_cast<int>(matches.size());
  Correspondences c;
  for (const auto& m : matches) {
    const cv::Point3f& p = ref.points_in_cam[m.trainIdx];
    if (!std::isfinite(p.z)) continue;
    c.object.push_back(p);
    c.image.push_back(query.keypoints[m.queryIdx].pt);
  }
  q.candidates = static_cast<int>(c.object.size());
  return c;
}

cv::Matx33d CameraMatrix(const io::Intrinsics& in) {
  return cv::Matx33d(in.fx, 0, in.cx, 0, in.fy, in.cy, 0, 0, 1);
}

cv::Mat Distortion(const io::Intrinsics& in) {
  return in.distortion.empty() ? cv::Mat() : cv::Mat(in.distortion, true);
}

geometry::Pose3 PoseFromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Matrix3d Re;
  cv::cv2eigen(R, Re);
  Eigen::Vector3d te(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return geometry::MakePose(Re, te);
}

void RvecTvecFromPose(const geometry::Pose3& pose, cv::Mat& rvec, cv::Mat& tvec) {
  cv::Mat R;
  const Eigen::Matrix3d Re = pose.linear();
  cv::eigen2cv(Re, R);
  cv::Rodrigues(R, rvec);
  tvec = (cv::Mat_<double>(3, 1) << pose.translation().x(), pose.translation().y(),
          pose.translation().z());
}

// Squared reprojection errors of all correspondences under (rvec, tvec).
std::vector<double> SquaredErrors(const Correspondences& c, const cv::Mat& rvec,
                                  const cv::Mat& tvec, const io::Intrinsics& in) {
  std::vector<cv::Point2f> projected;
  cv::projectPoints(c.object, rvec, tvec, CameraMatrix(in), Distortion(in), projected);
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  const cv::Matx33d Rm(R);
  const cv::Vec3d t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  std::vector<double> e(c.object.size());
  for (size_t i = 0; i < e.size(); ++i) {
    const cv::Vec3d p(c.object[i].x, c.object[i].y, c.object[i].z);
    const cv::Vec3d q = Rm * p + t;
    // Points behind the query camera are never inliers.
    if (q[2] <= 0) {
      e[i] = std::numeric_limits<double>::infinity();
      continue;
    }
    const cv::Point2f d = projected[i] - c.image[i];
    e[i] = d.dot(d);
  }
  return e;
}

}  // namespace

PnpResult SolveFramePnp(const PreparedFrame& ref, const PreparedFrame& query, int norm_type,
                        double ratio, const io::Intrinsics& intrinsics, const PnpOptions& options) {
  PnpResult r;
  const Correspondences c = Gather(ref, query, norm_type, ratio, r.quality);
  if (r.quality.candidates < options.min_inliers) {
    r.reason = Str("too few matches with depth: ", r.quality.candidates, " (of ", r.quality.matches,
                   " matches, ", r.quality.keypoints_query, " keypoints) < ", options.min_inliers,
                   " (min_inliers)");
    return r;
  }
  cv::Mat rvec, tvec, inliers;
  const bool ok = cv::solvePnPRansac(c.object, c.image, CameraMatrix(intrinsics),
                                     Distortion(intrinsics), rvec, tvec, false, options.iterations,
                                     static_cast<float>(options.reprojection_px),
                                     options.confidence, inliers, cv::SOLVEPNP_ITERATIVE);
  if (!ok || inliers.empty()) {
    r.reason = Str("PnP RANSAC found no pose (", r.quality.candidates, " matches with depth)");
    return r;
  }
  Correspondences in;
  for (int i = 0; i < inliers.rows; ++i) {
    const int k = inliers.at<int>(i);
    in.object.push_back(c.object[k]);
    in.image.push_back(c.image[k]);
  }
  if (options.refine && in.object.size() >= 4) {
    cv::solvePnPRefineLM(in.object, in.image, CameraMatrix(intrinsics), Distortion(intrinsics),
                         rvec, tvec);
  }
  // Final inlier set and RMSE under the refined pose.
  const std::vector<double> e2 = SquaredErrors(c, rvec, tvec, intrinsics);
  const double thr2 = options.reprojection_px * options.reprojection_px;
  double sum = 0;
  int n = 0;
  for (double e : e2)
    if (e <= thr2) sum += e, ++n;
  r.quality.inliers = n;
  r.quality.inlier_ratio = static_cast<double>(n) / r.quality.candidates;
  r.quality.rmse_px = n > 0 ? std::sqrt(sum / n) : 0.0;
  r.query_from_ref = PoseFromRvecTvec(rvec, tvec);
  if (!r.query_from_ref.matrix().allFinite()) {
    r.reason = "PnP gave a non-finite pose";
    return r;
  }
  if (n < options.min_inliers) {
    r.reason = Str("too few PnP inliers: ", n, " of ", r.quality.candidates, " < ",
                   options.min_inliers, " (min_inliers)");
    return r;
  }
  if (r.quality.inlier_ratio < options.min_inlier_ratio) {
    r.reason = Str("PnP inlier ratio ", r.quality.inlier_ratio, " < ", options.min_inlier_ratio,
                   " (min_inlier_ratio)");
    return r;
  }
  r.ok = true;
  return r;
}

PoseQuality ScorePose(const PreparedFrame& ref, const PreparedFrame& query, int norm_type,
                      double ratio, const io::Intrinsics& intrinsics,
                      const geometry::Pose3& query_from_ref, double threshold_px) {
  PoseQuality q;
  const Correspondences c = Gather(ref, query, norm_type, ratio, q);
  if (c.object.empty()) return q;
  cv::Mat rvec, tvec;
  RvecTvecFromPose(query_from_ref, rvec, tvec);
  const std::vector<double> e2 = SquaredErrors(c, rvec, tvec, intrinsics);
  double sum = 0;
  for (double e : e2)
    if (e <= threshold_px * threshold_px) sum += e, ++q.inliers;
  q.inlier_ratio = static_cast<double>(q.inliers) / q.candidates;
  q.rmse_px = q.inliers > 0 ? std::sqrt(sum / q.inliers) : 0.0;
  return q;
}

}  // namespace bodyslam::slam
