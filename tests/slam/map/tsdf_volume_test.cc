#include "bodyslam/slam/map/tsdf_volume.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>
#include <opencv2/core/utility.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/slam/map/marching_cubes.h"
#include "map_test_util.h"

namespace bodyslam::slam {
namespace {

using testing::LookAt;
using testing::MakeIntrinsics;
using testing::MeshTopology;
using testing::RenderSphereDepth;

TEST(TsdfOptions, CheckNamesTheKey) {
  TsdfOptions o;
  EXPECT_NO_THROW(o.Check());
  EXPECT_DOUBLE_EQ(o.ResolvedTruncation(), 0.004);
  o.block_size = 6;
  try {
    o.Check();
    FAIL() << "block_size 6 accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "block_size");
  }
  o = TsdfOptions();
  o.voxel_size = 0;
  EXPECT_THROW(TsdfVolume{o}, ConfigError);
  o = TsdfOptions();
  o.max_depth = o.min_depth;
  EXPECT_THROW(o.Check(), ConfigError);
}

TEST(TsdfVolume, RejectsMismatchedFrames) {
  TsdfVolume volume;
  const io::Intrinsics K = MakeIntrinsics(32, 24, 30);
  const geometry::Pose3 I = geometry::Pose3::Identity();
  EXPECT_THROW(volume.Integrate(cv::Mat(24, 32, CV_64F, cv::Scalar(0.05)), {}, K, I), Error);
  EXPECT_THROW(volume.Integrate(cv::Mat(20, 32, CV_32F, cv::Scalar(0.05)), {}, K, I), Error);
  EXPECT_THROW(volume.Integrate(cv::Mat(24, 32, CV_32F, cv::Scalar(0.05)),
                                cv::Mat(24, 32, CV_8UC1, cv::Scalar(0)), K, I),
               Error);
  EXPECT_THROW(volume.Integrate(cv::Mat(24, 32, CV_32F, cv::Scalar(0.05)), {}, K, I, 0.0f), Error);
  EXPECT_EQ(volume.num_blocks(), 0u);
}

// A frontal plane: every voxel projects to a pixel of depth d, so the ray-distance sdf
// (d - z) |ray| has its zero at z = d. Marching cubes interpolates linearly between two voxels
// 1 mm apart in z whose |ray| differs by the factor's z-derivative: (1 - 1/|ray|^2) * 1 mm / z
// < 1.4% at 40 mm and this field of view, which moves the crossing by at most a quarter of
// that: 0.0035 voxel. The test allows 0.005 voxel. The colour of a constant image comes back
// unchanged and the normals face the camera.
TEST(TsdfVolume, FrontalPlaneVerticesOnThePlaneWithItsColour) {
  TsdfOptions o;
  TsdfVolume volume(o);
  const io::Intrinsics K = MakeIntrinsics(64, 48, 50);
  const double plane_z = 0.0403;  // between voxel centres
  const cv::Mat depth(K.height, K.width, CV_32F, cv::Scalar(plane_z));
  const cv::Mat bgr(K.height, K.width, CV_8UC3, cv::Scalar(30, 100, 200));
  for (int i = 0; i < 3; ++i) {
    geometry::Pose3 world_from_cam = geometry::Pose3::Identity();
    world_from_cam.translation() = Eigen::Vector3d(0.0007 * i, -0.0004 * i, 0);
    const IntegrateStats s = volume.Integrate(depth, bgr, K, world_from_cam);
    EXPECT_EQ(s.valid_pixels, K.width * K.height);
    EXPECT_GT(s.voxels_updated, 0);
    EXPECT_EQ(s.voxels_visited, s.blocks_updated * 512);
  }
  const io::Mesh mesh = volume.ExtractMesh();
  ASSERT_GT(mesh.vertices.size(), 1000u);
  ASSERT_EQ(mesh.colors.size(), mesh.vertices.size());
  double max_dz = 0;
  Eigen::Vector3f lo = mesh.vertices[0], hi = lo;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    max_dz = std::max(max_dz, std::abs(mesh.vertices[i].z() - plane_z));
    lo = lo.cwiseMin(mesh.vertices[i]);
    hi = hi.cwiseMax(mesh.vertices[i]);
    EXPECT_EQ(mesh.colors[i], (Eigen::Matrix<uint8_t, 3, 1>(200, 100, 30))) << "vertex " << i;
    EXPECT_NEAR(mesh.normals[i].z(), -1.0, 1e-3) << "normal of vertex " << i << " faces the camera";
  }
  EXPECT_LT(max_dz, 0.005 * o.voxel_size);
  // The surface spans the field of view at that depth (half-width = 31.5 / 50 * z).
  EXPECT_NEAR(hi.x() - lo.x(), 63.0 / 50 * plane_z, 3 * o.voxel_size);
  EXPECT_NEAR(hi.y() - lo.y(), 47.0 / 50 * plane_z, 3 * o.voxel_size);
  const auto topo = MeshTopology(mesh);
  EXPECT_EQ(topo.nonmanifold_edges, 0);
  EXPECT_EQ(topo.misoriented_edges, 0);
  EXPECT_GT(volume.memory_bytes(), volume.num_blocks() * 512 * 20);
  // The point cloud: every crossing edge (a superset of the mesh's vertices), on the plane too.
  const io::Mesh cloud = volume.ExtractPointCloud();
  EXPECT_TRUE(cloud.triangles.empty());
  EXPECT_GE(cloud.vertices.size(), mesh.vertices.size());
  ASSERT_EQ(cloud.normals.size(), cloud.vertices.size());
  ASSERT_EQ(cloud.colors.size(), cloud.vertices.size());
  for (size_t i = 0; i < cloud.vertices.size(); ++i) {
    EXPECT_LT(std::abs(cloud.vertices[i].z() - plane_z), 0.005 * o.voxel_size);
    EXPECT_EQ(cloud.colors[i], (Eigen::Matrix<uint8_t, 3, 1>(200, 100, 30)));
  }
}

// Cameras all around a sphere (Fibonacci directions).
std::vector<geometry::Pose3> SphereViews(int n, double distance) {
  std::vector<geometry::Pose3> poses;
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double y = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - y * y), phi = golden * i;
    const Eigen::Vector3d eye = distance * Eigen::Vector3d(r * std::cos(phi), y, r * std::sin(phi));
    poses.push_back(LookAt(eye, Eigen::Vector3d::Zero(), Eigen::Vector3d(0.3, 1, 0.2)));
  }
  return poses;
}

