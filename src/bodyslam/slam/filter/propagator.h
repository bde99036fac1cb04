// Process model of the scale filter (prediction from CycleVO's unscaled translation u_k).
//
// (F4) `paper`: x = t, f(x; u_k) = s_{k-1} u_k with s_{k-1} carried from the last update
//      (state.scale). The prediction does not depend on the previous t (each frame has its own
//      translation), so P^- = Q.
// (F5) `scale`: x = [t; l] with l = log s, f(x; u_k) = [exp(l) u_k; l] (l a random walk), so the
//      predicted t inherits the scale's uncertainty along u_k and the update of t also corrects l.
//      Q = blockdiag(Q_t(exp(l^-) u_k), log_scale_sigma^2).
// (F6) Q_t(t) = (translation_sigma_rel |t| + translation_sigma_abs)^2 I_3.
// Both go through the unscented transform (F2) of ukf.h.
#pragma once

#include <Eigen/Core>

#include "bodyslam/slam/filter/options.h"
#include "bodyslam/slam/filter/state.h"

namespace bodyslam::slam {

class Propagator {
 public:
  explicit Propagator(const UkfOptions& options);

  // Replaces state.x, state.P by the prediction for a frame whose CycleVO translation is u,
  // with the process noise of (F6).
  void Predict(ScaleFilterState& state, const Eigen::Vector3d& u_unscaled) const;
  // The same with a given translation process noise Q_t (ukf.noise: adaptive, F12).
  void Predict(ScaleFilterState& state, const Eigen::Vector3d& u_unscaled,
               const Eigen::Matrix3d& Q_t) const;

  // (F6) for a predicted translation t.
  Eigen::Matrix3d TranslationNoise(const Eigen::Vector3d& t_pred) const;

 private:
  UkfOptions options_;
};

}  // namespace bodyslam::slam
