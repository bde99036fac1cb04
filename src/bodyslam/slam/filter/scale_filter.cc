#include "bodyslam/slam/filter/scale_filter.h"

#include <cmath>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

namespace {
const UkfOptions& Checked(const UkfOptions& options) {
  options.Check();
  return options;
}
}  // namespace

ScaleFilter::ScaleFilter(const UkfOptions& options)
    : options_(Checked(options)), propagator_(options), updater_(options) {
  state_.scale = options_.initial_scale;
  const double t_var = options_.translation_sigma_abs * options_.translation_sigma_abs;
  if (options_.model == "paper") {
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
  if (options_.model == "scale") {
    state_.x(3) = std::log(state_.scale);
    state_.P.row(3).setZero();
    state_.P.col(3).setZero();
    state_.P(3, 3) = options_.initial_log_scale_sigma * options_.initial_log_scale_sigma;
  }
}

ScaleFilterResult ScaleFilter::Step(const Eigen::Vector3d& u, const std::optional<Measurement>& z) {
  if (!u.allFinite())
    throw Error(Str("ScaleFilter: non-finite CycleVO translation at step ", state_.steps));
  if (z && !z->t_metric_prev_from_cur.allFinite())
    throw Error(Str("ScaleFilter: non-finite measured translation at step ", state_.steps));
  ++state_.steps;
  if (z && !state_.scale_initialized) InitializeScale(u, *z);

  propagator_.Predict(state_, u);

  ScaleFilterResult r;
  if (z) {
    const UpdateOutcome o = updater_.Update(state_, *z, u);
    r.nis = o.nis;
    r.updated = o.applied;
    r.gated = !o.applied;
    if (o.applied)
      ++state_.updates;
    else
      ++state_.gated;
  }
  r.t_corrected = state_.x.head<3>();
  r.covariance = state_.P.topLeftCorner<3, 3>();
  r.scale = state_.scale;
  return r;
}

}  // namespace bodyslam::slam
