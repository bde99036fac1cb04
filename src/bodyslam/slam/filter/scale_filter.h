// The scale filter of the SLAM loop: fuses CycleVO's unscaled translation u_k (network units)
// with the classical estimator's metric translation z_k, both `prev_from_cur`
// (docs/architecture.md "The scale filter"; paper section 3.3). The corrected translation
// replaces t in CycleVO's M_k; the rotation is rotation_fusion.h's (ukf.rotation).
//
//   ScaleFilter filter(options);               // options.Check() first
//   for each frame k:
//     auto r = filter.Step(u_k, z_k);          // z_k = std::nullopt: prediction only
//     M_k = [R_k, r.t_corrected];
//
// The first measurement initialises the scale (s_0 = |z_0| / |u_0|); before it, the filter
// predicts with UkfOptions::initial_scale. Equations: ukf.h (F1-F3), propagator.h (F4-F6),
// updater.h (F7-F8), adaptive_noise.h (F11-F15).
//
// ukf.noise: adaptive (default): Q of (F5)/(F4) and R of (F7) come from a NoiseEstimator fed
// with every measurement (gated ones too: they are the evidence that the prediction is off);
// R keeps the relative weighting of (F8) (c), its level is estimated. fixed: (F6) and (F8).
// Lock-out recovery (both modes): after ukf.max_rejections consecutive gated measurements, the
// translation is reset to the measurement (P_t = R), the scale to |z| / |u| (log s with
// initial_log_scale_sigma), and the adaptive Q restarts from its latest samples (F14); the
// fixed Q is multiplied by the rejected run's mean NIS / 3 (a factor that decays back to 1 by
// ukf.forgetting per applied measurement).
// Adaptive only (F18): a step without a measurement fuses the network's prediction with the last
// measured step's translation (constant velocity, error g^2 A + its covariance, g steps back)
// with the scalar gain tr(P) / (tr(P) + tr(A')) (both are often near-singular in different
// directions): the output only, the state (scale) is the network's prediction.
// Adaptive only (F17): a gated measurement that agrees with the two before it (its second
// difference within chi2_3(99.9%)) is taken as it is: the prediction was the outlier.
#pragma once

#include <Eigen/Core>
#include <optional>

#include "bodyslam/slam/filter/adaptive_noise.h"
#include "bodyslam/slam/filter/options.h"
#include "bodyslam/slam/filter/propagator.h"
#include "bodyslam/slam/filter/state.h"
#include "bodyslam/slam/filter/updater.h"

namespace bodyslam::slam {

struct ScaleFilterResult {
  Eigen::Vector3d t_corrected = Eigen::Vector3d::Zero();     // metric `prev_from_cur` translation
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Identity();  // of t_corrected (m^2)
  double scale = 1.0;    // metres per network unit after this step
  bool updated = false;  // a measurement was applied (false: prediction only or gated)
  bool gated = false;    // a measurement was given but rejected by the innovation gate
  double nis = 0;        // normalised innovation squared of the measurement (0 when none)
  // The measurement's innovation z - t_pred and its covariance S (zero without a measurement).
  Eigen::Vector3d innovation = Eigen::Vector3d::Zero();
  Eigen::Matrix3d innovation_covariance = Eigen::Matrix3d::Zero();
  // The gate had rejected ukf.max_rejections measurements in a row: this step restarted the
  // filter from the measurement (t_corrected = z).
  bool recovered = false;
  // The gate rejected the measurement but it agreed with the measurements before it (F17): the
  // prediction was the outlier and the step took the measurement (updated is true).
  bool prediction_outlier = false;
  // Without a measurement (adaptive, F18): the mean gain given to the last measured frame's
  // translation against the network's prediction (0: the network's, 1: the last motion).
  double motion_fallback = 0;
  // The adaptive estimator restarted Sigma or Q on a detected change (F14).
  bool noise_restart = false;
  // The noise this step used (m^2): Q on the predicted translation and R of the measurement
  // (R zero without one).
  Eigen::Matrix3d process_noise = Eigen::Matrix3d::Zero();
  Eigen::Matrix3d measurement_noise = Eigen::Matrix3d::Zero();
};

class ScaleFilter {
 public:
  // Throws ConfigError (via options.Check()) on invalid options.
  explicit ScaleFilter(const UkfOptions& options);

  // One frame. u: CycleVO's `prev_from_cur` translation; z: the metric measurement or nullopt.
  // Throws Error on non-finite inputs.
  ScaleFilterResult Step(const Eigen::Vector3d& u_unscaled_prev_from_cur,
                         const std::optional<Measurement>& z_metric_prev_from_cur);

  const ScaleFilterState& state() const { return state_; }
  const UkfOptions& options() const { return options_; }
  // The adaptive estimates (ukf.noise: adaptive); not initialised before the first measurement.
  const NoiseEstimator& noise() const { return estimator_; }

 private:
  void InitializeScale(const Eigen::Vector3d& u, const Measurement& z);
  // t = z, P_t = R (and the paper model's scale |z| / |u|).
  void TakeMeasurement(const Eigen::Vector3d& u, const Measurement& z, const Eigen::Matrix3d& R);
  // Lock-out recovery: the state restarts from measurement z with noise R, the scale too.
  void Recover(const Eigen::Vector3d& u, const Measurement& z, const Eigen::Matrix3d& R);

  UkfOptions options_;
  Propagator propagator_;
  Updater updater_;
  ScaleFilterState state_;
  NoiseEstimator estimator_;
  int consecutive_rejections_ = 0;
  double rejected_nis_sum_ = 0;  // NIS summed over the current run of gated measurements
  double q_inflation_ = 1.0;     // fixed noise: Q's factor after a lock-out recovery
  // The last step with an applied measurement: its corrected translation and covariance (F18).
  Eigen::Vector3d last_measured_t_ = Eigen::Vector3d::Zero();
  Eigen::Matrix3d last_measured_P_ = Eigen::Matrix3d::Zero();
  int64_t last_measured_step_ = 0;
};

}  // namespace bodyslam::slam
