// Rotation fusion of the SLAM loop (ukf.rotation: fused): CycleVO's relative rotation R_n and a
// measured one R_m (both `prev_from_cur`), combined by their covariances.
//
// (F9) Error state delta in so(3), a left perturbation as in the pose graph (edge_covariance.h):
//      R_true = Exp(delta) R_n with prior delta ~ N(0, sigma_n^2 I) (sigma_n =
//      ukf.rotation_sigma_deg, CycleVO's per-axis error per frame). The measurement is
//      z = Log(R_m R_n^T) = delta + v, v ~ N(0, sigma_m^2 c I) (sigma_m =
//      ukf.measurement_rotation_sigma_deg, c the quality factor of (F8)). The model is linear,
//      so the unscented update (F3) equals the Kalman update (ukf_test.cc checks that):
//        K = sigma_n^2 / (sigma_n^2 + sigma_m^2 c),  delta+ = K z,  P+ = (1 - K) sigma_n^2 I,
//      and the fused rotation is Exp(delta+) R_n. Without a measurement R = R_n, P = sigma_n^2 I.
// (F10) `measured` (ukf.rotation: measured): R = R_m, sigma = sigma_m sqrt(c), gain 1; without a
//      measurement R = R_n, sigma = sigma_n. The limit sigma_n -> infinity of (F9), for a network
//      whose rotation error is a bias: (F9) with sigma_n measured per frame lets the share
//      (1 - K) of that bias into every frame, and a bias integrates into orientation drift
//      linearly in the number of frames, white noise only as its square root.
// Rotations are independent from frame to frame (each frame pair has its own), so there is no
// prediction step across frames: this is the rotation's counterpart of the `paper` model.
// (F16) ukf.noise: adaptive: sigma_n^2 I and sigma_m^2 I become 3x3 covariances Q_r and c Sigma_r
//      estimated online by a NoiseEstimator (adaptive_noise.h) on m_k = Log(R_m) (F11) and the
//      innovation Log(R_m R_n^T) (F12): K = Q_r (Q_r + c Sigma_r)^-1, delta+ = K z,
//      P+ = (I - K) Q_r; sigma_rad = sqrt(trace(P+) / 3) (network: of Q_r, measured: of
//      c Sigma_r). Before the first measurement the network's sigma is rotation_sigma_deg.
//      Without a measurement (fused and measured): CycleVO's R_n fused in the same way with the
//      last measured frame's rotation, of covariance g^2 A_r + its own (F18, g frames back),
//      with the scalar gain tr(Q_r) / (tr(Q_r) + tr(A')).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "bodyslam/slam/filter/adaptive_noise.h"
#include "bodyslam/slam/filter/options.h"

namespace bodyslam::slam {

struct RotationFusionResult {
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();  // fused prev_from_cur rotation
  double sigma_rad = 0;  // per-axis standard deviation of its error (radians)
  double gain = 0;       // K of (F9); 0 without a measurement
};

// With options.rotation network, Fuse returns R_n unchanged (and sigma_n) even when a measurement
// is given. Throws Error on non-finite rotations.
RotationFusionResult FuseRotation(const UkfOptions& options, const Eigen::Matrix3d& R_network,
                                  const Eigen::Matrix3d* R_measured, int inliers = 0,
                                  double rmse_px = 0);

// The rotation of each step of the loop, with fixed (F9, F10) or adaptive (F16) noise.
class RotationFusion {
 public:
  // Throws ConfigError (options.Check()) on invalid options.
  explicit RotationFusion(const UkfOptions& options);

  // One frame pair: CycleVO's R_n, the measured R_m (nullptr: none) and its quality.
  // Throws Error on non-finite rotations.
  RotationFusionResult Step(const Eigen::Matrix3d& R_network, const Eigen::Matrix3d* R_measured,
                            int inliers = 0, double rmse_px = 0);

  const NoiseEstimator& noise() const { return estimator_; }

 private:
  UkfOptions options_;
  NoiseEstimator estimator_;
  // The last step with a measurement (F18): its rotation and covariance.
  Eigen::Matrix3d last_R_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d last_cov_ = Eigen::Matrix3d::Zero();
  int64_t steps_ = 0, last_step_ = 0;
};

}  // namespace bodyslam::slam
