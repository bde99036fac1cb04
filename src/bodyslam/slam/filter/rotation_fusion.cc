#include "bodyslam/slam/filter/rotation_fusion.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/filter/updater.h"

namespace bodyslam::slam {

RotationFusionResult FuseRotation(const UkfOptions& o, const Eigen::Matrix3d& R_n,
                                  const Eigen::Matrix3d* R_m, int inliers, double rmse_px) {
  if (!R_n.allFinite()) throw Error("FuseRotation: non-finite CycleVO rotation");
  using geometry::kDegToRad;
  const double var_n = std::pow(o.rotation_sigma_deg * kDegToRad, 2);
  RotationFusionResult r;
  r.R = R_n;
  r.sigma_rad = std::sqrt(var_n);
  if (o.rotation == RotationSource::kNetwork || R_m == nullptr) return r;
  if (!R_m->allFinite()) throw Error("FuseRotation: non-finite measured rotation");
  const double var_m = std::pow(o.measurement_rotation_sigma_deg * kDegToRad, 2) *
                       QualityFactor(o, inliers, rmse_px);
  if (o.rotation == RotationSource::kMeasured) {  // (F10)
    r.gain = 1.0;
    r.R = geometry::ProjectToSO3(*R_m);
    r.sigma_rad = std::sqrt(var_m);
    return r;
  }
  // (F9)
  r.gain = var_n / (var_n + var_m);
  const Eigen::Vector3d z = geometry::LogSO3(*R_m * R_n.transpose());
  r.R = geometry::ProjectToSO3(geometry::ExpSO3(r.gain * z) * R_n);
  r.sigma_rad = std::sqrt((1.0 - r.gain) * var_n);
  return r;
}

namespace {
const UkfOptions& Checked(const UkfOptions& options) {
  options.Check();
  return options;
}
// Floor of the adaptive prior's variance (rad^2) when the first measured rotation and its
// innovation are both exactly zero: 0.01 degrees.
constexpr double kMinPriorRotationVariance = (0.01 * M_PI / 180.0) * (0.01 * M_PI / 180.0);
double MeanSigma(const Eigen::Matrix3d& cov) { return std::sqrt(std::max(0.0, cov.trace() / 3.0)); }
}  // namespace

RotationFusion::RotationFusion(const UkfOptions& options)
    : options_(Checked(options)), estimator_(options.forgetting) {}

RotationFusionResult RotationFusion::Step(const Eigen::Matrix3d& R_n, const Eigen::Matrix3d* R_m,
                                          int inliers, double rmse_px) {
  if (options_.noise == NoiseMode::kFixed)
    return FuseRotation(options_, R_n, R_m, inliers, rmse_px);
  if (!R_n.allFinite()) throw Error("RotationFusion: non-finite CycleVO rotation");
  RotationFusionResult r;
  r.R = R_n;
  ++steps_;
  if (R_m == nullptr) {
    r.sigma_rad = estimator_.initialized() ? MeanSigma(estimator_.PredictionNoise())
                                           : options_.rotation_sigma_deg * M_PI / 180.0;
    if (options_.rotation != RotationSource::kNetwork && last_step_ > 0 &&
        estimator_.has_motion_noise()) {
      // (F18): CycleVO's rotation fused with the last measured frame's.
      const double g = static_cast<double>(steps_ - last_step_);
      const Eigen::Matrix3d Q = estimator_.PredictionNoise();
      const Eigen::Matrix3d A = g * g * estimator_.MotionNoise() + last_cov_;
      // Mean variances (the two covariances are often near-singular in different directions).
      const double k = Q.trace() / std::max(Q.trace() + A.trace(), 1e-300);
      r.R = geometry::ProjectToSO3(
          geometry::ExpSO3(k * geometry::LogSO3(last_R_ * R_n.transpose())) * R_n);
      r.gain = k;
      r.sigma_rad = std::sqrt(1.0 - k) * MeanSigma(Q);
    }
    estimator_.Observe(std::nullopt, 1.0, Eigen::Vector3d::Zero(), Eigen::Matrix3d::Zero());
    return r;
  }
  if (!R_m->allFinite()) throw Error("RotationFusion: non-finite measured rotation");
  const Eigen::Matrix3d Rm = geometry::ProjectToSO3(*R_m);
  const Eigen::Vector3d m = geometry::LogSO3(Rm);
  const Eigen::Vector3d z = geometry::LogSO3(Rm * R_n.transpose());
  const double c = QualityFactor(options_, inliers, rmse_px);
  if (!estimator_.initialized()) estimator_.Initialize(m, z, kMinPriorRotationVariance);
  const Eigen::Matrix3d Q = estimator_.PredictionNoise();
  const Eigen::Matrix3d R = estimator_.MeasurementNoise(c);
  switch (options_.rotation) {
    case RotationSource::kNetwork:
      r.sigma_rad = MeanSigma(Q);
      break;
    case RotationSource::kMeasured:
      r.R = Rm;
      r.gain = 1.0;
      r.sigma_rad = MeanSigma(R);
      break;
    case RotationSource::kFused: {
      const Eigen::Matrix3d K = (Q + R).ldlt().solve(Q.transpose()).transpose();  // Q (Q + R)^-1
      r.R = geometry::ProjectToSO3(geometry::ExpSO3(K * z) * R_n);
      r.gain = K.trace() / 3.0;
      r.sigma_rad = MeanSigma((Eigen::Matrix3d::Identity() - K) * Q);
      break;
    }
  }
  last_R_ = r.R;
  last_cov_ = Eigen::Matrix3d::Identity() * r.sigma_rad * r.sigma_rad;
  last_step_ = steps_;
  estimator_.Observe(m, c, z, Eigen::Matrix3d::Zero());
  return r;
}

}  // namespace bodyslam::slam
