#include "bodyslam/slam/filter/scale_filter.h"

#include <algorithm>
#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

namespace {
// (F17): a gated measurement whose second difference is within chi2_3(99.9%) of its
// neighbours' noise is taken to be right, and the prediction wrong.
constexpr double kConsistentChi2 = 16.27;

const UkfOptions& Checked(const UkfOptions& options) {
  options.Check();
  return options;
}
}  // namespace

ScaleFilter::ScaleFilter(const UkfOptions& options)
    : options_(Checked(options)),
      propagator_(options),
      updater_(options),
      estimator_(options.forgetting) {
  state_.scale = options_.initial_scale;
  const double t_var = options_.translation_sigma_abs * options_.translation_sigma_abs;
  if (options_.model == UkfModel::kPaper) {
    state_.x = Eigen::VectorXd::Zero(3);
    state_.P = t_var * Eigen::MatrixXd::Identity(3, 3);
  } else {
    state_.x = Eigen::VectorXd::Zero(4);
    state_.x(3) = std::log(options_.initial_scale);
    state_.P = t_var * Eigen::MatrixXd::Identity(4, 4);
    state_.P(3, 3) = options_.initial_log_scale_sigma * options_.initial_log_scale_sigma;
  }
}

void ScaleFilter::InitializeScale(const Eigen::Vector3d& u, const Measurement& z) {
  const double u_norm = u.norm();
  const double z_norm = z.t_metric_prev_from_cur.norm();
  if (u_norm <= options_.min_translation_norm || z_norm <= options_.min_translation_norm) return;
  state_.scale = z_norm / u_norm;
  state_.scale_initialized = true;
  if (options_.model == UkfModel::kScale) {
    state_.x(3) = std::log(state_.scale);
    state_.P.row(3).setZero();
    state_.P.col(3).setZero();
    state_.P(3, 3) = options_.initial_log_scale_sigma * options_.initial_log_scale_sigma;
  }
}

void ScaleFilter::TakeMeasurement(const Eigen::Vector3d& u, const Measurement& z,
                                  const Eigen::Matrix3d& R) {
  state_.x.head<3>() = z.t_metric_prev_from_cur;
  state_.P.topRows<3>().setZero();
  state_.P.leftCols<3>().setZero();
  state_.P.topLeftCorner<3, 3>() = R;
  if (options_.model == UkfModel::kPaper) {
    const double u_norm = u.norm(), t_norm = z.t_metric_prev_from_cur.norm();
    if (u_norm > options_.min_translation_norm && t_norm > options_.min_translation_norm)
      state_.scale = t_norm / u_norm;
  }
}

void ScaleFilter::Recover(const Eigen::Vector3d& u, const Measurement& z,
                          const Eigen::Matrix3d& R) {
  TakeMeasurement(u, z, R);
  const Eigen::Vector3d& t = z.t_metric_prev_from_cur;
  const double u_norm = u.norm(), t_norm = t.norm();
  if (u_norm > options_.min_translation_norm && t_norm > options_.min_translation_norm) {
    state_.scale = t_norm / u_norm;
    if (options_.model == UkfModel::kScale) {
      state_.x(3) = std::log(state_.scale);
      state_.P(3, 3) = options_.initial_log_scale_sigma * options_.initial_log_scale_sigma;
    }
  }
  if (options_.noise == NoiseMode::kAdaptive) {
    estimator_.RestartPrediction();
  } else {
    // The fixed process noise, inflated by the rejected run's mean NIS / 3 (decaying back to 1
    // with ukf.forgetting per applied measurement).
    q_inflation_ *= std::max(1.0, rejected_nis_sum_ / std::max(consecutive_rejections_, 1) / 3.0);
  }
  rejected_nis_sum_ = 0;
  ++state_.recoveries;
}

