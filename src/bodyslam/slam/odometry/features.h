// Keypoints, descriptors and back-projected 3D points of one pseudo-RGB-D frame, and descriptor
// matching with Lowe's ratio test. Shared by the scale estimator and the loop detector.
#pragma once

#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::slam {

struct DensePyramid;  // dense_alignment.h

struct FeatureOptions {
  int max_features = 1000;
  int orb_fast_threshold = 12;
  int orb_levels = 6;
  double sift_contrast_threshold = 0.02;
  double ratio_test = 0.8;
  double clahe_clip_limit = 3.0;
  int specular_threshold = 235;
  bool subpixel = true;
  double max_depth_discontinuity = 0.05;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// One frame prepared for matching.
struct PreparedFrame {
  cv::Mat gray;   // CV_8UC1
  cv::Mat depth;  // CV_32FC1 metres, 0 = invalid (may be empty)
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;                     // one row per keypoint
  std::vector<cv::Point3f> points_in_cam;  // per keypoint; NaN where the depth is unusable
  int points_with_depth = 0;               // finite entries of points_in_cam
  double texture = 0;                      // LocalContrast(gray) on valid-depth pixels
  double valid_depth_fraction = 0;         // pixels with min_depth < depth < max_depth
  // scale.method: dense: the frame's image and depth pyramids (shared: a keyframe outlives its
  // PreparedFrame in the tracker).
  std::shared_ptr<const DensePyramid> dense;
};

// Standard deviation of gray - box9x9(gray) (gray levels) over `mask` (all pixels when empty):
// the local contrast features and photometric odometry rely on, insensitive to the smooth
// illumination falloff of an endoscope's light.
double LocalContrast(const cv::Mat& gray, const cv::Mat& mask = cv::Mat());

// ORB, or SIFT (cv::SIFT, in OpenCV 4.6's main features2d).
enum class FeatureType { kOrb, kSift };

class FeatureExtractor {
 public:
  // Checks `options` (ConfigError); intrinsics give the back-projection (distortion is undone).
  FeatureExtractor(FeatureType type, const FeatureOptions& options,
                   const io::Intrinsics& intrinsics);

  // image: CV_8UC3 BGR or CV_8UC1; depth_m: CV_32FC1 metres (0 or non-finite = invalid) of the
  // same size, or empty (then no 3D points). min/max_depth bound the usable depths (metres).
  // keep_images = false drops gray and depth after use (the loop detector's keyframe store).
  PreparedFrame Prepare(const cv::Mat& image, const cv::Mat& depth_m, double min_depth,
                        double max_depth, bool keep_images = true) const;

  const FeatureOptions& options() const { return options_; }
  FeatureType type() const { return type_; }
  // NORM_HAMMING for ORB, NORM_L2 for SIFT.
  int norm_type() const;

 private:
  FeatureType type_;
  FeatureOptions options_;
  io::Intrinsics intrinsics_;
  cv::Ptr<cv::Feature2D> detector_;
};

// Matches query descriptors to train descriptors (k = 2 brute force, ratio test). Each DMatch has
// queryIdx into `query`, trainIdx into `train`. Empty when either side has fewer than 2 rows.
std::vector<cv::DMatch> MatchDescriptors(const cv::Mat& query, const cv::Mat& train, int norm_type,
                                         double ratio);

}  // namespace bodyslam::slam