// Depth maps of a sphere (R = 15 voxels) from 30 viewpoints: the fused surface is closed and
// lies on the sphere. Error sources: the projective sdf of a grazing view, sqrt((R + delta)^2 -
// b^2) - sqrt(R^2 - b^2) for a ray passing at b from the centre, is concave in delta, so linear
// interpolation between voxels moves the crossing outwards (the dominant, systematic part:
// measured +0.11 voxel with constant weights, +0.07 with incidence weighting); the nearest-pixel
// depth lookup (a voxel's ray is up to half a pixel, 0.24 mm at 48 mm, off its pixel's ray) adds
// noise. Measured mean |r - R| = 0.073 voxel and max 0.26 voxel (incidence weighting on, the
// default; 0.116 and 0.41 with it off); the test allows 0.12 and 0.4.
TEST(TsdfVolume, SphereFromManyViewsIsClosedAndAccurate) {
  TsdfOptions o;
  o.integrate_color = false;
  TsdfVolume volume(o);
  const io::Intrinsics K = MakeIntrinsics(96, 96, 100);
  const double R = 0.015;
  for (const auto& pose : SphereViews(30, 0.06)) {
    volume.Integrate(RenderSphereDepth(K, pose, Eigen::Vector3d::Zero(), R), {}, K, pose);
  }
  const io::Mesh mesh = volume.ExtractMesh();
  ASSERT_GT(mesh.vertices.size(), 2000u);
  const auto topo = MeshTopology(mesh);
  EXPECT_EQ(topo.boundary_edges, 0);
  EXPECT_EQ(topo.nonmanifold_edges, 0);
  EXPECT_EQ(topo.misoriented_edges, 0);
  double sum = 0, max_err = 0;
  int inward = 0;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3d p = mesh.vertices[i].cast<double>();
    const double err = std::abs(p.norm() - R);
    sum += err;
    max_err = std::max(max_err, err);
    inward += mesh.normals[i].cast<double>().dot(p.normalized()) < 0.9;
  }
  const double mean_err = sum / double(mesh.vertices.size());
  double signed_sum = 0;
  for (const auto& v : mesh.vertices) signed_sum += v.cast<double>().norm() - R;
  std::cout << "[sphere] mean |err| " << mean_err / o.voxel_size << " max "
            << max_err / o.voxel_size << " signed mean "
            << signed_sum / mesh.vertices.size() / o.voxel_size << " voxels\n";
  RecordProperty("mean_err_voxels", std::to_string(mean_err / o.voxel_size));
  RecordProperty("max_err_voxels", std::to_string(max_err / o.voxel_size));
  EXPECT_LT(mean_err, 0.12 * o.voxel_size);
  EXPECT_LT(max_err, 0.4 * o.voxel_size);
  EXPECT_EQ(inward, 0) << "normals point outwards";
  EXPECT_EQ(int64_t(mesh.vertices.size()) - topo.edges + int64_t(mesh.triangles.size()), 2);
}

