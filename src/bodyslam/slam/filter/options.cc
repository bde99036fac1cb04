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
  CheckOption(beta >= 0, "beta", "must be >= 0");
  CheckOption(kappa >= 0, "kappa", "must be >= 0");
  CheckOption(initial_scale > 0, "initial_scale", "must be > 0");
  CheckOption(initial_log_scale_sigma > 0, "initial_log_scale_sigma", "must be > 0");
  CheckOption(translation_sigma_rel >= 0, "translation_sigma_rel", "must be >= 0");
  CheckOption(translation_sigma_abs > 0, "translation_sigma_abs", "must be > 0");
  CheckOption(log_scale_sigma >= 0, "log_scale_sigma", "must be >= 0");
  CheckOption(measurement_sigma > 0, "measurement_sigma", "must be > 0");
  CheckOption(reference_inliers > 0, "reference_inliers", "must be > 0");
  CheckOption(reference_rmse_px > 0, "reference_rmse_px", "must be > 0");
  CheckOption(min_noise_factor > 0, "min_noise_factor", "must be > 0");
  CheckOption(max_noise_factor >= min_noise_factor, "max_noise_factor",
              "must be >= min_noise_factor");
  CheckOption(rotation_sigma_deg > 0, "rotation_sigma_deg", "must be > 0");
  CheckOption(measurement_rotation_sigma_deg > 0, "measurement_rotation_sigma_deg", "must be > 0");
  CheckOption(gate_chi2 >= 0, "gate_chi2", "must be >= 0 (0 = no gate)");
  CheckOption(forgetting > 0 && forgetting < 1, "forgetting", "must be in (0, 1)");
  CheckOption(max_rejections >= 0, "max_rejections", "must be >= 0 (0 = never restart)");
  CheckOption(min_translation_norm > 0, "min_translation_norm", "must be > 0");
}

}  // namespace bodyslam::slam