ScaleFilterResult ScaleFilter::Step(const Eigen::Vector3d& u, const std::optional<Measurement>& z) {
  if (!u.allFinite())
    throw Error(Str("ScaleFilter: non-finite CycleVO translation at step ", state_.steps));
  if (z && !z->t_metric_prev_from_cur.allFinite())
    throw Error(Str("ScaleFilter: non-finite measured translation at step ", state_.steps));
  ++state_.steps;
  if (z && !state_.scale_initialized) InitializeScale(u, *z);
  const bool adaptive = options_.noise == NoiseMode::kAdaptive;

  ScaleFilterResult r;
  if (adaptive) {
    const double s = options_.model == UkfModel::kPaper ? state_.scale : std::exp(state_.x(3));
    // The first measurement sets the noise estimates' prior (errors as large as the motion).
    if (z && !estimator_.initialized())
      estimator_.Initialize(z->t_metric_prev_from_cur, z->t_metric_prev_from_cur - s * u,
                            options_.min_translation_norm * options_.min_translation_norm);
    if (!estimator_.initialized()) {
      // No measurement yet: errors as large as the predicted motion itself.
      const double var = std::max((s * u).squaredNorm() / 3.0,
                                  options_.min_translation_norm * options_.min_translation_norm);
      r.process_noise = var * Eigen::Matrix3d::Identity();
    } else {
      r.process_noise = estimator_.PredictionNoise();
    }
    propagator_.Predict(state_, u, r.process_noise);
  } else {
    const double s = options_.model == UkfModel::kPaper ? state_.scale : std::exp(state_.x(3));
    r.process_noise = q_inflation_ * propagator_.TranslationNoise(s * u);
    propagator_.Predict(state_, u, r.process_noise);
  }
  // (F12)'s P_x: the predicted covariance that is not process noise.
  const Eigen::Matrix3d P_x = state_.P.topLeftCorner<3, 3>() - r.process_noise;

  if (z) {
    const double c = QualityFactor(options_, z->inliers, z->rmse_px);
    r.measurement_noise = adaptive ? estimator_.MeasurementNoise(c) : updater_.MeasurementNoise(*z);
    if (adaptive && z->covariance.trace() > 0) r.measurement_noise = z->covariance;
    // (F17) before the update: is the measurement consistent with the ones before it?
    const std::optional<double> consistency =
        adaptive ? estimator_.Consistency(z->t_metric_prev_from_cur, c) : std::nullopt;
    // (F19) ... or with the one before under constant velocity.
    const std::optional<double> motion_consistency =
        adaptive ? estimator_.MotionConsistency(z->t_metric_prev_from_cur, c) : std::nullopt;
    const bool consistent = (consistency && *consistency <= kConsistentChi2) ||
                            (motion_consistency && *motion_consistency <= kConsistentChi2) ||
                            z->beats_prediction;
    UpdateOutcome o = updater_.Update(state_, *z, u, r.measurement_noise);
    r.innovation = o.innovation;
    r.innovation_covariance = o.S;
    bool outlier = false;
    if (!o.applied && (consistency || motion_consistency || z->beats_prediction)) {
      if (consistent) {
        // The measurement agrees with its neighbours: the prediction is the outlier. Its
        // covariance is inflated by NIS / gate (so that the innovation is at the gate) and the
        // measurement applied.
        const double alpha = o.nis / options_.gate_chi2;
        state_.P.topLeftCorner<3, 3>() *= alpha;
        if (state_.P.rows() > 3) {
          state_.P.topRightCorner(3, state_.P.cols() - 3) *= std::sqrt(alpha);
          state_.P.bottomLeftCorner(state_.P.rows() - 3, 3) *= std::sqrt(alpha);
        }
        const double nis = o.nis;
        o = updater_.Update(state_, *z, u, r.measurement_noise, /*gate=*/false);
        o.nis = nis;
        r.prediction_outlier = true;
        ++state_.prediction_outliers;
      } else {
        outlier = true;
      }
    }
    r.nis = o.nis;
    r.updated = o.applied;
    r.gated = !o.applied;
    if (o.applied) {
      ++state_.updates;
      consecutive_rejections_ = 0;
      rejected_nis_sum_ = 0;
      q_inflation_ = std::max(1.0, q_inflation_ * options_.forgetting);
    } else {
      ++state_.gated;
      ++consecutive_rejections_;
      rejected_nis_sum_ += o.nis;
    }
    if (adaptive) {
      const NoiseEvents e =
          estimator_.Observe(z->t_metric_prev_from_cur, c, o.innovation, P_x, outlier);
      r.noise_restart = e.measurement_restart || e.prediction_restart;
    }
    if (r.gated && options_.max_rejections > 0 &&
        consecutive_rejections_ >= options_.max_rejections) {
      Recover(u, *z, r.measurement_noise);
      consecutive_rejections_ = 0;
      r.recovered = true;
    }
  } else if (adaptive) {
    estimator_.Observe(std::nullopt, 1.0, Eigen::Vector3d::Zero(), P_x);
  }
  r.t_corrected = state_.x.head<3>();
  r.covariance = state_.P.topLeftCorner<3, 3>();
  if (z && r.updated) {
    last_measured_t_ = r.t_corrected;
    last_measured_P_ = r.covariance;
    last_measured_step_ = state_.steps;
  } else if (!z && adaptive && state_.scale_initialized && last_measured_step_ > 0 &&
             estimator_.has_motion_noise()) {
    // (F18): the network's prediction fused with the last measured frame's translation.
    const double g = static_cast<double>(state_.steps - last_measured_step_);
    const Eigen::Matrix3d A = g * g * estimator_.MotionNoise() + last_measured_P_;
    // Mean variances (the two covariances are often near-singular in different directions).
    const double p = r.covariance.trace(), a = A.trace();
    const double k = p / std::max(p + a, 1e-300);
    r.t_corrected += k * (last_measured_t_ - r.t_corrected);
    r.covariance = (1.0 - k) * r.covariance;
    r.motion_fallback = k;
  }
  r.scale = state_.scale;
  return r;
}

}  // namespace bodyslam::slam
