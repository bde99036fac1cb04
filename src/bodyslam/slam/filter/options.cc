#include "bodyslam/slam/filter/options.h"

namespace bodyslam::slam {

void UkfOptions::Visit(OptionVisitor& v) {
  v.Enum("model", model, kUkfModelNames,
         "paper: state t, prediction s_{k-1} u_k with s from the last update; scale: state "
         "[t, log s], log s a random walk.");
  v.Field("alpha", alpha, "Sigma-point spread (Merwe scaled unscented transform).");
  v.Field("beta", beta, "Prior-distribution parameter of the sigma weights (2 = Gaussian).");
  v.Field("kappa", kappa, "Secondary sigma-point scaling.");
  v.Field("initial_scale", initial_scale,
          "Metres per network unit used before the first measurement.");
  v.Field("initial_log_scale_sigma", initial_log_scale_sigma,
          "Std of log s after its initialisation from the first measurement (scale model).");
  v.Field("translation_sigma_rel", translation_sigma_rel,
          "Process noise: per-axis std of the predicted translation, fraction of its length.");
  v.Field("translation_sigma_abs", translation_sigma_abs,
          "Process noise: per-axis std floor of the predicted translation (metres).");
  v.Field("log_scale_sigma", log_scale_sigma, "Random-walk std of log s per frame (scale model).");
  v.Field("measurement_sigma", measurement_sigma,
          "Per-axis std (metres) of a measured translation of nominal quality.");
  v.Field("quality_scaling", quality_scaling,
          "Scale the measurement noise with the inlier count and reprojection RMSE.");
  v.Field("reference_inliers", reference_inliers, "Inlier count of a nominal measurement.");
  v.Field("reference_rmse_px", reference_rmse_px,
          "Reprojection RMSE (pixels) of a nominal measurement.");
  v.Field("min_noise_factor", min_noise_factor, "Lower clamp of the quality factor of R.");
  v.Field("max_noise_factor", max_noise_factor, "Upper clamp of the quality factor of R.");
  v.Enum("rotation", rotation, kRotationSourceNames,
         "Rotation of each step: network (CycleVO's, as it is), fused (CycleVO's and the "
         "measured rotation weighted by rotation_sigma_deg / measurement_rotation_sigma_deg) "
         "or measured (the measured rotation where there is one, CycleVO's elsewhere: for a "
         "network whose rotation error is a bias, not independent per frame).");
  v.Field("rotation_sigma_deg", rotation_sigma_deg,
          "Per-axis std (degrees) of CycleVO's relative-rotation error per frame.");
  v.Field("measurement_rotation_sigma_deg", measurement_rotation_sigma_deg,
          "Per-axis std (degrees) of a measured rotation of nominal quality.");
  v.Field("gate_chi2", gate_chi2,
          "Reject translation measurements whose normalised innovation squared (chi-square, 3 "
          "dof; 7.81 = 95%) exceeds this; the step is then prediction-only (0 = off).");
  v.Enum("noise", noise, kNoiseModeNames,
         "Noise levels: adaptive (estimated online per sequence from the inputs: the "
         "measurement's from its second differences, the network's from the innovations) or "
         "fixed (translation_sigma_*, measurement_sigma, *rotation_sigma_deg).");
  v.Field("forgetting", forgetting,
          "Forgetting factor of the adaptive noise estimates (they average over ~1/(1-b) frames).");
  v.Field("max_rejections", max_rejections,
          "After this many consecutive measurements rejected by the gate the filter restarts "
          "from the measurement (0 = never).");
  v.Field("min_translation_norm", min_translation_norm,
          "Shorter translations carry no usable direction or scale.");
}

void UkfOptions::Check() const {
  CheckOption(alpha > 0 && alpha <= 1, "alpha", "must be in (0, 1]");
  CHECK_OPTION_GE(beta, 0);
  CHECK_OPTION_GE(kappa, 0);
  CHECK_OPTION_GT(initial_scale, 0);
  CHECK_OPTION_GT(initial_log_scale_sigma, 0);
  CHECK_OPTION_GE(translation_sigma_rel, 0);
  CHECK_OPTION_GT(translation_sigma_abs, 0);
  CHECK_OPTION_GE(log_scale_sigma, 0);
  CHECK_OPTION_GT(measurement_sigma, 0);
  CHECK_OPTION_GT(reference_inliers, 0);
  CHECK_OPTION_GT(reference_rmse_px, 0);
  CHECK_OPTION_GT(min_noise_factor, 0);
  CHECK_OPTION_GE(max_noise_factor, min_noise_factor);
  CHECK_OPTION_GT(rotation_sigma_deg, 0);
  CHECK_OPTION_GT(measurement_rotation_sigma_deg, 0);
  CheckOption(gate_chi2 >= 0, "gate_chi2", "must be >= 0 (0 = no gate)");
  CheckOption(forgetting > 0 && forgetting < 1, "forgetting", "must be in (0, 1)");
  CheckOption(max_rejections >= 0, "max_rejections", "must be >= 0 (0 = never restart)");
  CHECK_OPTION_GT(min_translation_norm, 0);
}

}  // namespace bodyslam::slam
