#include "bodyslam/slam/map/marching_cubes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bodyslam/slam/map/tsdf_volume.h"
#include "map_test_util.h"

namespace bodyslam::slam {
namespace {

using testing::MeshTopology;

TEST(MarchingCubesTables, EveryCaseTriangulatesItsCrossingEdges) {
  const MarchingCubesTables& t = GetMarchingCubesTables();
  for (int cube = 0; cube < 256; ++cube) {
    // Triangles use exactly the crossing edges, each vertex's edge in the mask.
    uint16_t used = 0;
    int n = 0;
    for (int k = 0; t.triangles[cube][k] >= 0; ++k, ++n)
      used |= uint16_t(1u << t.triangles[cube][k]);
    EXPECT_EQ(used, t.edge_mask[cube]) << "case " << cube;
    EXPECT_EQ(n % 3, 0) << "case " << cube;
    // Complementary cases cut the same edges.
    EXPECT_EQ(t.edge_mask[cube], t.edge_mask[255 - cube]);
  }
  EXPECT_EQ(t.triangles[0][0], -1);
  EXPECT_EQ(t.triangles[255][0], -1);
  // One inside corner: one triangle.
  for (int c = 0; c < 8; ++c) EXPECT_EQ(t.triangles[1 << c][3], -1) << "corner " << c;
}

TEST(MarchingCubes, RandomFieldGivesClosedConsistentlyOrientedMesh) {
  // Random signs inside a box whose border is outside: every ambiguous face configuration
  // occurs, and the surface must still close up with consistent orientation.
  TsdfOptions o;
  o.voxel_size = 1.0;
  o.truncation = 2.0;
  o.integrate_color = false;
  TsdfVolume volume(o);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::vector<double> field(20 * 20 * 20);
  for (auto& f : field) f = uni(rng);
  auto sdf = [&field](const Eigen::Vector3d& p) {
    const int x = int(std::lround(p.x())), y = int(std::lround(p.y())), z = int(std::lround(p.z()));
    if (x <= 0 || y <= 0 || z <= 0 || x >= 19 || y >= 19 || z >= 19) return 1.0;
    return field[size_t((z * 20 + y) * 20 + x)];
  };
  volume.IntegrateSdf(
      sdf, Eigen::AlignedBox3d(Eigen::Vector3d(-3, -3, -3), Eigen::Vector3d(22, 22, 22)));
  const io::Mesh mesh = volume.ExtractMesh();
  ASSERT_GT(mesh.triangles.size(), 5000u);
  const auto topo = MeshTopology(mesh);
  EXPECT_EQ(topo.boundary_edges, 0);
  EXPECT_EQ(topo.nonmanifold_edges, 0);
  EXPECT_EQ(topo.misoriented_edges, 0);
  EXPECT_EQ(topo.degenerate_triangles, 0);
}

// Exact sphere SDF sampled at voxel centres. With exact corner values, the linearly
// interpolated vertex p on an edge of length h satisfies |f(p)| <= max f'' h^2 / 8 with
// f = |x - c| - R convex along the edge and f'' <= 1 / R, so | |p - c| - R | <= h^2 / (8R):
// 0.0125 voxels at R = 10 voxels. The test allows 0.02 voxels (float storage of the tsdf and
// positions adds ~1e-6 relative).
TEST(MarchingCubes, AnalyticSphereIsClosedAndOnTheSphere) {
  TsdfOptions o;
  o.voxel_size = 0.001;
  o.integrate_color = false;
  TsdfVolume volume(o);
  const Eigen::Vector3d c(0.0013, -0.0021, 0.0507);  // off the voxel grid and across blocks
  const double R = 0.010;
  volume.IntegrateSdf([&](const Eigen::Vector3d& p) { return (p - c).norm() - R; },
                      Eigen::AlignedBox3d(c.array() - 0.02, c.array() + 0.02));
  const io::Mesh mesh = volume.ExtractMesh();
  ASSERT_GT(mesh.vertices.size(), 1000u);
  const auto topo = MeshTopology(mesh);
  EXPECT_EQ(topo.boundary_edges, 0);
  EXPECT_EQ(topo.nonmanifold_edges, 0);
  EXPECT_EQ(topo.misoriented_edges, 0);
  double max_err = 0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d p = mesh.vertices[i].cast<double>();
    max_err = std::max(max_err, std::abs((p - c).norm() - R));
    // Normals point outwards (towards positive distance, free space).
    EXPECT_GT(mesh.normals[i].cast<double>().dot((p - c).normalized()), 0.99) << "vertex " << i;
  }
  EXPECT_LT(max_err, 0.02 * o.voxel_size);
  // Triangles wind counter-clockwise seen from outside.
  int outward = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices[t[0]].cast<double>(),
                          b = mesh.vertices[t[1]].cast<double>(),
                          d = mesh.vertices[t[2]].cast<double>();
    outward += (b - a).cross(d - a).dot((a + b + d) / 3 - c) > 0;
  }
  EXPECT_EQ(outward, int(mesh.triangles.size()));
  // Euler characteristic of a sphere: V - E + F = 2.
  EXPECT_EQ(int64_t(mesh.vertices.size()) - topo.edges + int64_t(mesh.triangles.size()), 2);
}

}  // namespace
}  // namespace bodyslam::slam
