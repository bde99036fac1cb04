#include "bodyslam/geometry/pose.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/geometry/sim3.h"

namespace bodyslam::geometry {
namespace {

Pose3 RandomPose(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  const Eigen::Quaterniond q = Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
  return MakePose(q.toRotationMatrix(), Eigen::Vector3d(n(rng), n(rng), n(rng)));
}

TEST(Pose, RelativePoseIsPrevFromCur) {
  std::mt19937 rng(10);
  const Pose3 world_from_prev = RandomPose(rng);
  const Pose3 world_from_cur = RandomPose(rng);
  const Pose3 prev_from_cur = RelativePose(world_from_prev, world_from_cur);
  // world_from_prev * prev_from_cur == world_from_cur.
  EXPECT_TRUE((world_from_prev * prev_from_cur).matrix().isApprox(world_from_cur.matrix(), 1e-12));
  // A point in the current camera maps to the previous camera consistently.
  const Eigen::Vector3d point_in_cur(0.1, -0.2, 1.5);
  const Eigen::Vector3d via_world = world_from_prev.inverse() * (world_from_cur * point_in_cur);
  EXPECT_TRUE((prev_from_cur * point_in_cur).isApprox(via_world, 1e-12));
}

TEST(Pose, InverseAndOrthonormalize) {
  std::mt19937 rng(11);
  const Pose3 p = RandomPose(rng);
  EXPECT_TRUE((InversePose(p) * p).matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-12));
  Pose3 drifted = p;
  drifted.linear() *= 1.001;
  drifted.linear()(0, 1) += 1e-3;
  const Pose3 fixed = Orthonormalize(drifted);
  EXPECT_LT((fixed.linear().transpose() * fixed.linear() - Eigen::Matrix3d::Identity()).norm(),
            1e-12);
  EXPECT_NEAR(fixed.linear().determinant(), 1.0, 1e-12);
  EXPECT_EQ(fixed.translation(), p.translation());
  EXPECT_LT(RotationDistance(fixed, p), 2e-3);
}

TEST(Pose, ExpLogSE3RoundTrip) {
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  for (double scale : {1e-9, 1e-5, 0.1, 1.0, 2.5}) {
    for (int i = 0; i < 20; ++i) {
      Eigen::Matrix<double, 6, 1> xi;
      for (int k = 0; k < 6; ++k) xi(k) = n(rng) * scale;
      if (xi.tail<3>().norm() > 3.0) continue;
      const Pose3 T = ExpSE3(xi);
      EXPECT_LT((LogSE3(T) - xi).norm(), 1e-9 * std::max(1.0, xi.norm())) << "scale " << scale;
    }
  }
  // Pure translation.
  Eigen::Matrix<double, 6, 1> xi = Eigen::Matrix<double, 6, 1>::Zero();
  xi.head<3>() << 1, 2, 3;
  EXPECT_TRUE(ExpSE3(xi).translation().isApprox(Eigen::Vector3d(1, 2, 3)));
}

TEST(Sim3, ApplyInverseAndPose) {
  Sim3 s;
  s.scale = 2.5;
  s.rotation = ExpSO3(Eigen::Vector3d(0.1, 0.2, -0.3));
  s.translation = Eigen::Vector3d(1, -2, 0.5);
  const Eigen::Vector3d p(0.3, 0.4, -1.2);
  EXPECT_TRUE(s.Apply(p).isApprox(s.scale * s.rotation * p + s.translation));
  EXPECT_TRUE(s.Inverse().Apply(s.Apply(p)).isApprox(p, 1e-14));
  EXPECT_TRUE((s * s.Inverse()).Matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-14));
  const Eigen::Vector4d ph(p.x(), p.y(), p.z(), 1.0);
  EXPECT_TRUE((s.Matrix() * ph).head<3>().isApprox(s.Apply(p)));
  // evo: scale positions, then rigid transform; the camera centre moves like a point.
  const Pose3 cam = MakePose(ExpSO3(Eigen::Vector3d(0, 0.5, 0)), Eigen::Vector3d(1, 1, 1));
  const Pose3 aligned = s.ApplyToPose(cam);
  EXPECT_TRUE(aligned.translation().isApprox(s.Apply(cam.translation())));
  EXPECT_TRUE(aligned.linear().isApprox(s.rotation * cam.linear()));
  Sim3 zero;
  zero.scale = 0;
  EXPECT_THROW(zero.Inverse(), Error);
}

}  // namespace
}  // namespace bodyslam::geometry
