// Batched, differentiable quaternion <-> rotation-matrix conversions on torch tensors.
// Every name states the component order: Wxyz = (w, x, y, z), Xyzw = (x, y, z, w).
// Shapes: quaternions [..., 4], rotations [..., 3, 3]; any leading batch dims, any float dtype,
// any device. All functions are built from differentiable torch ops (autograd works through them).
#pragma once

#include <torch/torch.h>

namespace bodyslam::geometry {

// q / max(|q|, eps) along the last dim (eps keeps the gradient finite at q = 0).
torch::Tensor NormalizeQuaternion(const torch::Tensor& q, double eps = 1e-12);

// Rotation matrices of unit quaternions. The input is normalised first (NormalizeQuaternion),
// so any non-zero quaternion is accepted, as a pose network's raw output is.
torch::Tensor QuaternionWxyzToRotation(const torch::Tensor& q_wxyz);
torch::Tensor QuaternionXyzwToRotation(const torch::Tensor& q_xyzw);

// Unit quaternion (w, x, y, z) with w >= 0 of rotation matrices [..., 3, 3], by Shepperd's method
// done branch-free: the four candidate solutions are computed and the best-conditioned one
// (largest of w^2, x^2, y^2, z^2) is selected per element, so it is accurate and differentiable
// everywhere including 180-degree rotations.
torch::Tensor RotationToQuaternionWxyz(const torch::Tensor& R);
torch::Tensor RotationToQuaternionXyzw(const torch::Tensor& R);

// Reorders the last dim between the two conventions.
torch::Tensor QuaternionWxyzToXyzw(const torch::Tensor& q_wxyz);
torch::Tensor QuaternionXyzwToWxyz(const torch::Tensor& q_xyzw);

}  // namespace bodyslam::geometry
