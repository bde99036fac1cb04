// Rotations on Eigen: SO(3) projection, exponential/logarithm maps, angles and quaternions with
// the component order spelled out in every name (w-first vs x-first is a classic source of bugs).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace bodyslam::geometry {

inline constexpr double kDegToRad = 3.14159265358979323846 / 180.0;  // radians per degree

// The rotation nearest to `m` in the Frobenius norm (SVD: U diag(1, 1, det(U V^T)) V^T), so the
// result always has determinant +1. Use it after composing many poses or after a network's output.
Eigen::Matrix3d ProjectToSO3(const Eigen::Matrix3d& m);

// Rotation vector (axis * angle, angle in [0, pi]) of rotation matrix R. Robust near angle 0
// (first-order series) and near pi (axis from the symmetric part of R). R should be orthonormal.
Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R);

// Rotation matrix of rotation vector w (Rodrigues' formula with series expansions near 0).
Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w);

// Rotation angle of R in radians, in [0, pi]. evo's `lie_algebra.so3_log_angle` (used by its APE
// and RPE rotation metrics) is the norm of scipy's rotation vector; older evo used
// arccos(clamp((trace(R) - 1) / 2, -1, 1)). Both equal atan2(|vee(R - R^T)| / 2, (trace(R) - 1) /
// 2) for a rotation matrix, which is what this computes: it agrees with the arccos form to ~1e-8
// rad and, unlike arccos, keeps full precision near 0 and pi.
double RotationAngle(const Eigen::Matrix3d& R);

// Angle in radians, in [0, pi], of the rotation taking a to b (RotationAngle(a^T b)).
double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// Quaternions from components in a named order. Not normalised: call .normalized() if needed.
// (Eigen's own Quaterniond(w, x, y, z) constructor is w-first, but its coeffs() are x-first.)
Eigen::Quaterniond QuaternionFromWxyz(double w, double x, double y, double z);
Eigen::Quaterniond QuaternionFromXyzw(double x, double y, double z, double w);
// Components in a named order.
Eigen::Vector4d QuaternionToWxyz(const Eigen::Quaterniond& q);
Eigen::Vector4d QuaternionToXyzw(const Eigen::Quaterniond& q);

// q or -q, whichever has w >= 0 (ties broken on the first non-zero of x, y, z), so that equal
// rotations compare equal component-wise.
Eigen::Quaterniond CanonicalQuaternion(const Eigen::Quaterniond& q);

// 3x3 skew-symmetric matrix [v]_x with [v]_x u = v x u.
Eigen::Matrix3d Skew(const Eigen::Vector3d& v);

}  // namespace bodyslam::geometry
