// Least-squares similarity between two point sets (Umeyama 1991), as evo's
// `evo.core.geometry.umeyama_alignment`.
#pragma once

#include <Eigen/Core>

#include "bodyslam/geometry/sim3.h"

namespace bodyslam::geometry {

// Finds s, R, t minimising sum_i ||dst_i - (s R src_i + t)||^2 over columns i; with
// with_scale = false, s is fixed to 1 (SE(3) alignment). Follows evo exactly: means, covariance
// dst_c src_c^T / n, SVD, reflection fix S = diag(1, 1, -1) when det(U) det(V) < 0,
// s = trace(D S) / sigma_src^2 with sigma_src^2 = mean squared distance of src to its mean.
// Throws bodyslam::Error when src and dst differ in size, hold fewer than 3 points, or when
// src has (numerically) zero variance or the covariance has rank < 2.
Sim3 Umeyama(const Eigen::Matrix3Xd& src, const Eigen::Matrix3Xd& dst, bool with_scale);

}  // namespace bodyslam::geometry