using VoxelMap = std::map<std::tuple<int, int, int>, std::pair<float, float>>;
VoxelMap Snapshot(const TsdfVolume& volume) {
  VoxelMap m;
  volume.ForEachVoxel([&m](const Eigen::Vector3i& v, float tsdf, float w, const Eigen::Vector3f&) {
    m[{v.x(), v.y(), v.z()}] = {tsdf, w};
  });
  return m;
}

void ExpectSameVolume(const VoxelMap& a, const VoxelMap& b) {
  ASSERT_EQ(a.size(), b.size());
  int differ = 0;
  for (const auto& [key, value] : a) {
    const auto it = b.find(key);
    if (it == b.end() || std::abs(it->second.first - value.first) > 1e-5f ||
        std::abs(it->second.second - value.second) > 1e-5f) {
      ++differ;
    }
  }
  EXPECT_EQ(differ, 0);
}

TEST(TsdfVolume, DeintegrateRestoresThePreviousVolume) {
  TsdfVolume volume;
  const io::Intrinsics K = MakeIntrinsics(96, 96, 100);
  const auto views = SphereViews(6, 0.06);
  cv::Mat bgr(K.height, K.width, CV_8UC3);
  cv::randu(bgr, 0, 255);
  std::vector<cv::Mat> depths;
  for (const auto& pose : views)
    depths.push_back(RenderSphereDepth(K, pose, Eigen::Vector3d::Zero(), 0.015));

  volume.Integrate(depths[0], bgr, K, views[0]);
  volume.Integrate(depths[1], bgr, K, views[1]);
  const VoxelMap after_two = Snapshot(volume);
  const size_t blocks_two = volume.num_blocks();
  for (int i = 2; i < 6; ++i) volume.Integrate(depths[i], bgr, K, views[i], 0.5f + i);
  EXPECT_GT(volume.num_blocks(), blocks_two);
  for (int i = 5; i >= 2; --i) volume.Deintegrate(depths[i], bgr, K, views[i], 0.5f + i);
  EXPECT_EQ(volume.num_blocks(), blocks_two);
  ExpectSameVolume(after_two, Snapshot(volume));

  volume.Deintegrate(depths[1], bgr, K, views[1]);
  const IntegrateStats s = volume.Deintegrate(depths[0], bgr, K, views[0]);
  EXPECT_GT(s.blocks_freed, 0);
  EXPECT_EQ(volume.num_blocks(), 0u);
  EXPECT_TRUE(volume.ExtractMesh().vertices.empty());
}

TEST(TsdfVolume, ReintegrateMovesAFrameToItsNewPose) {
  const io::Intrinsics K = MakeIntrinsics(96, 96, 100);
  const auto views = SphereViews(4, 0.06);
  std::vector<cv::Mat> depths;
  for (const auto& pose : views)
    depths.push_back(RenderSphereDepth(K, pose, Eigen::Vector3d::Zero(), 0.015));
  TsdfVolume reference, moved;
  for (int i = 0; i < 4; ++i) reference.Integrate(depths[i], {}, K, views[i]);
  // Frame 2 first fused with a wrong pose (3 mm off, 4 degrees), then corrected.
  Eigen::Matrix<double, 6, 1> xi;
  xi << 0.003, -0.001, 0.002, 0.05, -0.03, 0.02;
  const geometry::Pose3 wrong = views[2] * geometry::ExpSE3(xi);
  for (int i = 0; i < 4; ++i) moved.Integrate(depths[i], {}, K, i == 2 ? wrong : views[i]);
  EXPECT_NE(moved.num_blocks(), reference.num_blocks());
  moved.Reintegrate(depths[2], {}, K, wrong, views[2]);
  EXPECT_EQ(moved.num_blocks(), reference.num_blocks());
  ExpectSameVolume(Snapshot(reference), Snapshot(moved));
}

