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
  UkfModel model = UkfModel::kScale;

  double alpha = 1.0;
  double beta = 2.0;
  double kappa = 0.0;

  double initial_scale = 1.0;
  double initial_log_scale_sigma = 0.3;

  double translation_sigma_rel = 0.15;
  double translation_sigma_abs = 1e-4;
  double log_scale_sigma = 0.02;

  double measurement_sigma = 2e-4;
  bool quality_scaling = true;
  double reference_inliers = 100;
  double reference_rmse_px = 1.0;
  double min_noise_factor = 0.01;
  double max_noise_factor = 100.0;

  RotationSource rotation = RotationSource::kNetwork;
  double rotation_sigma_deg = 1.0;
  double measurement_rotation_sigma_deg = 0.1;

  double gate_chi2 = 0.0;

  NoiseMode noise = NoiseMode::kAdaptive;
  double forgetting = 0.98;
  int max_rejections = 5;

  double min_translation_norm = 1e-9;

  void Visit(bodyslam::OptionVisitor& v);
  // Throws ConfigError naming the key of the first invalid value.
  void Check() const;
};

}  // namespace bodyslam::slam
