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
  double min_depth_mm = 1;           // stored depth outside [min, max] mm becomes invalid (0)
  double max_depth_mm = 300;         // Endo-Depth's saturation depth
  double fps = 30;                   // timestamps (the folders carry none)
  double depth_unit_m = 1e-3;        // written PNG unit; 1e-3 keeps the millimetre values exactly
  std::filesystem::path intrinsics;  // intrinsics.txt to use; empty = searched (see hamlyn.cc)
  // The calibration is for an image this many times smaller (2 for rectified01's, which is for
  // half resolution); 1 = as stored. A warning says when intrinsics do not fit the images.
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