TEST(TsdfVolume, SameMeshForAnyThreadCount) {
  const io::Intrinsics K = MakeIntrinsics(96, 96, 100);
  const auto views = SphereViews(5, 0.06);
  cv::Mat bgr(K.height, K.width, CV_8UC3);
  cv::randu(bgr, 0, 255);
  const int threads = cv::getNumThreads();
  io::Mesh meshes[2];
  for (int run = 0; run < 2; ++run) {
    cv::setNumThreads(run == 0 ? 1 : 2);
    TsdfVolume volume;
    for (const auto& pose : views) {
      volume.Integrate(RenderSphereDepth(K, pose, Eigen::Vector3d::Zero(), 0.015), bgr, K, pose);
    }
    meshes[run] = volume.ExtractMesh();
  }
  cv::setNumThreads(threads);
  ASSERT_GT(meshes[0].vertices.size(), 100u);
  EXPECT_EQ(meshes[0].vertices, meshes[1].vertices);
  EXPECT_EQ(meshes[0].colors, meshes[1].colors);
  EXPECT_EQ(meshes[0].triangles, meshes[1].triangles);
}

// ExtractMesh / ExtractPointCloud built a different way, from the public voxel API only: a map
// of every observed voxel (ForEachVoxel, which walks the blocks in storage order and each block's
// voxels in z, y, x order, the order the extraction documents), its crossing edges in that order
// (+x, +y, +z per voxel), marching cubes cell by cell in the same order, then the unreferenced
// vertices dropped. The float expressions are the extraction's, so the result must agree bit for
// bit: any change to the mesh (values, order, triangles) fails SameMeshAsAPlainReference.
struct RefVoxel {
  float tsdf, weight;
  Eigen::Vector3f bgr;
};
using VoxelKey = std::tuple<int, int, int>;

