// The camera path, per-frame rendering and the ground-truth mesh of `bodyslam synth`. Internal to
// sim: RenderSynthetic (synth.h) is the public entry point; the tests use these pieces directly.
#pragma once

#include <cstdint>
#include <limits>
#include <opencv2/core.hpp>
#include <vector>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/sim/tube.h"

namespace bodyslam::sim {

struct CameraState {
  double s = 0;     // arc length of the centreline point the camera flies past
  double time = 0;  // seconds (frame / fps): the wall's deformation phase
  geometry::Pose3 scene_from_cam = geometry::Pose3::Identity();  // OpenCV camera axes
  double gain = 1.0;  // light gain of the frame (SynthOptions::gain_*)
};

// One camera per frame: on (or offset from) the centreline at s0 + k * speed, looking along the
// tangent, rotated by the seeded wobble. Throws Error when a camera would leave the lumen.
std::vector<CameraState> MakeTrajectory(const TubeScene& scene, const SynthOptions& options);

struct RenderedFrame {
  cv::Mat bgr;    // CV_8UC3
  cv::Mat depth;  // CV_32FC1 z-depth in metres, 0 = no wall within max_depth
  double s_min = std::numeric_limits<double>::infinity();  // arc-length range of the visible wall
  double s_max = -std::numeric_limits<double>::infinity();
};

// Ray casts every pixel (rows in parallel). The sensor noise is a pure function of noise_seed and
// the row, so the result does not depend on the thread count.
RenderedFrame RenderFrame(const TubeScene& scene, const SynthOptions& options,
                          const CameraState& camera, uint64_t noise_seed);

// The wall at time 0 over arc lengths [s_lo, s_hi] (plus two rings of margin) as a triangle grid
// of spacing mesh_resolution, with inward normals and sRGB albedo colours, mapped by
// world_from_scene.
io::Mesh BuildMesh(const TubeScene& scene, const SynthOptions& options, double s_lo, double s_hi,
                   const geometry::Pose3& world_from_scene);

}  // namespace bodyslam::sim
