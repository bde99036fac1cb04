#include "bodyslam/slam/graph/edge_covariance.h"

#include <Eigen/Cholesky>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::slam {

Matrix6d StepCovariance(const Eigen::Matrix3d& translation_covariance, double rotation_sigma_rad) {
  Matrix6d c = Matrix6d::Zero();
  c.topLeftCorner<3, 3>() = 0.5 * (translation_covariance + translation_covariance.transpose());
  c.bottomRightCorner<3, 3>() =
      rotation_sigma_rad * rotation_sigma_rad * Eigen::Matrix3d::Identity();
  return c;
}

Matrix6d InformationFromCovariance(const Matrix6d& covariance, double min_translation_sigma,
                                   double min_rotation_sigma) {
  if (!covariance.allFinite()) throw Error("pose graph: edge covariance has non-finite entries");
  Matrix6d c = 0.5 * (covariance + covariance.transpose());
  c.diagonal().head<3>().array() += min_translation_sigma * min_translation_sigma;
  c.diagonal().tail<3>().array() += min_rotation_sigma * min_rotation_sigma;
  const Eigen::LLT<Matrix6d> llt(c);
  if (llt.info() != Eigen::Success)
    throw Error("pose graph: edge covariance is not positive definite");
  const Matrix6d info = llt.solve(Matrix6d::Identity());
  return 0.5 * (info + info.transpose());
}

void EdgeCovarianceAccumulator::Reset() {
  kf_from_cur_ = geometry::Pose3::Identity();
  covariance_.setZero();
  steps_ = 0;
}

void EdgeCovarianceAccumulator::Add(const geometry::Pose3& prev_from_cur,
                                    const Matrix6d& step_covariance) {
  const Eigen::Matrix3d R_kp = kf_from_cur_.linear();
  Matrix6d J1 = Matrix6d::Identity();
  J1.topRightCorner<3, 3>() = -geometry::Skew(R_kp * prev_from_cur.translation());
  Matrix6d J2 = Matrix6d::Zero();
  J2.topLeftCorner<3, 3>() = R_kp;
  J2.bottomRightCorner<3, 3>() = R_kp;
  covariance_ = J1 * covariance_ * J1.transpose() + J2 * step_covariance * J2.transpose();
  covariance_ = 0.5 * (covariance_ + covariance_.transpose());
  kf_from_cur_ = geometry::Orthonormalize(kf_from_cur_ * prev_from_cur);
  ++steps_;
}

}  // namespace bodyslam::slam
