#include "bodyslam/geometry/rotation.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace bodyslam::geometry {
namespace {

// Below this angle (radians) the Rodrigues coefficients use their Taylor series: the closed forms
// lose precision as sin(theta)/theta and (1 - cos(theta))/theta^2 cancel.
constexpr double kSmallAngle = 1e-4;

}  // namespace

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(),  //
      v.z(), 0, -v.x(),   //
      -v.y(), v.x(), 0;
  return m;
}

Eigen::Matrix3d ProjectToSO3(const Eigen::Matrix3d& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& U = svd.matrixU();
  const Eigen::Matrix3d& V = svd.matrixV();
  Eigen::Vector3d d(1.0, 1.0, (U * V.transpose()).determinant() < 0 ? -1.0 : 1.0);
  return U * d.asDiagonal() * V.transpose();
}

Eigen::Matrix3d ExpSO3(const Eigen::Vector3d& w) {
  const double theta2 = w.squaredNorm();
  const double theta = std::sqrt(theta2);
  double a, b;  // R = I + a [w]x + b [w]x^2
  if (theta < kSmallAngle) {
    a = 1.0 - theta2 / 6.0 + theta2 * theta2 / 120.0;
    b = 0.5 - theta2 / 24.0 + theta2 * theta2 / 720.0;
  } else {
    a = std::sin(theta) / theta;
    b = (1.0 - std::cos(theta)) / theta2;
  }
  const Eigen::Matrix3d K = Skew(w);
  return Eigen::Matrix3d::Identity() + a * K + b * K * K;
}

Eigen::Vector3d LogSO3(const Eigen::Matrix3d& R) {
  // Through the unit quaternion (Eigen picks the best-conditioned of Shepperd's four cases), so
  // the axis is well defined near pi, where R - R^T vanishes.
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  const Eigen::Vector3d v = q.vec();
  const double n = v.norm();
  // angle = 2 atan2(n, w); w_vec = v * angle / n, with the series of 2 atan(n/w)/n near n = 0.
  double factor;
  if (n < kSmallAngle) {
    const double w = q.w();
    factor = 2.0 / w * (1.0 - n * n / (3.0 * w * w));
  } else {
    factor = 2.0 * std::atan2(n, q.w()) / n;
  }
  return factor * v;
}

double RotationAngle(const Eigen::Matrix3d& R) {
  const double cos_angle = 0.5 * (R.trace() - 1.0);
  const Eigen::Vector3d vee(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double sin_angle = 0.5 * vee.norm();
  return std::atan2(sin_angle, cos_angle);  // in [0, pi] since sin_angle >= 0
}

double RotationAngleBetween(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RotationAngle(a.transpose() * b);
}

Eigen::Quaterniond QuaternionFromWxyz(double w, double x, double y, double z) {
  return Eigen::Quaterniond(w, x, y, z);  // Eigen's constructor is w-first
}

Eigen::Quaterniond QuaternionFromXyzw(double x, double y, double z, double w) {
  return Eigen::Quaterniond(w, x, y, z);
}

Eigen::Vector4d QuaternionToWxyz(const Eigen::Quaterniond& q) {
  return Eigen::Vector4d(q.w(), q.x(), q.y(), q.z());
}

Eigen::Vector4d QuaternionToXyzw(const Eigen::Quaterniond& q) {
  return Eigen::Vector4d(q.x(), q.y(), q.z(), q.w());
}

Eigen::Quaterniond CanonicalQuaternion(const Eigen::Quaterniond& q) {
  const double c[4] = {q.w(), q.x(), q.y(), q.z()};
  for (double v : c) {
    if (v > 0) return q;
    if (v < 0) return Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z());
  }
  return q;
}

}  // namespace bodyslam::geometry