io::Mesh ReferenceMesh(const TsdfVolume& volume, bool triangles) {
  const int B = volume.options().block_size;
  const float voxel = float(volume.options().voxel_size);
  const bool color = volume.options().integrate_color;
  std::map<VoxelKey, RefVoxel> grid;
  std::vector<Eigen::Vector3i> order;  // observed voxels, in ForEachVoxel's order
  volume.ForEachVoxel([&](const Eigen::Vector3i& v, float tsdf, float w, const Eigen::Vector3f& c) {
    grid[{v.x(), v.y(), v.z()}] = {tsdf, w, c};
    order.push_back(v);
  });
  auto find = [&](const Eigen::Vector3i& v) -> const RefVoxel* {
    const auto it = grid.find({v.x(), v.y(), v.z()});
    return it == grid.end() || it->second.weight <= 0 ? nullptr : &it->second;
  };
  auto gradient = [&](const Eigen::Vector3i& v, float center) {
    Eigen::Vector3f g;
    for (int a = 0; a < 3; ++a) {
      const RefVoxel* lo = find(v - Eigen::Vector3i::Unit(a));
      const RefVoxel* hi = find(v + Eigen::Vector3i::Unit(a));
      if (lo && hi) {
        g[a] = 0.5f * (hi->tsdf - lo->tsdf);
      } else if (hi) {
        g[a] = hi->tsdf - center;
      } else if (lo) {
        g[a] = center - lo->tsdf;
      } else {
        g[a] = 0;
      }
    }
    return g;
  };
  io::Mesh all;
  std::map<std::tuple<int, int, int, int>, int> edge_vertex;  // (voxel, axis) -> vertex
  for (const Eigen::Vector3i& v : order) {
    const RefVoxel& p0 = grid.at({v.x(), v.y(), v.z()});
    if (p0.weight <= 0) continue;
    const float f0 = p0.tsdf;
    for (int a = 0; a < 3; ++a) {
      const Eigen::Vector3i vn = v + Eigen::Vector3i::Unit(a);
      const RefVoxel* p1 = find(vn);
      if (!p1 || (f0 < 0) == (p1->tsdf < 0)) continue;
      const float f1 = p1->tsdf;
      const float s = f0 / (f0 - f1);
      Eigen::Vector3f pos = v.cast<float>();
      pos[a] += s;
      const Eigen::Vector3f g0 = gradient(v, f0), g1 = gradient(vn, f1);
      Eigen::Vector3f n = (1 - s) * g0 + s * g1;
      const float len = n.norm();
      n = len > 0 ? Eigen::Vector3f(n / len) : Eigen::Vector3f::Zero();
      edge_vertex[{v.x(), v.y(), v.z(), a}] = int(all.vertices.size());
      all.vertices.push_back(pos * voxel);
      all.normals.push_back(n);
      if (color) {
        Eigen::Matrix<uint8_t, 3, 1> rgb;
        for (int k = 0; k < 3; ++k) {
          const float c = (1 - s) * p0.bgr[2 - k] + s * p1->bgr[2 - k];
          rgb[k] = uint8_t(std::clamp(std::lround(c), 0L, 255L));
        }
        all.colors.push_back(rgb);
      }
    }
  }
  if (!triangles) return all;
  // Cells by block (in the order the blocks first appear), then z, y, x inside the block.
  std::vector<Eigen::Vector3i> blocks;
  std::map<VoxelKey, int> seen;
  auto block_of = [B](int i) { return int(std::floor(double(i) / B)); };
  for (const Eigen::Vector3i& v : order) {
    const VoxelKey b{block_of(v.x()), block_of(v.y()), block_of(v.z())};
    if (seen.emplace(b, int(blocks.size())).second) {
      blocks.emplace_back(std::get<0>(b), std::get<1>(b), std::get<2>(b));
    }
  }
  const MarchingCubesTables& mc = GetMarchingCubesTables();
  for (const Eigen::Vector3i& b : blocks) {
    for (int z = 0; z < B; ++z) {
      for (int y = 0; y < B; ++y) {
        for (int x = 0; x < B; ++x) {
          const Eigen::Vector3i cell = b * B + Eigen::Vector3i(x, y, z);
          int cube = 0;
          bool ok = true;
          for (int c = 0; c < 8 && ok; ++c) {
            const RefVoxel* p = find(cell + Eigen::Vector3i(c & 1, (c >> 1) & 1, (c >> 2) & 1));
            ok = p != nullptr;
            if (ok && p->tsdf < 0) cube |= 1 << c;
          }
          if (!ok || cube == 0 || cube == 255) continue;
          const auto& row = mc.triangles[cube];
          for (int k = 0; row[k] >= 0; k += 3) {
            Eigen::Vector3i tri;
            for (int j = 0; j < 3; ++j) {
              const int e = row[k + j], c0 = EdgeCorner(e, 0);
              const Eigen::Vector3i corner =
                  cell + Eigen::Vector3i(c0 & 1, (c0 >> 1) & 1, (c0 >> 2) & 1);
              tri[j] = edge_vertex.at({corner.x(), corner.y(), corner.z(), e / 4});
            }
            all.triangles.push_back(tri);
          }
        }
      }
    }
  }
  std::vector<int> remap(all.vertices.size(), -1);
  for (const auto& tri : all.triangles) {
    for (int j = 0; j < 3; ++j) remap[size_t(tri[j])] = 0;
  }
  io::Mesh mesh;
  for (size_t i = 0; i < remap.size(); ++i) {
    if (remap[i] < 0) continue;
    remap[i] = int(mesh.vertices.size());
    mesh.vertices.push_back(all.vertices[i]);
    mesh.normals.push_back(all.normals[i]);
    if (color) mesh.colors.push_back(all.colors[i]);
  }
  for (const auto& tri : all.triangles) {
    mesh.triangles.emplace_back(remap[size_t(tri[0])], remap[size_t(tri[1])],
                                remap[size_t(tri[2])]);
  }
  return mesh;
}

