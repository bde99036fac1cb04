// `bodyslam synth`: a synthetic colonoscopy renderer with exact ground truth.
//
// The scene is a colon-like tube: a smooth random centreline (bends from the seed), a radius that
// varies along its length (radius_min..radius_max), haustral folds (periodic inward ridges,
// interrupted at three taeniae), a slightly triangular cross-section and a procedural pinkish-red
// mucosa texture with darker branching vessels, attached to surface coordinates (arc length s,
// angle theta) so it moves with the surface. A point light sits at the camera (inverse-square
// falloff by default) with Blinn-Phong highlights on the wet wall, vignetting, gamma and seeded
// Gaussian sensor noise. The camera flies along the lumen (speed metres per frame), looking along
// the centreline's tangent with a slow seeded rotation wobble.
//
// Ground truth is exact: every pixel is ray cast against the implicit surface (distance to the
// centreline minus radius(s, theta)), with conservative steps and a bracketed root refinement to
// 1e-7 m, and depth is z-depth along the optical axis (OpenCV camera: x right, y down, z forward).
// The only losses are the depth PNG's quantisation (depth_unit_m) and float rounding.
//
// Output folder (the sequence format of docs/architecture.md plus the surface):
//   rgb/%06d.png, depth/%06d.png (16-bit, metres = value * depth_unit_m, 0 = no surface within
//   max_depth), groundtruth.txt (TUM world_from_cam; world = the first camera's frame, so the first
//   pose is exactly the identity; timestamps = frame / fps), intrinsics.yaml, mesh.ply (binary:
//   the tube surface seen by the camera as triangles with inward normals and albedo colours, in the
//   same world frame) and, with `video`, rgb.mp4 (the rgb frames at fps).
// With deformation_amplitude > 0 the wall moves over time: depth and images follow the moving
// wall, while mesh.ply is the surface at time 0 (frame 0).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "bodyslam/core/options.h"

namespace bodyslam::sim {

enum class SynthPath { kForward, kBackAndForth };
inline constexpr EnumName<SynthPath> kSynthPathNames[] = {
    {"forward", SynthPath::kForward}, {"back_and_forth", SynthPath::kBackAndForth}};

struct SynthOptions {
  // --- Sequence and camera ---
  int frames = 300;
  int width = 320;
  int height = 256;
  double fx = 180, fy = 180;
  double cx = -1, cy = -1;
  int64_t seed = 0;
  double fps = 30;
  double speed = 0.0025;
  double wobble_deg = 8.0;
  double wobble_period = 40.0;
  double wobble_roll = 0.5;
  double camera_offset = 0.2;
  SynthPath path = SynthPath::kForward;

  // --- Tube geometry (metres) ---
  double curvature = 12.0;
  double bend_wavelength = 0.25;
  double radius_min = 0.010;
  double radius_max = 0.025;
  double radius_wavelength = 0.12;
  double fold_amplitude = 0.25;
  double fold_spacing = 0.025;
  int fold_sharpness = 6;
  double triangularity = 0.04;
  double deformation_amplitude = 0;
  double deformation_period = 2.0;

  // --- Appearance ---
  double texture_contrast = 0.3;
  double vessel_density = 0.5;
  double vessel_contrast = 0.6;
  double light_intensity = 4.0;
  double light_falloff = 2.0;
  double specular_strength = 1.2;
  double specular_shininess = 80;
  double bump_strength = 0.7;
  double vignetting = 0.5;
  double noise_sigma = 0.006;
  double gain_drift = 0.0;
  double gain_period = 80.0;
  int gain_jumps = 0;
  double gain_jump = 0.3;
  double gamma = 2.2;

  // --- Outputs ---
  double max_depth = 0.3;
  double depth_unit_m = 1e-5;
  double mesh_resolution = 0.001;
  bool video = false;

  void Visit(bodyslam::OptionVisitor& v);
  // Throws ConfigError naming the key of the first invalid value.
  void Check() const;

  // Principal point with the defaults resolved.
  double ResolvedCx() const { return cx < 0 ? 0.5 * (width - 1) : cx; }
  double ResolvedCy() const { return cy < 0 ? 0.5 * (height - 1) : cy; }
};

struct SynthSummary {
  std::filesystem::path out;
  int frames = 0;
  double path_length_m = 0;                 // sum of the camera's frame-to-frame translations
  double min_depth_m = 0, max_depth_m = 0;  // over all valid depth pixels
  double invalid_fraction = 0;              // pixels with no surface within max_depth (depth 0)
  double seconds = 0;                       // wall-clock time of the whole job
  int mesh_vertices = 0, mesh_triangles = 0;
};

// Renders the sequence into `out` (created when missing; frames of an earlier render there are
// removed first, and so is rgb.mp4 when `video` is off; other files are left alone) with a
// progress bar on stderr. Checks the options first (ConfigError). Throws Error when the scene
// cannot be built (e.g. the camera would leave the lumen) or an output cannot be written.
SynthSummary RenderSynthetic(const SynthOptions& options, const std::filesystem::path& out);

}  // namespace bodyslam::sim
