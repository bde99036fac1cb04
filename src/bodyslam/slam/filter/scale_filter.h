// The scale filter of the SLAM loop: fuses CycleVO's unscaled translation u_k (network units)
// with the classical estimator's metric translation z_k, both `prev_from_cur`
// (DESIGN.md "The scale filter (UKF), precisely"; paper section 3.3). The corrected translation
// replaces t in CycleVO's M_k; the rotation is rotation_fusion.h's (ukf.rotation).
//
//   ScaleFilter filter(options);               // options.Check() first
//   for each frame k:
//     auto r = filter.Step(u_k, z_k);          // z_k = std::nullopt: prediction only
//     M_k = [R_k, r.t_corrected];
//
// The first measurement initialises the scale (s_0 = |z_0| / |u_0|); before it, the filter
// predicts with UkfOptions::initial_scale. Equations: ukf.h (F1-F3), propagator.h (F4-F6),
// updater.h (F7-F8).
#pragma once

#include <Eigen/Core>
#include <optional>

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

 private:
  void InitializeScale(const Eigen::Vector3d& u, const Measurement& z);

  UkfOptions options_;
  Propagator propagator_;
  Updater updater_;
  ScaleFilterState state_;
};

}  // namespace bodyslam::slam
