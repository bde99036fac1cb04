#include "bodyslam/slam/filter/updater.h"

#include <algorithm>
#include <cmath>

#include "bodyslam/slam/filter/ukf.h"

namespace bodyslam::slam {

Updater::Updater(const UkfOptions& options) : options_(options) {}

double QualityFactor(const UkfOptions& o, int inliers, double rmse_px) {
  if (!o.quality_scaling || inliers <= 0) return 1.0;
  const double e = rmse_px / o.reference_rmse_px;
  const double c = (o.reference_inliers / inliers) * 0.5 * (1.0 + e * e);
  return std::clamp(c, o.min_noise_factor, o.max_noise_factor);
}

Eigen::Matrix3d Updater::MeasurementNoise(const Measurement& z) const {
  const double c = QualityFactor(options_, z.inliers, z.rmse_px);
  const double var = options_.measurement_sigma * options_.measurement_sigma * c;
  return var * Eigen::Matrix3d::Identity();
}

UpdateOutcome Updater::Update(ScaleFilterState& state, const Measurement& z,
                              const Eigen::Vector3d& u) const {
  return Update(state, z, u, MeasurementNoise(z));
}

UpdateOutcome Updater::Update(ScaleFilterState& state, const Measurement& z,
                              const Eigen::Vector3d& u, const Eigen::Matrix3d& R3,
                              bool gate) const {
  const SigmaParams params{options_.alpha, options_.beta, options_.kappa};
  // (F7)
  const auto h = [](const Eigen::VectorXd& x) -> Eigen::VectorXd { return x.head<3>(); };
  const Eigen::VectorXd zv = z.t_metric_prev_from_cur;
  const Eigen::MatrixXd R = R3;
  UpdateOutcome out;
  if (gate && options_.gate_chi2 > 0) {
    const UkfInnovation inn = UkfInnovationOf(state.x, state.P, h, zv, R, params);
    out.nis = inn.nis;
    out.innovation = inn.innovation;
    out.S = inn.S;
    if (inn.nis > options_.gate_chi2) return out;
  }
  const UkfInnovation inn = UkfUpdate(state.x, state.P, h, zv, R, params);
  out.nis = inn.nis;
  out.innovation = inn.innovation;
  out.S = inn.S;
  out.applied = true;
  if (options_.model == UkfModel::kPaper) {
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
