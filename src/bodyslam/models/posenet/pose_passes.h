// Pose-network inference in passes. The network under-reads large rotations (a gain of about 0.85
// on pitch and yaw, 0.5 on roll; docs/cyclevo_training.md, "Passes"). A second look at the pair,
// with the current frame turned back by the rotation read so far, reads most of what is left.
// Torch-free: the network is a function on crops.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <vector>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/models/posenet/frame_input.h"

namespace bodyslam::models {

// The passes that infer (pose.passes), training validation and ablation scoring run. One: a
// second pass brings the pitch / yaw gain to 1.0-1.1 and lowers the rotation error, but it moves
// the ATE both ways (docs/cyclevo_training.md, "Passes").
inline constexpr int kDefaultPosePasses = 1;

// prev_from_cur of `count` pairs of RGB uint8 crops (count x crop x crop x 3 each, row-major):
// one network forward.
using CropPoseFn =
    std::function<std::vector<geometry::Pose3>(const uint8_t* prev, const uint8_t* cur, int count)>;

// `out` (crop x crop x 3) = `crop_rgb` as a pinhole camera with the crop's intrinsics `camera`
// would see it after turning about its centre: a point X in the camera's frame lies at
// turned_from_cam * X in the turned one. Bilinear, edges replicated; lens distortion is not
// modelled (a rotation is then a homography, K R^T K^-1 from the turned pixel to the source).
void TurnCrop(const uint8_t* crop_rgb, int crop, const CropIntrinsics& camera,
              const Eigen::Matrix3d& turned_from_cam, uint8_t* out);

// `passes` (>= 1) forwards of `network` on `count` pairs. Pass 1 reads (prev, cur) and gives
// prev_from_cur = (R, t). Each later pass reads (prev, cur turned by R), whose camera has cur's
// centre and prev's orientation as far as R is right, and gives prev_from_turned = (R', t'); the
// estimate becomes (R' R, t'): the rotations compose, the translation is the last pass's.
std::vector<geometry::Pose3> EstimateInPasses(const CropPoseFn& network, const uint8_t* prev,
                                              const uint8_t* cur, int count, int crop,
                                              const CropIntrinsics& camera, int passes);

}  // namespace bodyslam::models
