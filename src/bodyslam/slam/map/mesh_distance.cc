#include "bodyslam/slam/map/mesh_distance.h"

#include <algorithm>
#include <cmath>
#include <opencv2/core/utility.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/slam/map/block_hash.h"

namespace bodyslam::slam {

Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  }
  const double denom = 1.0 / (va + vb + vc);
  if (!std::isfinite(denom)) return a;  // degenerate triangle
  return a + ab * (vb * denom) + ac * (vc * denom);
}

MeshDistance::MeshDistance(const io::Mesh& mesh, double max_distance)
    : max_distance_(max_distance), triangles_(mesh.triangles) {
  if (!(max_distance > 0)) throw Error("MeshDistance: max_distance must be > 0");
  vertices_.reserve(mesh.vertices.size());
  for (const auto& v : mesh.vertices) vertices_.push_back(v.cast<double>());
  for (size_t t = 0; t < triangles_.size(); ++t) {
    const auto& tri = triangles_[t];
    Eigen::Vector3d lo = vertices_[size_t(tri[0])], hi = lo;
    for (int j = 1; j < 3; ++j) {
      lo = lo.cwiseMin(vertices_[size_t(tri[j])]);
      hi = hi.cwiseMax(vertices_[size_t(tri[j])]);
    }
    const Eigen::Vector3i c0 = Cell(lo), c1 = Cell(hi);
    for (int z = c0.z(); z <= c1.z(); ++z) {
      for (int y = c0.y(); y <= c1.y(); ++y) {
        for (int x = c0.x(); x <= c1.x(); ++x) {
          grid_[CellKey(Eigen::Vector3i(x, y, z))].push_back(int32_t(t));
        }
      }
    }
  }
}

uint64_t MeshDistance::CellKey(const Eigen::Vector3i& c) const { return PackBlockKey(c); }

Eigen::Vector3i MeshDistance::Cell(const Eigen::Vector3d& p) const {
  return (p / max_distance_).array().floor().cast<int>();
}

double MeshDistance::Distance(const Eigen::Vector3d& p) const {
  double best2 = max_distance_ * max_distance_;
  const Eigen::Vector3i c = Cell(p);
  for (int dz = -1; dz <= 1; ++dz) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        const auto it = grid_.find(CellKey(c + Eigen::Vector3i(dx, dy, dz)));
        if (it == grid_.end()) continue;
        for (int32_t t : it->second) {
          const auto& tri = triangles_[size_t(t)];
          const Eigen::Vector3d q = ClosestPointOnTriangle(
              p, vertices_[size_t(tri[0])], vertices_[size_t(tri[1])], vertices_[size_t(tri[2])]);
          best2 = std::min(best2, (q - p).squaredNorm());
        }
      }
    }
  }
  return std::sqrt(best2);
}

std::vector<double> MeshDistance::Distances(const std::vector<Eigen::Vector3f>& points) const {
  std::vector<double> out(points.size());
  cv::parallel_for_(cv::Range(0, int(points.size())), [&](const cv::Range& r) {
    for (int i = r.start; i < r.end; ++i)
      out[size_t(i)] = Distance(points[size_t(i)].cast<double>());
  });
  return out;
}

}  // namespace bodyslam::slam
