// C3VD (Colonoscopy 3D Video Dataset, Bobrow et al. 2023) sequence folders: NNNN_color.png,
// NNNN_depth.tiff, pose.txt (and meshes, normals, occlusion masks, which are not read); the
// Olympus CF-HQ190L fisheye calibration from camera_intrinsics.txt. Conventions in c3vd.cc.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/datasets/convert_util.h"

namespace bodyslam::datasets {

// The order of C3VD's stretch matrix (see C3vdOptions::stretch).
enum class Stretch { kRenderer, kLoader };
inline constexpr EnumName<Stretch> kStretchNames[] = {{"renderer", Stretch::kRenderer},
                                                      {"loader", Stretch::kLoader}};

struct C3vdOptions {
  std::filesystem::path intrinsics_file;
  std::vector<double> pinhole;
  bool undistort = true;
  double undistort_focal_scale = 1.0;
  double values_origin = 1;
  Stretch stretch = Stretch::kRenderer;
  double fps = 30;
  double depth_unit_m = 0.1 / 65535.0;
  void Visit(OptionVisitor& v);
  void Check() const;
};

// Scaramuzza omnidirectional intrinsics as stored in camera_intrinsics.txt.
struct OmniIntrinsics {
  int width = 0, height = 0;
  double cx = 0, cy = 0;
  double a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0;
  double c = 1, d = 0, e = 0;
  std::string layout;  // how the file was read (for source.yaml)
};
// Reads C3VDv2's camera_intrinsics.txt (`key = value` lines, `;` and `#` comments) or the first
// release's cfhq190l_omnidirectional_values.txt (positional `width height cx cy a0 a2 a3 a4 e f
// g`, or in the order its `_format.txt` names; e f g are C3VDv2's c d e, and cx, cy are shifted
// from `values_origin`-based to 0-based). Errors name `path:line`.
OmniIntrinsics ReadOmniIntrinsics(const std::filesystem::path& path, double values_origin = 1);
// The pinhole camera that matches the fisheye model at the image centre: fx = c * a0, fy = a0,
// cx, cy (see c3vd.cc). Away from the centre the fisheye bends rays more than this pinhole does.
io::Intrinsics PinholeApproximation(const OmniIntrinsics& omni);
// The pixel of camera point `X` (+z forward) under the fisheye model (C3VD's renderer,
// render/Render.cu forwardProjectVertex: the smallest positive root rho of a0 + a2 rho^2 +
// a3 rho^3 + a4 rho^4 = rho Z / |X, Y|, then [[c, e], [d, 1]] and the centre); nullopt when the
// ray has no image.
std::optional<Eigen::Vector2d> OmniProject(const OmniIntrinsics& omni, const Eigen::Vector3d& X);

bool LooksLikeC3vd(const std::filesystem::path& dir);

ConvertSummary ConvertC3vd(const std::filesystem::path& dir, const std::filesystem::path& out,
                           const C3vdOptions& options, const FrameSelection& selection);

}  // namespace bodyslam::datasets
