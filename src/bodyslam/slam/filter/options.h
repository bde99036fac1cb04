// Options of the scale filter (config section `ukf`). Equation numbers (F1)..(F8) refer to the
// comments in propagator.h (process model), updater.h (measurement model) and ukf.h (sigma points).
#pragma once

#include "bodyslam/core/options.h"

namespace bodyslam::slam {

enum class UkfModel { kPaper, kScale };
inline constexpr EnumName<UkfModel> kUkfModelNames[] = {{"paper", UkfModel::kPaper},
                                                        {"scale", UkfModel::kScale}};

// Where the rotation of M_k comes from (F9, F10).
enum class RotationSource { kNetwork, kFused, kMeasured };
inline constexpr EnumName<RotationSource> kRotationSourceNames[] = {
    {"network", RotationSource::kNetwork},
    {"fused", RotationSource::kFused},
    {"measured", RotationSource::kMeasured}};

enum class NoiseMode { kAdaptive, kFixed };
inline constexpr EnumName<NoiseMode> kNoiseModeNames[] = {{"adaptive", NoiseMode::kAdaptive},
                                                          {"fixed", NoiseMode::kFixed}};

struct UkfOptions {
  // `paper`: state t (3), prediction t_k = s_{k-1} u_k with s carried from the last update (F4).
  // `scale`: state [t (3), log s], log s a random walk (F5). `scale` is the default
  // (docs/architecture.md).
  UkfModel model = UkfModel::kScale;

  // Merwe scaled sigma points (F1): spread alpha, prior-knowledge beta (2 = Gaussian), kappa.
  // alpha = 1, kappa = 0 gives 2n points of weight 1/(2n) and a zero-weight centre for the mean:
  // every covariance weight but the centre's is positive, so the covariances stay PSD.
  double alpha = 1.0;
  double beta = 2.0;
  double kappa = 0.0;

  // Scale (metres per network unit) used before the first measurement has initialised it.
  double initial_scale = 1.0;
  // Standard deviation of log s right after its initialisation from the first measurement,
  // s_0 = |z_0| / |u_0| (`scale` model; the `paper` model carries s without an uncertainty).
  double initial_log_scale_sigma = 0.3;

  // Process noise Q on the predicted translation (F6), per axis:
  // sigma_t = translation_sigma_rel * |t_pred| + translation_sigma_abs (metres). The relative
  // part models CycleVO's direction and length errors (0.15 ~ 8.6 degrees of direction error: a
  // cautious default; measure CycleVO's error on synthetic sequences and set it from that), the
  // absolute part keeps Q > 0 at rest.
  double translation_sigma_rel = 0.15;
  double translation_sigma_abs = 1e-4;
  // Random-walk standard deviation of log s per frame (`scale` model, F5).
  double log_scale_sigma = 0.02;

  // Measurement noise R (F7): per-axis standard deviation (metres) of a measurement of nominal
  // quality (reference_inliers inliers at reference_rmse_px reprojection RMSE). Measured on a
  // 40-frame `bodyslam synth` sequence (seed 11, 2.5 mm per frame, exact depth): ORB PnP per-axis
  // error 0.083 mm at 212 inliers / 1.0 px (F8 gives 0.14 mm), SIFT 0.019 mm at 343 / 0.6 px
  // (F8: 0.09 mm), rgbd 0.33 mm (F8: 0.14 mm, an underestimate: the ORB-based score does not see
  // the dense method's photometric errors under the moving light).
  double measurement_sigma = 2e-4;
  // Scale R with the measurement's quality (F8); false = R fixed at measurement_sigma^2 I.
  bool quality_scaling = true;
  double reference_inliers = 100;
  double reference_rmse_px = 1.0;
  // Clamp of the quality factor of R (F8).
  double min_noise_factor = 0.01;
  double max_noise_factor = 100.0;

  // Rotation of M_k (F9, rotation_fusion.h). `network`: CycleVO's R_k as it is (the paper's
  // formulation: the filter corrects the translation only). `fused`: CycleVO's R_k and the
  // measured rotation combined by their covariances (a Kalman update on SO(3)'s tangent space).
  // `measured`: the measured rotation where there is a measurement, CycleVO's elsewhere (F10):
  // for a network whose rotation error is a slowly varying bias rather than white noise (the
  // shipped checkpoint predicts almost no rotation, so its error is the true rotation itself,
  // lag-1 autocorrelation 0.99): weighting it by its per-frame error treats the bias as
  // independent noise, and the share of it that enters every frame integrates into drift.
  RotationSource rotation = RotationSource::kNetwork;
  // Per-axis standard deviation (degrees) of CycleVO's relative-rotation error per frame, and of
  // a measured rotation of nominal quality (scaled like R by the quality factor, F8).
  double rotation_sigma_deg = 1.0;
  double measurement_rotation_sigma_deg = 0.1;

  // Innovation gate (Mahalanobis): a translation measurement whose normalised innovation squared
  // (chi-square, 3 dof: 7.81 = 95%, 11.34 = 99%) exceeds this is rejected and the step is
  // prediction-only for the translation (the rotation does not depend on it). 0 = no gate.
  double gate_chi2 = 0.0;

  // Where the noise levels come from. `adaptive` (default): estimated online from the inputs
  // themselves, per sequence (adaptive_noise.h, F11-F15): the measurement's from its own second
  // differences, the network's (translation, and rotation where it is fused) by covariance
  // matching of the innovations; translation_sigma_*, measurement_sigma, rotation_sigma_deg and
  // measurement_rotation_sigma_deg are then unused by the filter. `fixed`: those constants.
  NoiseMode noise = NoiseMode::kAdaptive;
  // Forgetting factor b of the adaptive estimates (F13): they average over ~1 / (1 - b) frames.
  double forgetting = 0.98;
  // A run of this many consecutive measurements rejected by the gate means the prediction, not
  // the measurements, is wrong: the filter restarts from the measurement (translation, scale and,
  // when adaptive, the process noise; logged). 0 = never.
  int max_rejections = 5;

  // Translations shorter than this (in their units) carry no usable direction or scale.
  double min_translation_norm = 1e-9;

  void Visit(bodyslam::OptionVisitor& v);
  // Throws ConfigError naming the key of the first invalid value.
  void Check() const;
};

}  // namespace bodyslam::slam
