// Covariances of relative poses for the pose graph, in the convention of its residual
// (pose_graph.h): a 6-vector [delta_p (3, metres, in the first frame's axes);
// delta_theta (3, radians, a left perturbation in the first frame's axes)], i.e. for a_from_b
// with translation p and rotation R:  p = p_true + delta_p,  R = Exp(delta_theta) R_true.
#pragma once

#include <Eigen/Core>

#include "bodyslam/geometry/pose.h"

namespace bodyslam::slam {

using Matrix6d = Eigen::Matrix<double, 6, 6>;

// Block-diagonal covariance of one frame step: the UKF's translation covariance (m^2) and an
// isotropic rotation standard deviation (radians, e.g. CycleVO's rotation error per frame).
Matrix6d StepCovariance(const Eigen::Matrix3d& translation_covariance, double rotation_sigma_rad);

// Information = covariance^-1 after adding floor variances on the diagonal (min_translation_sigma
// in metres, min_rotation_sigma in radians), so that a near-zero covariance gives a large but
// finite weight. Throws bodyslam::Error when the covariance is not finite or not positive definite.
Matrix6d InformationFromCovariance(const Matrix6d& covariance, double min_translation_sigma = 1e-6,
                                   double min_rotation_sigma = 1e-6);

// Chains frame steps into one keyframe-to-frame relative pose and its covariance (first order):
// for kf_from_cur = kf_from_prev * prev_from_cur,
//   Sigma_kc = J1 Sigma_kp J1^T + J2 Sigma_pc J2^T,
//   J1 = [[I, -[R_kp p_pc]x], [0, I]],  J2 = blockdiag(R_kp, R_kp).
class EdgeCovarianceAccumulator {
 public:
  void Reset();  // kf_from_cur = identity, covariance = 0
  void Add(const geometry::Pose3& prev_from_cur, const Matrix6d& step_covariance);
  const geometry::Pose3& kf_from_cur() const { return kf_from_cur_; }
  const Matrix6d& covariance() const { return covariance_; }
  int steps() const { return steps_; }

 private:
  geometry::Pose3 kf_from_cur_ = geometry::Pose3::Identity();
  Matrix6d covariance_ = Matrix6d::Zero();
  int steps_ = 0;
};

}  // namespace bodyslam::slam
