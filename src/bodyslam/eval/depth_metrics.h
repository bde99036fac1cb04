// Depth metrics of monodepth2's `compute_errors`, with the masking, per-image median scaling and
// clamping of its `evaluate_depth.py` (as AF-SfMLearner and EndoDAC run it on SCARED / Hamlyn).
#pragma once

#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"

namespace bodyslam::eval {

struct DepthErrors {
  double abs_rel = 0;   // mean(|g - p| / g)
  double sq_rel = 0;    // mean((g - p)^2 / g)
  double rmse = 0;      // sqrt(mean((g - p)^2))
  double rmse_log = 0;  // sqrt(mean((log g - log p)^2))
  double a1 = 0;        // mean(max(g / p, p / g) < 1.25)
  double a2 = 0;        // ... < 1.25^2
  double a3 = 0;        // ... < 1.25^3
  size_t valid_pixels = 0;
  double scale_ratio = 1;  // median(g) / median(p) when median scaling is on, else 1
};

enum class DepthPreset { kNone, kHamlyn, kScared };
inline constexpr EnumName<DepthPreset> kDepthPresetNames[] = {{"none", DepthPreset::kNone},
                                                              {"hamlyn", DepthPreset::kHamlyn},
                                                              {"scared", DepthPreset::kScared}};
enum class MedianScaling { kAuto, kOn, kOff };
inline constexpr EnumName<MedianScaling> kMedianScalingNames[] = {
    {"auto", MedianScaling::kAuto}, {"on", MedianScaling::kOn}, {"off", MedianScaling::kOff}};

struct DepthEvalOptions {
  DepthPreset preset = DepthPreset::kNone;
  double min_depth = -1;
  double max_depth = -1;
  MedianScaling median_scaling = MedianScaling::kAuto;
  double pred_scale = 1.0;

  void Visit(OptionVisitor& v);
  void Check() const;
  // The options with min/max resolved against the preset.
  DepthEvalOptions Resolved() const;
  // Whether median scaling applies (median_scaling resolved against the preset).
  bool MedianScale() const;
};

// Errors of one image. gt and pred: single-channel float or double depth in metres; pred is
// resized (bilinear) to gt's size when they differ. Pixels with non-finite values are masked out.
// Returns nullopt when no pixel passes the mask (the peers skip such images).
std::optional<DepthErrors> ComputeDepthErrors(const cv::Mat& gt, const cv::Mat& pred,
                                              const DepthEvalOptions& options);

struct DepthImageResult {
  std::string name;  // file name relative to the folder
  DepthErrors errors;
};
struct DepthEvalResult {
  std::vector<DepthImageResult> per_image;
  DepthErrors mean;    // arithmetic means over images (valid_pixels summed, scale_ratio median)
  size_t skipped = 0;  // images with no valid pixel
};

// Means over images, as evaluate_depth.py averages them (errors.mean(0)).
DepthErrors MeanDepthErrors(const std::vector<DepthImageResult>& per_image);

// Evaluates two folders of depth maps paired by file name stem. A folder may be a sequence folder
// (its depth/ is used, and intrinsics.yaml's depth_unit_m for 16-bit PNGs) or a plain folder of
// depth files: 16-bit PNGs (x depth_unit_m, 0 = invalid) or float images (.exr/.tiff, metres).
// `gt_unit_m` / `pred_unit_m` <= 0 mean "from intrinsics.yaml, else 1e-3" (millimetre PNGs).
// Throws Error naming the folder/file when a folder has no depth files or a gt has no prediction.
DepthEvalResult EvaluateDepthFolders(const std::filesystem::path& gt_dir,
                                     const std::filesystem::path& pred_dir,
                                     const DepthEvalOptions& options, double gt_unit_m = 0,
                                     double pred_unit_m = 0);

}  // namespace bodyslam::eval
