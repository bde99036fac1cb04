#include "bodyslam/slam/filter/updater.h"

#include <algorithm>
#include <cmath>

#include "bodyslam/slam/filter/ukf.h"

namespace bodyslam::slam {

Updater::Updater(const UkfOptions& options) : options_(options) {}

Eigen::Matrix3d Updater::MeasurementNoise(const Measurement& z) const {
  double c = 1.0;
  if (options_.quality_scaling && z.inliers > 0) {
    const double e = z.rmse_px / options_.reference_rmse_px;
    c = (options_.reference_inliers / z.inliers) * 0.5 * (1.0 + e * e);
    c = std::clamp(c, options_.min_noise_factor, options_.max_noise_factor);
  }
  const double var = options_.measurement_sigma * options_.measurement_sigma * c;
  return var * Eigen::Matrix3d::Identity();
}

UpdateOutcome Updater::Update(ScaleFilterState& state, const Measurement& z,
                              const Eigen::Vector3d& u) const {
  const SigmaParams params{options_.alpha, options_.beta, options_.kappa};
  // (F7)
  const auto h = [](const Eigen::VectorXd& x) -> Eigen::VectorXd { return x.head<3>(); };
  const Eigen::VectorXd zv = z.t_metric_prev_from_cur;
  const Eigen::MatrixXd R = MeasurementNoise(z);
  UpdateOutcome out;
  if (options_.gate_chi2 > 0) {
    const UkfInnovation inn = UkfInnovationOf(state.x, state.P, h, zv, R, params);
    out.nis = inn.nis;
    if (inn.nis > options_.gate_chi2) return out;
  }
  out.nis = UkfUpdate(state.x, state.P, h, zv, R, params).nis;
  out.applied = true;
  if (options_.model == "paper") {
    const double u_norm = u.norm();
    const double s = state.x.head<3>().norm() / std::max(u_norm, options_.min_translation_norm);
    // A vanishing u or t carries no scale: keep the previous one.
    if (u_norm > options_.min_translation_norm && s > 0 && std::isfinite(s)) state.scale = s;
  } else {
    state.scale = std::exp(state.x(3));
  }
  return out;
}

}  // namespace bodyslam::slam
