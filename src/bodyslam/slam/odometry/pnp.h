// Relative pose of two prepared frames from feature matches: the reference frame's keypoints with
// depth give 3D points in its camera, the query frame's matched keypoints their 2D projections,
// and cv::solvePnPRansac (+ Levenberg-Marquardt refinement on the inliers) gives query_from_ref
// (maps points in the reference camera to the query camera). With ref = previous and query =
// current frame that is `cur_from_prev`: invert it for the filter's `prev_from_cur`.
#pragma once

#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/slam/odometry/features.h"

namespace bodyslam::slam {

struct PnpOptions {
  double reprojection_px = 2.0;
  int iterations = 300;
  double confidence = 0.999;
  bool refine = true;
  int min_inliers = 20;
  double min_inlier_ratio = 0.2;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// What a pose estimate rests on (also filled, as far as it got, for failures).
struct PoseQuality {
  int keypoints_ref = 0, keypoints_query = 0;
  int matches = 0;          // after the ratio test
  int candidates = 0;       // matches whose reference keypoint has a usable depth
  int inliers = 0;          // RANSAC inliers (rgbd: matches consistent with the dense pose)
  double inlier_ratio = 0;  // inliers / candidates
  double rmse_px = 0;       // reprojection RMSE of the inliers under the final pose
};

struct PnpResult {
  bool ok = false;
  std::string reason;  // why not ok; empty when ok
  geometry::Pose3 query_from_ref = geometry::Pose3::Identity();
  PoseQuality quality;
};

// Matches query to ref (norm and ratio from the extractor that prepared both) and solves PnP.
PnpResult SolveFramePnp(const PreparedFrame& ref, const PreparedFrame& query, int norm_type,
                        double ratio, const io::Intrinsics& intrinsics, const PnpOptions& options);

// Scores a given query_from_ref on the feature matches of ref and query: candidates, inliers
// (reprojection error <= threshold_px), their RMSE. Used to give dense odometry a quality.
PoseQuality ScorePose(const PreparedFrame& ref, const PreparedFrame& query, int norm_type,
                      double ratio, const io::Intrinsics& intrinsics,
                      const geometry::Pose3& query_from_ref, double threshold_px);

}  // namespace bodyslam::slam
