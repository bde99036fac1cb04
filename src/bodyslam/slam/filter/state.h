// State of the scale filter (OpenVINS-style split: State, Propagator, Updater, Options).
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace bodyslam::slam {

struct ScaleFilterState {
  // `paper` model: x = t (3), the current frame's metric translation `prev_from_cur`.
  // `scale` model: x = [t (3), log s], s in metres per network unit.
  Eigen::VectorXd x;
  Eigen::MatrixXd P;
  // Metres per network unit: the `paper` model's s_{k-1} = |t_{k-1}| / |u_{k-1}| from the last
  // update (not part of x); the `scale` model's exp(x[3]), kept in sync.
  double scale = 1.0;
  // False until a measurement has set the scale (before, `scale` is UkfOptions::initial_scale).
  bool scale_initialized = false;
  int64_t steps = 0;                // Step() calls
  int64_t updates = 0;              // steps whose measurement was applied
  int64_t gated = 0;                // measurements rejected by the innovation gate
  int64_t prediction_outliers = 0;  // gated, but consistent with their neighbours (F17): taken
  int64_t recoveries = 0;  // restarts from the measurement after ukf.max_rejections in a row
};

}  // namespace bodyslam::slam
