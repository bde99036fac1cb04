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
  int frames = 300;           // number of frames
  int width = 320;            // image width in pixels
  int height = 256;           // image height in pixels
  double fx = 180, fy = 180;  // focal lengths in pixels
  double cx = -1, cy = -1;    // principal point; negative = image centre, (W - 1) / 2, (H - 1) / 2
  int64_t seed = 0;           // scene, trajectory and sensor-noise seed
  double fps = 30;            // frame rate (timestamps, video)
  double speed = 0.0025;      // camera motion along the centreline, metres per frame
  double wobble_deg = 8.0;    // amplitude of the camera's slow rotation wobble, degrees
  double wobble_period = 40.0;  // typical period of the wobble, frames
  double wobble_roll = 0.5;     // roll (about the view axis) amplitude, fraction of wobble_deg
  double camera_offset = 0.2;   // camera's distance from the centreline, fraction of the radius
  // forward: the camera advances speed metres per frame for the whole sequence.
  // back_and_forth: it advances for the first half and withdraws along the same path for the
  // second (looking forward all the time, like an endoscope pulled back), so frame k and frame
  // frames - 1 - k are taken at the same place (up to the wobble, which follows the frame
  // index): revisits for loop closure. Frame frames - 1 is back at frame 0's position.
  SynthPath path = SynthPath::kForward;

  // --- Tube geometry (metres) ---
  double curvature = 12.0;          // largest centreline curvature, 1/m (bend radius 1/curvature)
  double bend_wavelength = 0.25;    // typical wavelength of the centreline's bends
  double radius_min = 0.010;        // smallest lumen radius (between folds)
  double radius_max = 0.025;        // largest lumen radius
  double radius_wavelength = 0.12;  // typical length over which the radius varies
  double fold_amplitude = 0.25;     // how far a haustral fold narrows the lumen, fraction of radius
  double fold_spacing = 0.025;      // distance between haustral folds
  int fold_sharpness = 6;           // fold profile exponent: higher = thinner ridges
  double triangularity = 0.04;      // triangular cross-section (taeniae), fraction of radius
  double deformation_amplitude = 0;  // peristaltic wall motion, fraction of radius (0 = rigid)
  double deformation_period = 2.0;   // period of the wall motion, seconds

  // --- Appearance ---
  double texture_contrast = 0.3;   // mucosa mottling contrast (0 = flat colour)
  double vessel_density = 0.5;     // fraction of the wall carrying visible vessels (0..1)
  double vessel_contrast = 0.6;    // darkness of the vessels (0..1)
  double light_intensity = 4.0;    // exposure: white wall facing the camera at 10 mm
  double light_falloff = 2.0;      // distance exponent of the light falloff (2 = inverse square)
  double specular_strength = 1.2;  // Blinn-Phong specular weight (wet mucosa)
  double specular_shininess = 80;  // Blinn-Phong exponent
  double bump_strength = 0.7;      // shading-only micro relief (breaks highlights into glints)
  double vignetting = 0.5;         // brightness lost in the image corners (0..1)
  double noise_sigma = 0.006;      // Gaussian sensor noise, fraction of full scale
  // Per-frame light gain (auto-exposure, the light's output), a factor on the exposure written to
  // light_gain.txt: gain_k = exp(gain_drift * slow_k) * prod of the jumps before k. slow_k is a
  // seeded sum of sines in [-1, 1] with period gain_period frames; each of gain_jumps jumps
  // multiplies the gain by exp(+-gain_jump) (sign and frame seeded), ramped over 3 frames.
  double gain_drift = 0.0;
  double gain_period = 80.0;
  int gain_jumps = 0;
  double gain_jump = 0.3;
  double gamma = 2.2;  // display gamma

  // --- Outputs ---
  double max_depth = 0.3;          // rays stop here; no surface within it = depth 0, black
  double depth_unit_m = 1e-5;      // metres per depth PNG unit (0.655 m fits 16 bits)
  double mesh_resolution = 0.001;  // mesh.ply vertex spacing along and around the tube
  bool video = false;              // also write rgb.mp4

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