// Bit-exact comparison (vertex by vertex, memcmp of the floats' bits).
void ExpectBitIdentical(const io::Mesh& a, const io::Mesh& b, const std::string& what) {
  ASSERT_EQ(a.vertices.size(), b.vertices.size()) << what;
  ASSERT_EQ(a.normals.size(), b.normals.size()) << what;
  ASSERT_EQ(a.colors.size(), b.colors.size()) << what;
  ASSERT_EQ(a.triangles.size(), b.triangles.size()) << what;
  auto same_bits = [](const Eigen::Vector3f& p, const Eigen::Vector3f& q) {
    return std::memcmp(p.data(), q.data(), sizeof(float) * 3) == 0;
  };
  int64_t bad_v = 0, bad_n = 0, bad_c = 0, bad_t = 0;
  for (size_t i = 0; i < a.vertices.size(); ++i) bad_v += !same_bits(a.vertices[i], b.vertices[i]);
  for (size_t i = 0; i < a.normals.size(); ++i) bad_n += !same_bits(a.normals[i], b.normals[i]);
  for (size_t i = 0; i < a.colors.size(); ++i) bad_c += a.colors[i] != b.colors[i];
  for (size_t i = 0; i < a.triangles.size(); ++i) bad_t += a.triangles[i] != b.triangles[i];
  EXPECT_EQ(bad_v, 0) << what << ": vertices differ";
  EXPECT_EQ(bad_n, 0) << what << ": normals differ";
  EXPECT_EQ(bad_c, 0) << what << ": colours differ";
  EXPECT_EQ(bad_t, 0) << what << ": triangles differ";
}

// A partly observed sphere (five views: boundaries, so some crossing edges belong to no complete
// cell and are dropped) with random colours, across negative and positive block coordinates, for
// 8^3 blocks with colour, 4^3 blocks without, and 2^3 blocks (cells spanning three blocks).
TEST(TsdfVolume, SameMeshAsAPlainReference) {
  const io::Intrinsics K = MakeIntrinsics(64, 64, 66);
  const auto views = SphereViews(5, 0.05);
  cv::RNG rng(7);
  cv::Mat bgr(K.height, K.width, CV_8UC3);
  rng.fill(bgr, cv::RNG::UNIFORM, 0, 256);
  struct Case {
    int block_size;
    bool color;
  };
  for (const Case& c : {Case{8, true}, Case{4, false}, Case{2, true}}) {
    TsdfOptions o;
    o.block_size = c.block_size;
    o.integrate_color = c.color;
    TsdfVolume volume(o);
    for (const auto& pose : views) {
      volume.Integrate(RenderSphereDepth(K, pose, Eigen::Vector3d(0.0013, -0.0007, 0.0004), 0.012),
                       bgr, K, pose);
    }
    const std::string what = "block_size " + std::to_string(c.block_size);
    const io::Mesh mesh = volume.ExtractMesh(), cloud = volume.ExtractPointCloud();
    ASSERT_GT(mesh.triangles.size(), 1000u) << what;
    ASSERT_GT(cloud.vertices.size(), mesh.vertices.size()) << what << ": nothing dropped";
    EXPECT_EQ(mesh.colors.empty(), !c.color);
    ExpectBitIdentical(mesh, ReferenceMesh(volume, true), what + " mesh");
    ExpectBitIdentical(cloud, ReferenceMesh(volume, false), what + " point cloud");
    EXPECT_TRUE(cloud.triangles.empty());
  }
}

TEST(TsdfVolume, IgnoresDepthOutsideRangeAndBehindTheSurface) {
  TsdfOptions o;
  o.max_depth = 0.1;
  TsdfVolume volume(o);
  const io::Intrinsics K = MakeIntrinsics(32, 24, 30);
  cv::Mat depth(K.height, K.width, CV_32F, cv::Scalar(0.2));  // beyond max_depth
  depth.at<float>(0, 0) = std::numeric_limits<float>::quiet_NaN();
  const IntegrateStats s = volume.Integrate(depth, {}, K, geometry::Pose3::Identity());
  EXPECT_EQ(s.valid_pixels, 0);
  EXPECT_EQ(volume.num_blocks(), 0u);
  depth.setTo(0.05);
  volume.Integrate(depth, {}, K, geometry::Pose3::Identity());
  float tsdf, w;
  EXPECT_TRUE(volume.Query(Eigen::Vector3d(0, 0, 0.049), &tsdf, &w));
  EXPECT_NEAR(tsdf, 0.25, 1e-3);  // 1 mm in front, truncation 4 mm
  EXPECT_TRUE(volume.Query(Eigen::Vector3d(0, 0, 0.053), &tsdf, &w));
  EXPECT_NEAR(tsdf, -0.75, 1e-3);
  EXPECT_FALSE(volume.Query(Eigen::Vector3d(0, 0, 0.055), &tsdf, &w)) << "beyond -truncation";
  EXPECT_FALSE(volume.Query(Eigen::Vector3d(0, 0, 0.02), &tsdf, &w)) << "far in front: no block";
}

}  // namespace
}  // namespace bodyslam::slam
