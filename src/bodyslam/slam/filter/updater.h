// Measurement model of the scale filter (update from the classical estimator's metric translation).
//
// (F7) z = h(x) + v with h(x) = t = x[0:3] (H = [I_3 0]), v ~ N(0, R); z is the estimator's
//      metric `prev_from_cur` translation (PnP gives cur_from_prev: invert it first). Applied with
//      the unscented update (F3) of ukf.h.
// (F8) R = measurement_sigma^2 * c * I_3 with the quality factor
//        c = clamp((reference_inliers / N) * (1 + (e / reference_rmse_px)^2) / 2,
//                  min_noise_factor, max_noise_factor),
//      N the inlier count and e the inliers' reprojection RMSE in pixels. Rationale: the covariance
//      of a least-squares pose from N correspondences with pixel noise sigma scales as sigma^2 / N,
//      and e estimates sigma; the `1 +` keeps a floor because the RMSE of RANSAC inliers
//      underestimates the noise (inliers are selected for small residuals). c = 1 at the
//      reference quality. N <= 0 (quality unknown) or quality_scaling = false gives c = 1.
//      The inlier ratio does not enter R: the estimator rejects low ratios outright.
// After an update the `paper` model sets s_k = |t_k^+| / |u_k| (when |u_k| is usable).
#pragma once

#include <Eigen/Core>

#include "bodyslam/slam/filter/options.h"
#include "bodyslam/slam/filter/state.h"

namespace bodyslam::slam {

// A metric translation measurement with its quality.
struct Measurement {
  Eigen::Vector3d t_metric_prev_from_cur = Eigen::Vector3d::Zero();
  int inliers = 0;            // inlier correspondences (0 = unknown quality)
  double inlier_ratio = 1.0;  // inliers / candidate correspondences (informational)
  double rmse_px = 0.0;       // inliers' reprojection RMSE, pixels
  // The pair's images are explained better by the measurement than by the filter's prediction
  // (scale.method: dense, which can compare the two): a gated measurement is then applied over
  // the prediction (the prediction is the outlier), like one consistent with its neighbours.
  bool beats_prediction = false;
  // The estimator's own covariance of t_metric_prev_from_cur (zero = none): with ukf.noise
  // adaptive it replaces c Sigma as the update's measurement noise.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

struct UpdateOutcome {
  bool applied = false;  // false when gated
  double nis = 0;        // normalised innovation squared (chi-square with 3 dof)
  Eigen::Vector3d innovation = Eigen::Vector3d::Zero();  // z - z^ (F3)
  Eigen::Matrix3d S = Eigen::Matrix3d::Zero();           // its covariance (F3)
};

// The quality factor c of (F8) for a measurement with `inliers` inliers (<= 0: unknown, c = 1)
// at reprojection RMSE `rmse_px`; 1 when options.quality_scaling is off.
double QualityFactor(const UkfOptions& options, int inliers, double rmse_px);

class Updater {
 public:
  explicit Updater(const UkfOptions& options);

  // (F8).
  Eigen::Matrix3d MeasurementNoise(const Measurement& z) const;

  // Gates and applies z to the predicted state; u is the frame's CycleVO translation (for the
  // `paper` model's scale).
  UpdateOutcome Update(ScaleFilterState& state, const Measurement& z,
                       const Eigen::Vector3d& u_unscaled) const;
  // The same with a given measurement noise R (ukf.noise: adaptive, F11); gate = false applies
  // z whatever its innovation.
  UpdateOutcome Update(ScaleFilterState& state, const Measurement& z,
                       const Eigen::Vector3d& u_unscaled, const Eigen::Matrix3d& R,
                       bool gate = true) const;

 private:
  UkfOptions options_;
};

}  // namespace bodyslam::slam
