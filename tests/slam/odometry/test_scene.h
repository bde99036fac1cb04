// A small synthetic pseudo-RGB-D scene for the odometry and loop-detection tests: a textured,
// gently undulating surface (a heightfield z = h(x, y) in the world frame, ~40 mm in front of a
// camera at the identity, looking along +z) rendered by ray casting with exact z-depth.
#pragma once

#include <opencv2/core.hpp>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::testing {

struct SceneView {
  cv::Mat bgr;    // CV_8UC3
  cv::Mat depth;  // CV_32FC1 metres, 0 where the ray misses
};

// 320x256, fx = fy = 180, centred principal point (DESIGN.md's scene scale).
io::Intrinsics SceneIntrinsics();

class TexturedSurface {
 public:
  // texture_seed: the albedo pattern; textured = false gives a uniform albedo.
  explicit TexturedSurface(uint64_t texture_seed, bool textured = true);
  // Renders the view of a camera at world_from_cam. noise_sigma: Gaussian image noise (gray
  // levels, seeded by cv::theRNG()).
  SceneView Render(const geometry::Pose3& world_from_cam, const io::Intrinsics& intr,
                   double noise_sigma = 0.0) const;
  double Height(double x, double y) const;

 private:
  cv::Mat texture_;  // CV_32FC1 albedo in [0, 1]
  double texel_m_ = 1e-4;
};

}  // namespace bodyslam::testing
