// Similarity transforms p -> s R p + t, the result of Sim(3) trajectory alignment.
#pragma once

#include <Eigen/Core>

#include "bodyslam/geometry/pose.h"

namespace bodyslam::geometry {

struct Sim3 {
  double scale = 1.0;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d translation = Eigen::Vector3d::Zero();

  // s R p + t.
  Eigen::Vector3d Apply(const Eigen::Vector3d& p) const;
  // Applies the similarity to a camera pose the way evo aligns a trajectory (PoseTrajectory3D
  // .scale(s) then .transform(SE3(R, t))): rotation R * Rc, translation s R tc + t. The result is
  // still a rigid pose (the scale acts on positions only).
  Pose3 ApplyToPose(const Pose3& world_from_cam) const;
  // The inverse map p -> (1/s) R^T (p - t). Throws bodyslam::Error when scale is 0.
  Sim3 Inverse() const;
  // [[s R, t], [0, 1]].
  Eigen::Matrix4d Matrix() const;
  // this * other: the map p -> this.Apply(other.Apply(p)).
  Sim3 operator*(const Sim3& other) const;
};

}  // namespace bodyslam::geometry
