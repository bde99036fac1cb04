#include "bodyslam/geometry/sim3.h"

#include "bodyslam/core/error.h"

namespace bodyslam::geometry {

Eigen::Vector3d Sim3::Apply(const Eigen::Vector3d& p) const {
  return scale * (rotation * p) + translation;
}

Pose3 Sim3::ApplyToPose(const Pose3& world_from_cam) const {
  return MakePose(rotation * world_from_cam.linear(),
                  scale * (rotation * world_from_cam.translation()) + translation);
}

Sim3 Sim3::Inverse() const {
  if (scale == 0.0) throw Error("Sim3::Inverse: scale is 0");
  Sim3 inv;
  inv.scale = 1.0 / scale;
  inv.rotation = rotation.transpose();
  inv.translation = -(inv.scale * (inv.rotation * translation));
  return inv;
}

Eigen::Matrix4d Sim3::Matrix() const {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = scale * rotation;
  m.topRightCorner<3, 1>() = translation;
  return m;
}

Sim3 Sim3::operator*(const Sim3& other) const {
  Sim3 out;
  out.scale = scale * other.scale;
  out.rotation = rotation * other.rotation;
  out.translation = scale * (rotation * other.translation) + translation;
  return out;
}

}  // namespace bodyslam::geometry
