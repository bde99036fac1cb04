// Loop detection by feature-verified revisits. Every keyframe's ORB keypoints, descriptors and
// back-projected 3D points (from its metric depth) are kept (with store_closed: false, not those
// of a keyframe that closed a loop: its place is already stored). A new keyframe is matched
// (ratio test) against every stored keyframe whose id is at least `min_keyframe_gap` below its
// own (and,
// optionally, lies within max_search_distance of it by the current pose estimates); the
// candidates with the most matches are verified with PnP RANSAC of the old keyframe's 3D points
// against the new keyframe's keypoints, giving new_from_old, inverted into the loop edge's
// old_from_new.
#pragma once

#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/slam/graph/edge_covariance.h"
#include "bodyslam/slam/odometry/features.h"
#include "bodyslam/slam/odometry/pnp.h"

namespace bodyslam::slam {

struct LoopDetectorOptions {
  bool enabled = true;
  int min_keyframe_gap = 10;
  int max_candidates = 3;
  int min_matches = 40;
  double max_search_distance = 0.0;
  bool store_closed = false;
  double min_depth = 1e-3, max_depth = 1.0;
  double translation_sigma = 1e-3;
  double rotation_sigma_deg = 0.5;
  FeatureOptions features;
  PnpOptions pnp{2.0, 500, 0.999, true, 40, 0.4};

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct LoopClosure {
  int old_id = -1, new_id = -1;  // keyframe ids
  geometry::Pose3 old_from_new = geometry::Pose3::Identity();
  Matrix6d information = Matrix6d::Identity();  // pose_graph.h's convention
  PoseQuality quality;
};

class LoopDetector {
 public:
  // Checks options (ConfigError) and intrinsics (Error).
  LoopDetector(const LoopDetectorOptions& options, const io::Intrinsics& intrinsics);
  ~LoopDetector();
  LoopDetector(LoopDetector&&) noexcept;
  LoopDetector& operator=(LoopDetector&&) noexcept;

  // Stores keyframe `id` (increasing; image CV_8UC3/CV_8UC1, depth CV_32FC1 metres) with its
  // current pose estimate (unless it closed a loop and store_closed is false) and returns the
  // verified loops between it and older keyframes, best first (at most max_candidates). Nothing
  // is returned while disabled.
  std::vector<LoopClosure> AddKeyframe(int id, const cv::Mat& image, const cv::Mat& depth_m,
                                       const geometry::Pose3& world_from_cam);

  // Pose estimates after a pose-graph optimisation (ids not stored are ignored).
  void UpdatePoses(const std::map<int, geometry::Pose3>& world_from_cam);

  size_t size() const;  // keyframes stored as candidates

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyslam::slam
