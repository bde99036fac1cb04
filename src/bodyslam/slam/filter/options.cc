#include "bodyslam/slam/filter/options.h"

namespace bodyslam::slam {

void UkfOptions::Visit(OptionVisitor& v) {
  v.Enum("model", model, kUkfModelNames,
         "State model of the filter: paper or scale (the default; docs/architecture.md).\n"
         "paper: state t (3), prediction t_k = s_{k-1} u_k with s carried from the last update\n"
         "(F4). scale: state [t (3), log s], log s a random walk (F5).");
  v.Field("alpha", alpha,
          "Sigma-point spread (Merwe scaled unscented transform, F1).\n"
          "alpha = 1 with kappa = 0 gives 2n points of weight 1/(2n) and a zero-weight centre for\n"
          "the mean: every covariance weight but the centre's is positive, so the covariances\n"
          "stay PSD.");
  v.Field("beta", beta, "Prior-distribution parameter of the sigma weights (2 = Gaussian).");
  v.Field("kappa", kappa, "Secondary sigma-point scaling.");
  v.Field("initial_scale", initial_scale,
          "Metres per network unit used before the first measurement.");
  v.Field("initial_log_scale_sigma", initial_log_scale_sigma,
          "Std of log s after its initialisation from the first measurement, s_0 = |z_0| / |u_0|.\n"
          "scale model only: the paper model carries s without an uncertainty.");
  v.Field("translation_sigma_rel", translation_sigma_rel,
          "Process noise: per-axis std of the predicted translation, fraction of its length.\n"
          "Q (F6): sigma_t = translation_sigma_rel * |t_pred| + translation_sigma_abs (metres).\n"
          "This part models CycleVO's direction and length errors (0.15 ~ 8.6 degrees of\n"
          "direction error: a cautious default; measure CycleVO's error on synthetic sequences\n"
          "and set it from that).");
  v.Field("translation_sigma_abs", translation_sigma_abs,
          "Process noise: per-axis std floor of the predicted translation (metres).\n"
          "Keeps Q > 0 at rest.");
  v.Field("log_scale_sigma", log_scale_sigma,
          "Random-walk std of log s per frame (scale model, F5).");
  v.Field("measurement_sigma", measurement_sigma,
          "Per-axis std (metres) of a measured translation of nominal quality (R, F7).\n"
          "Nominal: reference_inliers inliers at reference_rmse_px reprojection RMSE.\n"
          "What each scale.method measures: docs/slam_results.md, \"The input noise, measured\".");
  v.Field("quality_scaling", quality_scaling,
          "Scale the measurement noise with the inlier count and reprojection RMSE (F8).\n"
          "false = R fixed at measurement_sigma^2 I.");
  v.Field("reference_inliers", reference_inliers, "Inlier count of a nominal measurement.");
  v.Field("reference_rmse_px", reference_rmse_px,
          "Reprojection RMSE (pixels) of a nominal measurement.");
  v.Field("min_noise_factor", min_noise_factor, "Lower clamp of the quality factor of R (F8).");
  v.Field("max_noise_factor", max_noise_factor, "Upper clamp of the quality factor of R (F8).");
  v.Enum(
      "rotation", rotation, kRotationSourceNames,
      "Rotation of each step (F9, rotation_fusion.h): network, fused or measured.\n"
      "network: CycleVO's R_k as it is (the paper's formulation: the filter corrects the\n"
      "translation only). fused: CycleVO's and the measured rotation weighted by\n"
      "rotation_sigma_deg / measurement_rotation_sigma_deg (a Kalman update on SO(3)'s\n"
      "tangent space). measured: the measured rotation where there is one, CycleVO's\n"
      "elsewhere (F10), for a network whose rotation error is a slowly varying bias rather than\n"
      "white noise: weighting it by its per-frame error treats the bias as independent noise,\n"
      "and the share of it that enters every frame integrates into drift.");
  v.Field("rotation_sigma_deg", rotation_sigma_deg,
          "Per-axis std (degrees) of CycleVO's relative-rotation error per frame.");
  v.Field("measurement_rotation_sigma_deg", measurement_rotation_sigma_deg,
          "Per-axis std (degrees) of a measured rotation of nominal quality (scaled like R by\n"
          "the quality factor, F8).");
  v.Field("gate_chi2", gate_chi2,
          "Innovation gate (Mahalanobis) on translation measurements (0 = off).\n"
          "A measurement whose normalised innovation squared (chi-square, 3 dof: 7.81 = 95%,\n"
          "11.34 = 99%) exceeds this is rejected; the step is then prediction-only for the\n"
          "translation (the rotation does not depend on it).");
  v.Enum("noise", noise, kNoiseModeNames,
         "Noise levels: adaptive (estimated online per sequence from the inputs) or fixed.\n"
         "adaptive (adaptive_noise.h, F11-F15): the measurement's from its own second\n"
         "differences, the network's (translation, and rotation where it is fused) by covariance\n"
         "matching of the innovations; translation_sigma_*, measurement_sigma, rotation_sigma_deg\n"
         "and measurement_rotation_sigma_deg are then unused by the filter. fixed: those\n"
         "constants.");
  v.Field("forgetting", forgetting,
          "Forgetting factor b of the adaptive noise estimates (F13): they average over "
          "~1/(1-b) frames.");
  v.Field("max_rejections", max_rejections,
          "Consecutive gate rejections after which the filter restarts from the measurement\n"
          "(0 = never). Such a run means the prediction, not the measurements, is wrong; the\n"
          "restart resets the translation, the scale and, when adaptive, the process noise\n"
          "(logged).");
  v.Field("min_translation_norm", min_translation_norm,
          "Shorter translations (in their units) carry no usable direction or scale.");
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
