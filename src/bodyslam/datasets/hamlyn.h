// The rectified Hamlyn dataset as prepared by Recasens et al. (Endo-Depth-and-Motion): stereo
// video folders `rectifiedNN/` with left/right images and depth. Conventions in hamlyn.cc.
#pragma once

#include <filesystem>
#include <string>

#include "bodyslam/core/options.h"
#include "bodyslam/datasets/convert_util.h"

namespace bodyslam::datasets {

// left: image01 + depth01; right: image02 + depth02.
enum class HamlynCamera { kLeft, kRight };
inline constexpr EnumName<HamlynCamera> kHamlynCameraNames[] = {{"left", HamlynCamera::kLeft},
                                                                {"right", HamlynCamera::kRight}};

struct HamlynOptions {
  HamlynCamera camera = HamlynCamera::kLeft;
  double min_depth_mm = 1;
  double max_depth_mm = 300;
  double fps = 30;
  double depth_unit_m = 1e-3;
  std::filesystem::path intrinsics;
  double intrinsics_scale = 1;
  void Visit(OptionVisitor& v);
  void Check() const;
};

// True when `dir` looks like a rectified Hamlyn folder (image01/, color/ + intrinsics.txt, or a
// nested `rectifiedNN/rectifiedNN/`).
bool LooksLikeHamlyn(const std::filesystem::path& dir);

// Converts one rectified video folder into the sequence folder `out`: images, depth (mm ->
// m), the 3x3 intrinsics; Hamlyn has no poses. Errors name the file.
ConvertSummary ConvertHamlyn(const std::filesystem::path& dir, const std::filesystem::path& out,
                             const HamlynOptions& options, const FrameSelection& selection);

}  // namespace bodyslam::datasets
