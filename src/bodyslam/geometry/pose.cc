#include "bodyslam/geometry/pose.h"

#include <cmath>

#include "bodyslam/geometry/rotation.h"

namespace bodyslam::geometry {
namespace {

constexpr double kSmallAngle = 1e-4;  // series below this angle (radians), see rotation.cc

}  // namespace

Pose3 MakePose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Pose3 pose = Pose3::Identity();
  pose.linear() = R;
  pose.translation() = t;
  return pose;
}

Pose3 InversePose(const Pose3& pose) {
  const Eigen::Matrix3d Rt = pose.linear().transpose();
  return MakePose(Rt, -(Rt * pose.translation()));
}

Pose3 RelativePose(const Pose3& world_from_a, const Pose3& world_from_b) {
  return InversePose(world_from_a) * world_from_b;
}

Pose3 Orthonormalize(const Pose3& pose) {
  return MakePose(ProjectToSO3(pose.linear()), pose.translation());
}

double TranslationDistance(const Pose3& a, const Pose3& b) {
  return (a.translation() - b.translation()).norm();
}

double RotationDistance(const Pose3& a, const Pose3& b) {
  return RotationAngleBetween(a.linear(), b.linear());
}

Pose3 ExpSE3(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d rho = xi.head<3>();
  const Eigen::Vector3d omega = xi.tail<3>();
  const double theta2 = omega.squaredNorm();
  const double theta = std::sqrt(theta2);
  double b, c;  // V = I + b [w]x + c [w]x^2
  if (theta < kSmallAngle) {
    b = 0.5 - theta2 / 24.0;
    c = 1.0 / 6.0 - theta2 / 120.0;
  } else {
    b = (1.0 - std::cos(theta)) / theta2;
    c = (theta - std::sin(theta)) / (theta2 * theta);
  }
  const Eigen::Matrix3d K = Skew(omega);
  const Eigen::Matrix3d V = Eigen::Matrix3d::Identity() + b * K + c * K * K;
  return MakePose(ExpSO3(omega), V * rho);
}

Eigen::Matrix<double, 6, 1> LogSE3(const Pose3& pose) {
  const Eigen::Vector3d omega = LogSO3(pose.linear());
  const double theta2 = omega.squaredNorm();
  const double theta = std::sqrt(theta2);
  double d;  // V^-1 = I - 1/2 [w]x + d [w]x^2
  if (theta < kSmallAngle) {
    d = 1.0 / 12.0 + theta2 / 720.0;
  } else {
    const double a = std::sin(theta) / theta;
    const double b = (1.0 - std::cos(theta)) / theta2;
    d = (1.0 - a / (2.0 * b)) / theta2;
  }
  const Eigen::Matrix3d K = Skew(omega);
  const Eigen::Matrix3d V_inv = Eigen::Matrix3d::Identity() - 0.5 * K + d * K * K;
  Eigen::Matrix<double, 6, 1> xi;
  xi.head<3>() = V_inv * pose.translation();
  xi.tail<3>() = omega;
  return xi;
}

}  // namespace bodyslam::geometry
