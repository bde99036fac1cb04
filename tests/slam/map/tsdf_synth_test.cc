// TSDF fusion with ground-truth poses and depth against the true surface of `bodyslam synth`.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/map/mesh_distance.h"
#include "bodyslam/slam/map/tsdf_volume.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  const size_t k = std::min(v.size() - 1, size_t(q * double(v.size())));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

// Accuracy = distances from our vertices to the true surface; completeness = distances from the
// true surface's vertices that some frame saw (inside the image, within the TSDF's depth range,
// not occluded: |z - depth| < 1 mm) to our mesh. Both in mm at 1 mm voxels.
// With exact depth (quantised to 0.01 mm) and exact poses, the remaining errors are the
// nearest-pixel depth lookup (pixels of 0.3-1 mm at 30-100 mm with fx = 90) on a wall seen at
// grazing angles, the projective sdf near folds, and marching cubes' linear interpolation
// (<= h^2 / 8R = 0.0125 mm at R = 10 mm); the true mesh itself is a 1 mm tessellation (chord
// error ~0.01 mm). Measured (seed 5): accuracy median 0.040 mm, p90 0.24 mm; completeness median
// 0.038 mm, p90 0.28 mm. The test asks for medians below 0.1 mm and 90th percentiles below 0.5 mm:
// 20x inside DESIGN.md's 2 mm (median) target, so that a regression of a tenth of a voxel (a
// half-voxel offset, a pose convention error, a wrong truncation) fails it.
TEST(TsdfSynth, GroundTruthPosesAndDepthReproduceTheTrueSurface) {
  sim::SynthOptions so;
  so.frames = 20;
  so.width = 160;
  so.height = 128;
  so.fx = so.fy = 90;
  so.seed = 5;
  const auto dir = bodyslam::testing::TempDir("tsdf_synth");
  sim::RenderSynthetic(so, dir);
  const io::Sequence seq = io::Sequence::Open(dir);
  ASSERT_EQ(seq.size(), 20u);
  ASSERT_TRUE(seq.has_depth() && seq.has_groundtruth());

  TsdfOptions to;  // the defaults: 1 mm voxels, 4 mm truncation, depth 5..300 mm
  TsdfVolume volume(to);
  std::vector<cv::Mat> depths;
  std::vector<geometry::Pose3> poses;
  for (size_t i = 0; i < seq.size(); ++i) {
    depths.push_back(seq.Depth(i));
    poses.push_back(seq.groundtruth()[i].world_from_cam);
    volume.Integrate(depths.back(), seq.Rgb(i), seq.intrinsics(), poses.back());
  }
  const io::Mesh ours = volume.ExtractMesh();
  const io::Mesh truth = io::ReadPly(dir / "mesh.ply");
  ASSERT_GT(ours.triangles.size(), 1000u);

  const double cap = 0.01;  // distances are capped at 10 mm
  const MeshDistance to_truth(truth, cap);
  const std::vector<double> accuracy = to_truth.Distances(ours.vertices);

  const io::Intrinsics& K = seq.intrinsics();
  std::vector<Eigen::Vector3f> seen;
  for (const auto& v : truth.vertices) {
    bool observed = false;
    for (size_t i = 0; i < poses.size() && !observed; ++i) {
      const Eigen::Vector3d p = geometry::InversePose(poses[i]) * v.cast<double>();
      if (p.z() < to.min_depth || p.z() > to.max_depth) continue;
      const int u = int(std::lround(K.fx * p.x() / p.z() + K.cx));
      const int w = int(std::lround(K.fy * p.y() / p.z() + K.cy));
      if (u < 0 || w < 0 || u >= K.width || w >= K.height) continue;
      observed = std::abs(depths[i].at<float>(w, u) - p.z()) < 0.001;
    }
    if (observed) seen.push_back(v);
  }
  ASSERT_GT(seen.size(), 1000u);
  const MeshDistance to_ours(ours, cap);
  const std::vector<double> completeness = to_ours.Distances(seen);

  const double acc_med = Quantile(accuracy, 0.5) * 1e3, acc_90 = Quantile(accuracy, 0.9) * 1e3;
  const double com_med = Quantile(completeness, 0.5) * 1e3,
               com_90 = Quantile(completeness, 0.9) * 1e3;
  std::cout << "[tsdf synth] " << ours.vertices.size() << " vertices, " << seen.size()
            << " observed true vertices; accuracy median " << acc_med << " mm, p90 " << acc_90
            << " mm; completeness median " << com_med << " mm, p90 " << com_90 << " mm\n";
  RecordProperty("accuracy_median_mm", std::to_string(acc_med));
  RecordProperty("completeness_median_mm", std::to_string(com_med));
  EXPECT_LT(acc_med, 0.1);
  EXPECT_LT(acc_90, 0.5);
  EXPECT_LT(com_med, 0.1);
  EXPECT_LT(com_90, 0.5);
}

}  // namespace
}  // namespace bodyslam::slam
