// Helpers of the map tests: mesh topology checks and analytic depth renderers.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <map>
#include <opencv2/core.hpp>
#include <utility>

#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::slam::testing {

struct Topology {
  int64_t edges = 0;
  int64_t boundary_edges = 0;        // used by one triangle
  int64_t nonmanifold_edges = 0;     // used by more than two
  int64_t misoriented_edges = 0;     // two triangles traverse it in the same direction
  int64_t degenerate_triangles = 0;  // repeated vertex index
};

inline Topology MeshTopology(const io::Mesh& mesh) {
  std::map<std::pair<int, int>, std::pair<int, int>> count;  // (lo, hi) -> (lo->hi, hi->lo)
  Topology t;
  for (const auto& tri : mesh.triangles) {
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2]) ++t.degenerate_triangles;
    for (int j = 0; j < 3; ++j) {
      const int a = tri[j], b = tri[(j + 1) % 3];
      auto& c = count[{std::min(a, b), std::max(a, b)}];
      (a < b ? c.first : c.second)++;
    }
  }
  for (const auto& [edge, c] : count) {
    ++t.edges;
    const int n = c.first + c.second;
    if (n == 1) ++t.boundary_edges;
    if (n > 2) ++t.nonmanifold_edges;
    if (n == 2 && c.first != 1) ++t.misoriented_edges;
  }
  return t;
}

inline io::Intrinsics MakeIntrinsics(int width, int height, double f) {
  io::Intrinsics K;
  K.width = width;
  K.height = height;
  K.fx = K.fy = f;
  K.cx = 0.5 * (width - 1);
  K.cy = 0.5 * (height - 1);
  return K;
}

// z-depth of a sphere seen from world_from_cam (0 where the ray misses).
inline cv::Mat RenderSphereDepth(const io::Intrinsics& K, const geometry::Pose3& world_from_cam,
                                 const Eigen::Vector3d& centre, double radius) {
  cv::Mat depth(K.height, K.width, CV_32F, cv::Scalar(0));
  const Eigen::Vector3d o = world_from_cam.translation();
  for (int v = 0; v < K.height; ++v) {
    for (int u = 0; u < K.width; ++u) {
      const Eigen::Vector3d ray_cam((u - K.cx) / K.fx, (v - K.cy) / K.fy, 1.0);
      const Eigen::Vector3d dir = world_from_cam.linear() * ray_cam;  // z-component 1 in camera
      // |o + s dir - c|^2 = r^2
      const Eigen::Vector3d oc = o - centre;
      const double a = dir.squaredNorm(), b = 2 * dir.dot(oc),
                   c = oc.squaredNorm() - radius * radius;
      const double disc = b * b - 4 * a * c;
      if (disc < 0) continue;
      const double s = (-b - std::sqrt(disc)) / (2 * a);
      if (s > 0) depth.at<float>(v, u) = float(s);  // s is the z-depth since ray_cam.z = 1
    }
  }
  return depth;
}

// A camera at `eye` looking at `target` (OpenCV axes; `up_hint` roughly -y of the image).
inline geometry::Pose3 LookAt(const Eigen::Vector3d& eye, const Eigen::Vector3d& target,
                              const Eigen::Vector3d& up_hint) {
  const Eigen::Vector3d z = (target - eye).normalized();
  Eigen::Vector3d x = z.cross(up_hint);
  if (x.norm() < 1e-6) x = z.cross(Eigen::Vector3d::UnitX());
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d R;
  R.col(0) = x;
  R.col(1) = y;
  R.col(2) = z;
  return geometry::MakePose(R, eye);
}

}  // namespace bodyslam::slam::testing
