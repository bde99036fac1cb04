#include "bodyslam/slam/filter/propagator.h"

#include <cmath>

#include "bodyslam/slam/filter/ukf.h"

namespace bodyslam::slam {

Propagator::Propagator(const UkfOptions& options) : options_(options) {}

Eigen::Matrix3d Propagator::TranslationNoise(const Eigen::Vector3d& t_pred) const {
  const double sigma =
      options_.translation_sigma_rel * t_pred.norm() + options_.translation_sigma_abs;
  return sigma * sigma * Eigen::Matrix3d::Identity();
}

void Propagator::Predict(ScaleFilterState& state, const Eigen::Vector3d& u) const {
  const double s = options_.model == UkfModel::kPaper ? state.scale : std::exp(state.x(3));
  Predict(state, u, TranslationNoise(s * u));
}

void Propagator::Predict(ScaleFilterState& state, const Eigen::Vector3d& u,
                         const Eigen::Matrix3d& Q_t) const {
  const SigmaParams params{options_.alpha, options_.beta, options_.kappa};
  if (options_.model == UkfModel::kPaper) {
    const double s = state.scale;
    // (F4)
    const auto f = [&](const Eigen::VectorXd&) -> Eigen::VectorXd { return s * u; };
    UkfPredict(state.x, state.P, f, Q_t, params);
    return;
  }
  // (F5)
  const auto f = [&](const Eigen::VectorXd& x) -> Eigen::VectorXd {
    Eigen::VectorXd y(4);
    y.head<3>() = std::exp(x(3)) * u;
    y(3) = x(3);
    return y;
  };
  Eigen::MatrixXd Q = Eigen::MatrixXd::Zero(4, 4);
  Q.topLeftCorner<3, 3>() = Q_t;
  Q(3, 3) = options_.log_scale_sigma * options_.log_scale_sigma;
  UkfPredict(state.x, state.P, f, Q, params);
  state.scale = std::exp(state.x(3));
}

}  // namespace bodyslam::slam
