// Rigid poses (SE(3)) as Eigen::Isometry3d, named by frames: `world_from_cam` maps camera points
// to world points (p_world = world_from_cam * p_cam).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bodyslam::geometry {

using Pose3 = Eigen::Isometry3d;

// Pose with rotation R and translation t (R is taken as given; see Orthonormalize).
Pose3 MakePose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

// a_from_b = inv(world_from_a) * world_from_b: camera b's pose in camera a's frame. With a the
// previous and b the current frame this is `prev_from_cur` (docs/architecture.md "Poses").
Pose3 RelativePose(const Pose3& world_from_a, const Pose3& world_from_b);

// The same pose with its rotation projected onto SO(3) (ProjectToSO3); translation unchanged.
Pose3 Orthonormalize(const Pose3& pose);

// Exact inverse of a rigid pose (R^T, -R^T t), cheaper and better-conditioned than a 4x4 inverse.
Pose3 InversePose(const Pose3& pose);

// Translation distance and rotation angle (radians, RotationAngle) between two poses.
double TranslationDistance(const Pose3& a, const Pose3& b);
double RotationDistance(const Pose3& a, const Pose3& b);

// SE(3) exponential / logarithm with the twist ordered [rho (translation part, 3); omega (3)].
Pose3 ExpSE3(const Eigen::Matrix<double, 6, 1>& xi);
Eigen::Matrix<double, 6, 1> LogSE3(const Pose3& pose);

}  // namespace bodyslam::geometry
