// Dense direct alignment of two pseudo-RGB-D frames (scale.method: dense): the relative pose
// cur_from_ref that makes every reference pixel with a depth agree with the current frame, in
// two terms at once (Kerl, Sturm & Cremers 2013, "Robust odometry estimation for RGB-D cameras",
// and its depth term), solved by Gauss-Newton on SE(3), coarse to fine.
//
// For a reference pixel p with depth z: X = z K^-1 [p; 1] (reference camera), Y = T X (current
// camera, T = cur_from_ref), p' = pi(Y).
// (D1) Photometric, in log intensity L = log(1 + gray) with a light that moves with the camera:
//        r_I = L_cur(p') - L_ref(p) - a - b (log|X| - log|Y|).
//      a is the pair's exposure change (auto-exposure, the light's output); b is how the
//      brightness of a surface point follows its distance to the light (the falloff exponent
//      over the display gamma: 2 / 2.2 for an inverse-square light and sRGB). Both are solved per
//      pair and iteration by weighted least squares from the data, never configured; an
//      endoscope's light is at the camera, so moving 10 % closer brightens the wall by ~20 %,
//      which breaks plain brightness constancy.
// (D2) Geometric: r_Z = Z_cur(p') - Y_z (the current depth map against the predicted depth).
// (D3) Each term is normalised by its own robust scale (1.4826 x the median absolute residual,
//      re-estimated every iteration) and weighted by Huber's function (k = 1.345) of the
//      normalised residual, so that the two terms need no relative weight and specular
//      highlights, occlusions and depth edges pull little.
// (D4) Update T <- Exp(d) T with d = (rho, phi) the left perturbation (dY = rho + phi x Y); a
//      step that raises the robust cost is halved (at most 4 times) before the level ends.
//
//   DensePyramid ref = BuildDensePyramid(gray, depth, intrinsics, options, min_d, max_d);
//   DenseAlignment a = AlignDense(ref, cur, guess_cur_from_ref, options);
//   if (a.ok) use a.cur_from_ref, a.overlap, a.inliers
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::slam {

// The residuals aligned: photometric (D1), geometric (D2) or both.
enum class DenseTerms { kPhotometric, kGeometric, kBoth };
inline constexpr EnumName<DenseTerms> kDenseTermsNames[] = {
    {"photometric", DenseTerms::kPhotometric},
    {"geometric", DenseTerms::kGeometric},
    {"both", DenseTerms::kBoth}};

struct DenseAlignmentOptions {
  DenseTerms terms = DenseTerms::kBoth;
  int levels = 4;
  int iterations = 20;
  int max_width = 640;
  double min_overlap = 0.3;
  double keyframe_overlap = 0.7;
  int specular_threshold = 235;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// One frame's pyramids, built once and aligned against many frames.
struct DensePyramid {
  struct Level {
    int width = 0, height = 0;
    double fx = 0, fy = 0, cx = 0, cy = 0;
    cv::Mat log_gray;  // CV_32FC1 log(1 + gray); NaN = no photometric residual (specular, edge)
    cv::Mat gx, gy;    // its central-difference gradient; NaN where undefined
    cv::Mat depth;     // CV_32FC1 metres; 0 = invalid
    cv::Mat dzx, dzy;  // depth gradient; NaN at edges and depth discontinuities
    cv::Mat points;    // CV_32FC4: the back-projected point X and log|X| (where depth > 0)
  };
  std::vector<Level> levels;   // levels[0] = full resolution
  int valid_depth_pixels = 0;  // at levels[0]
  double median_depth = 0;     // of those pixels (metres; 0 without depth)
};

// gray8: CV_8UC1; depth_m: CV_32FC1 metres (0 / NaN / outside [min_depth, max_depth] invalid),
// or empty (photometric only; the frame can then only be the current one of an alignment).
DensePyramid BuildDensePyramid(const cv::Mat& gray8, const cv::Mat& depth_m,
                               const io::Intrinsics& intrinsics,
                               const DenseAlignmentOptions& options, double min_depth,
                               double max_depth);

struct DenseAlignment {
  bool ok = false;
  std::string reason;  // why not ok
  geometry::Pose3 cur_from_ref = geometry::Pose3::Identity();
  double overlap = 0;  // fraction of the reference's depth pixels seen in the current frame
  // Fraction of the current frame's depth pixels that the reference sees (at half resolution):
  // small when the camera has moved back from the reference (overlap stays ~1 then).
  double coverage = 0;
  int correspondences = 0;       // finest level
  int inliers = 0;               // finest-level correspondences inside the Huber threshold
  double photometric_sigma = 0;  // robust scales of the residuals at the end (finest level)
  double depth_sigma_m = 0;
  double exposure_offset = 0;  // a of (D1): log of the brightness ratio cur / ref
  double falloff = 0;          // b of (D1)
  int iterations = 0;          // Gauss-Newton steps taken, all levels
  // Covariance of the left perturbation (rho, phi) of cur_from_ref: the inverse Gauss-Newton
  // Hessian of the normalised residuals at the result (finest level). It treats the pixels'
  // errors as independent, so it is a lower bound on the error.
  Eigen::Matrix<double, 6, 6> covariance = Eigen::Matrix<double, 6, 6>::Zero();
};

// ref must have depth. guess: the initial cur_from_ref (identity, or the motion of the last pair).
DenseAlignment AlignDense(const DensePyramid& ref, const DensePyramid& cur,
                          const geometry::Pose3& guess, const DenseAlignmentOptions& options);

// Which of two poses explains the pair better: the robust mean costs (D3) of both at half
// resolution, under the photometric model and scales fitted at `a`. The SLAM loop asks it when a
// measurement disagrees with the filter's prediction: the images decide which one is wrong.
struct DensePoseCosts {
  double a = 0, b = 0;
};
DensePoseCosts ComparePoses(const DensePyramid& ref, const DensePyramid& cur,
                            const geometry::Pose3& a_cur_from_ref,
                            const geometry::Pose3& b_cur_from_ref,
                            const DenseAlignmentOptions& options);

}  // namespace bodyslam::slam
