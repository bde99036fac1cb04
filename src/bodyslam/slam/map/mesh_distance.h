// Point-to-triangle-mesh distances (for map accuracy/completeness, e.g. a TSDF mesh against the
// ground-truth surface of `bodyslam synth`, or against Open3D's mesh). Triangles are bucketed in a
// hashed uniform grid whose cell is the query radius, so a query visits 27 cells.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "bodyslam/io/ply.h"

namespace bodyslam::slam {

// The point of triangle (a, b, c) closest to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d ClosestPointOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                       const Eigen::Vector3d& b, const Eigen::Vector3d& c);

class MeshDistance {
 public:
  // Keeps a copy of the mesh's vertices and triangles. max_distance > 0 (metres).
  MeshDistance(const io::Mesh& mesh, double max_distance);

  // Distance from p to the nearest triangle, or max_distance when none is nearer.
  double Distance(const Eigen::Vector3d& p) const;
  // Distance() for each point, in parallel.
  std::vector<double> Distances(const std::vector<Eigen::Vector3f>& points) const;

  double max_distance() const { return max_distance_; }

 private:
  uint64_t CellKey(const Eigen::Vector3i& c) const;
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const;

  double max_distance_;
  std::vector<Eigen::Vector3d> vertices_;
  std::vector<Eigen::Vector3i> triangles_;
  std::unordered_map<uint64_t, std::vector<int32_t>> grid_;
};

}  // namespace bodyslam::slam
