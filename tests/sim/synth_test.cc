// `bodyslam synth` end to end: the written sequence is geometrically exact and consistent.
#include "bodyslam/sim/synth.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <unordered_map>
#include <vector>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/ply.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/video.h"
#include "bodyslam/sim/render.h"
#include "bodyslam/sim/tube.h"
#include "support/test_support.h"

namespace bodyslam::sim {
namespace {
namespace fs = std::filesystem;

// Small frames (same field of view as the 320x256 / fx 180 default) keep the suite fast.
SynthOptions SmallOptions(int frames, int64_t seed) {
  SynthOptions o;
  o.frames = frames;
  o.seed = seed;
  o.width = 160;
  o.height = 128;
  o.fx = o.fy = 90;
  return o;
}

double Median(std::vector<double> v) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

Eigen::Vector3d BackProject(const io::Intrinsics& in, double u, double v, double z) {
  return {(u - in.cx) / in.fx * z, (v - in.cy) / in.fy * z, z};
}

// Bilinear depth at (u, v) when all four neighbours are valid.
bool SampleDepth(const cv::Mat& depth, double u, double v, double* out) {
  const int u0 = static_cast<int>(std::floor(u)), v0 = static_cast<int>(std::floor(v));
  if (u0 < 0 || v0 < 0 || u0 + 1 >= depth.cols || v0 + 1 >= depth.rows) return false;
  const double a = u - u0, b = v - v0;
  const float d00 = depth.at<float>(v0, u0), d01 = depth.at<float>(v0, u0 + 1),
              d10 = depth.at<float>(v0 + 1, u0), d11 = depth.at<float>(v0 + 1, u0 + 1);
  if (d00 <= 0 || d01 <= 0 || d10 <= 0 || d11 <= 0) return false;
  *out = (1 - b) * ((1 - a) * d00 + a * d01) + b * ((1 - a) * d10 + a * d11);
  return true;
}

struct Reprojection {
  double median_rel = 0;  // median |z_transformed - depth_b| / z over the compared pixels
  double agree = 0;       // fraction of compared pixels within 1%
  size_t compared = 0;
};

// Back-projects depth_a with world_from_a, maps the points into camera b, and compares their
// z with depth_b at the projected pixel (points leaving the view are skipped; occluded ones count
// as disagreeing, so `agree` < 1 measures occlusion plus error).
Reprojection Reproject(const io::Intrinsics& in, const cv::Mat& depth_a, const cv::Mat& depth_b,
                       const geometry::Pose3& world_from_a, const geometry::Pose3& world_from_b) {
  const geometry::Pose3 b_from_a = geometry::InversePose(world_from_b) * world_from_a;
  std::vector<double> rel;
  size_t agree = 0;
  for (int v = 0; v < depth_a.rows; ++v) {
    for (int u = 0; u < depth_a.cols; ++u) {
      const double z = depth_a.at<float>(v, u);
      if (z <= 0) continue;
      const Eigen::Vector3d p = b_from_a * BackProject(in, u, v, z);
      if (p.z() <= 0) continue;
      const double ub = in.fx * p.x() / p.z() + in.cx, vb = in.fy * p.y() / p.z() + in.cy;
      double zb;
      if (!SampleDepth(depth_b, ub, vb, &zb)) continue;
      const double e = std::abs(p.z() - zb) / p.z();
      rel.push_back(e);
      if (e < 0.01) ++agree;
    }
  }
  Reprojection r;
  r.compared = rel.size();
  r.agree = rel.empty() ? 0 : static_cast<double>(agree) / rel.size();
  r.median_rel = Median(rel);
  return r;
}

// Distance from p to triangle (a, b, c) (Ericson, Real-Time Collision Detection, 5.1.5).
double PointTriangleDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                             const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return (p - a).norm();
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return (p - b).norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).norm();
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return (p - c).norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).norm();
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).norm();
  }
  const double denom = 1.0 / (va + vb + vc);
  return (p - (a + ab * (vb * denom) + ac * (vc * denom))).norm();
}

// Nearest-triangle distances through a uniform grid of triangle bounding boxes.
class MeshDistance {
 public:
  MeshDistance(const io::Mesh& mesh, double cell) : mesh_(mesh), cell_(cell) {
    for (size_t t = 0; t < mesh.triangles.size(); ++t) {
      Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
      for (int k = 0; k < 3; ++k) {
        const Eigen::Vector3d v = mesh.vertices[mesh.triangles[t][k]].cast<double>();
        lo = lo.cwiseMin(v);
        hi = hi.cwiseMax(v);
      }
      const Eigen::Vector3i a = Cell(lo), b = Cell(hi);
      for (int x = a.x(); x <= b.x(); ++x)
        for (int y = a.y(); y <= b.y(); ++y)
          for (int z = a.z(); z <= b.z(); ++z) grid_[Key(x, y, z)].push_back(t);
    }
  }
  // Distance to the nearest triangle within one cell (infinity when none is that close).
  double operator()(const Eigen::Vector3d& p) const {
    const Eigen::Vector3i c = Cell(p);
    double best = std::numeric_limits<double>::infinity();
    for (int x = c.x() - 1; x <= c.x() + 1; ++x)
      for (int y = c.y() - 1; y <= c.y() + 1; ++y)
        for (int z = c.z() - 1; z <= c.z() + 1; ++z) {
          const auto it = grid_.find(Key(x, y, z));
          if (it == grid_.end()) continue;
          for (size_t t : it->second) {
            const auto& tri = mesh_.triangles[t];
            best = std::min(best, PointTriangleDistance(p, mesh_.vertices[tri[0]].cast<double>(),
                                                        mesh_.vertices[tri[1]].cast<double>(),
                                                        mesh_.vertices[tri[2]].cast<double>()));
          }
        }
    return best;
  }

 private:
  Eigen::Vector3i Cell(const Eigen::Vector3d& p) const {
    return (p / cell_).array().floor().cast<int>();
  }
  static int64_t Key(int x, int y, int z) {
    return (static_cast<int64_t>(x) & 0x1FFFFF) | ((static_cast<int64_t>(y) & 0x1FFFFF) << 21) |
           ((static_cast<int64_t>(z) & 0x1FFFFF) << 42);
  }
  const io::Mesh& mesh_;
  double cell_;
  std::unordered_map<int64_t, std::vector<size_t>> grid_;
};

// One small sequence (with video) rendered once for the tests that only read it.
class SynthSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    options_ = new SynthOptions(SmallOptions(5, 3));
    options_->video = true;
    dir_ = new fs::path(testing::TempDir("synth_sequence"));
    summary_ = new SynthSummary(RenderSynthetic(*options_, *dir_));
  }
  static void TearDownTestSuite() {
    delete options_;
    delete dir_;
    delete summary_;
  }
  static SynthOptions* options_;
  static fs::path* dir_;
  static SynthSummary* summary_;
};
SynthOptions* SynthSequence::options_ = nullptr;
fs::path* SynthSequence::dir_ = nullptr;
SynthSummary* SynthSequence::summary_ = nullptr;

TEST_F(SynthSequence, WritesTheSequenceFormat) {
  for (const char* f : {"rgb/000000.png", "rgb/000004.png", "depth/000004.png", "groundtruth.txt",
                        "intrinsics.yaml", "mesh.ply", "rgb.mp4"}) {
    EXPECT_TRUE(fs::exists(*dir_ / f)) << f;
  }
  EXPECT_FALSE(fs::exists(*dir_ / "rgb/000005.png"));
  const io::Sequence seq = io::Sequence::Open(*dir_);
  ASSERT_EQ(seq.size(), 5u);
  EXPECT_TRUE(seq.has_depth());
  ASSERT_TRUE(seq.has_groundtruth());
  const io::Intrinsics& in = seq.intrinsics();
  EXPECT_EQ(in.width, 160);
  EXPECT_EQ(in.height, 128);
  EXPECT_DOUBLE_EQ(in.cx, 79.5);
  EXPECT_DOUBLE_EQ(in.cy, 63.5);
  EXPECT_DOUBLE_EQ(in.depth_unit_m, options_->depth_unit_m);
  EXPECT_DOUBLE_EQ(seq.Timestamp(3), 3 / options_->fps);
  EXPECT_EQ(summary_->frames, 5);
}

TEST_F(SynthSequence, FirstPoseIsIdentityAndMotionIsInRange) {
  const io::Sequence seq = io::Sequence::Open(*dir_);
  const io::Trajectory& gt = seq.groundtruth();
  EXPECT_TRUE(gt[0].world_from_cam.matrix() == Eigen::Matrix4d::Identity())
      << gt[0].world_from_cam.matrix();
  double path = 0;
  for (size_t k = 1; k < gt.size(); ++k) {
    const double dt = geometry::TranslationDistance(gt[k - 1].world_from_cam, gt[k].world_from_cam);
    const double dr = geometry::RotationDistance(gt[k - 1].world_from_cam, gt[k].world_from_cam);
    EXPECT_GT(dt, 0.8 * options_->speed) << "frame " << k;
    EXPECT_LT(dt, 1.3 * options_->speed) << "frame " << k;
    EXPECT_LT(dr * 180 / M_PI, 5.0) << "frame " << k;
    path += dt;
  }
  EXPECT_NEAR(summary_->path_length_m, path, 1e-9);
}

TEST_F(SynthSequence, DepthReprojectsOntoTheNextFrame) {
  const io::Sequence seq = io::Sequence::Open(*dir_);
  const io::Intrinsics& in = seq.intrinsics();
  for (size_t k = 0; k + 1 < seq.size(); ++k) {
    const Reprojection r =
        Reproject(in, seq.Depth(k), seq.Depth(k + 1), seq.groundtruth()[k].world_from_cam,
                  seq.groundtruth()[k + 1].world_from_cam);
    SCOPED_TRACE(Str("frames ", k, " -> ", k + 1));
    std::printf(
        "frames %zu -> %zu: %zu pixels compared, median relative depth error %.2e, "
        "%.1f%% within 1%%\n",
        k, k + 1, r.compared, r.median_rel, 100 * r.agree);
    EXPECT_GT(r.compared, 0.5 * in.width * in.height);
    // The acceptance is a median under 1%; the renderer is far better than that (the
    // depth PNG quantisation is 1e-5 m, bilinear interpolation of depth_{k+1} the rest).
    EXPECT_LT(r.median_rel, 0.01);
    EXPECT_LT(r.median_rel, 1e-3);
    EXPECT_GT(r.agree, 0.9);  // the rest: occlusion behind folds and depth edges
  }
  // The check can fail: with a wrong pose (frame k+2's for frame k+1) it does.
  const Reprojection wrong =
      Reproject(in, seq.Depth(0), seq.Depth(1), seq.groundtruth()[0].world_from_cam,
                seq.groundtruth()[3].world_from_cam);
  EXPECT_GT(wrong.median_rel, 0.01);
}

TEST_F(SynthSequence, DepthLiesOnTheGroundTruthMesh) {
  const io::Sequence seq = io::Sequence::Open(*dir_);
  const io::Intrinsics& in = seq.intrinsics();
  const io::Mesh mesh = io::ReadPly(*dir_ / "mesh.ply");
  ASSERT_FALSE(mesh.triangles.empty());
  ASSERT_EQ(mesh.normals.size(), mesh.vertices.size());
  ASSERT_EQ(mesh.colors.size(), mesh.vertices.size());
  const double res = options_->mesh_resolution;
  const MeshDistance distance(mesh, 2 * res);
  for (size_t k : {size_t{0}, size_t{4}}) {
    const cv::Mat depth = seq.Depth(k);
    const geometry::Pose3& world_from_cam = seq.groundtruth()[k].world_from_cam;
    std::vector<double> d, d_shifted;
    for (int v = 1; v < depth.rows; v += 3) {
      for (int u = 2; u < depth.cols; u += 3) {
        const double z = depth.at<float>(v, u);
        if (z <= 0) continue;
        d.push_back(distance(world_from_cam * BackProject(in, u, v, z)));
        // Control: the same pixels 1 mm deeper must be measurably off the mesh.
        d_shifted.push_back(distance(world_from_cam * BackProject(in, u, v, z + 0.001)));
      }
    }
    SCOPED_TRACE(Str("frame ", k));
    ASSERT_GT(d.size(), 1000u);
    std::printf("frame %zu: %zu points, median distance to mesh %.2e m (1 mm deeper: %.2e m)\n", k,
                d.size(), Median(d), Median(d_shifted));
    // Mesh vertices lie exactly on the surface; between them a flat triangle departs from the
    // curved wall by the chord sag h^2 kappa / 8 for spacing h: with h = 1 mm and the sharpest
    // curvature of a fold crest (~1 / 2 mm) that is ~0.06 mm, elsewhere (kappa ~ 1 / 15 mm)
    // ~0.01 mm. So the median distance must be well under a tenth of the spacing.
    EXPECT_LT(Median(d), 0.1 * res);
    EXPECT_GT(Median(d_shifted), 0.3 * res);
  }
}

TEST_F(SynthSequence, MeshTrianglesFaceTheirNormals) {
  const io::Mesh mesh = io::ReadPly(*dir_ / "mesh.ply");
  int agree = 0, n = 0;
  for (size_t t = 0; t < mesh.triangles.size(); t += 97) {
    const auto& tri = mesh.triangles[t];
    const Eigen::Vector3f face = (mesh.vertices[tri[1]] - mesh.vertices[tri[0]])
                                     .cross(mesh.vertices[tri[2]] - mesh.vertices[tri[0]]);
    agree += face.dot(mesh.normals[tri[0]]) > 0;
    ++n;
  }
  EXPECT_EQ(agree, n);
}

TEST_F(SynthSequence, VideoHasOneFramePerFrame) {
  io::VideoReader video(*dir_ / "rgb.mp4");
  EXPECT_EQ(video.frame_count(), options_->frames);
  EXPECT_EQ(video.width(), options_->width);
  EXPECT_EQ(video.height(), options_->height);
  const cv::Mat decoded = video.Read(2);
  const cv::Mat png = io::ReadColorImage(*dir_ / "rgb/000002.png");
  EXPECT_LT(cv::norm(decoded, png, cv::NORM_L1) / decoded.total() / 3, 8.0);  // lossy codec
}

TEST(RenderSynthetic, DeformingWallMatchesTheMeshOnlyAtTimeZero) {
  SynthOptions o = SmallOptions(16, 8);
  o.width = 96;
  o.height = 80;
  o.fx = o.fy = 54;
  o.deformation_amplitude = 0.1;
  o.deformation_period = 2.0;  // frame 15 is a quarter period (0.5 s) later: the largest change
  const fs::path dir = testing::TempDir("deforming");
  RenderSynthetic(o, dir);
  const io::Sequence seq = io::Sequence::Open(dir);
  const io::Mesh mesh = io::ReadPly(dir / "mesh.ply");
  const MeshDistance distance(mesh, 0.004);
  auto median_distance = [&](size_t k) {
    const cv::Mat depth = seq.Depth(k);
    std::vector<double> d;
    for (int v = 0; v < depth.rows; v += 2) {
      for (int u = 0; u < depth.cols; u += 2) {
        const double z = depth.at<float>(v, u);
        if (z > 0) {
          d.push_back(distance(seq.groundtruth()[k].world_from_cam *
                               BackProject(seq.intrinsics(), u, v, z)));
        }
      }
    }
    return Median(d);
  };
  EXPECT_LT(median_distance(0), 0.1 * o.mesh_resolution);
  // The wall has moved by up to 10% of the radius (~1.5 mm); the visible part by less.
  EXPECT_GT(median_distance(15), 0.2 * o.mesh_resolution);
}

TEST(RenderSynthetic, RerenderingIntoAFolderReplacesTheEarlierSequence) {
  SynthOptions o = SmallOptions(3, 1);
  o.width = 48;
  o.height = 40;
  o.fx = o.fy = 27;
  o.video = true;
  const fs::path dir = testing::TempDir("rerender");
  RenderSynthetic(o, dir);
  o.frames = 2;
  o.video = false;
  RenderSynthetic(o, dir);
  const io::Sequence seq = io::Sequence::Open(dir);
  EXPECT_EQ(seq.size(), 2u);
  EXPECT_FALSE(fs::exists(dir / "rgb/000002.png"));
  EXPECT_FALSE(fs::exists(dir / "depth/000002.png"));
  EXPECT_FALSE(fs::exists(dir / "rgb.mp4"));
}

TEST(RenderSynthetic, DefaultDepthsSpanTheColonRange) {
  for (int64_t seed : {0, 1}) {
    const SynthOptions o = SmallOptions(2, seed);
    const SynthSummary s = RenderSynthetic(o, testing::TempDir(Str("seed", seed)));
    SCOPED_TRACE(Str("seed ", seed));
    EXPECT_GT(s.min_depth_m, 0.005);
    EXPECT_LT(s.min_depth_m, 0.02);
    EXPECT_GT(s.max_depth_m, 0.08);
    EXPECT_LT(s.max_depth_m, 0.3);
    EXPECT_LT(s.invalid_fraction, 0.02);  // lumen deeper than max_depth
  }
}

TEST(RenderSynthetic, SameSeedGivesIdenticalFramesAndAnotherSeedDoesNot) {
  SynthOptions o = SmallOptions(2, 11);
  o.width = 96;
  o.height = 80;
  o.fx = o.fy = 54;
  const fs::path a = testing::TempDir("a"), b = testing::TempDir("b"), c = testing::TempDir("c");
  RenderSynthetic(o, a);
  RenderSynthetic(o, b);
  o.seed = 12;
  RenderSynthetic(o, c);
  for (const char* f : {"rgb/000001.png", "depth/000001.png", "groundtruth.txt", "mesh.ply"}) {
    EXPECT_EQ(ReadFileToString(a / f), ReadFileToString(b / f)) << f;
    EXPECT_NE(ReadFileToString(a / f), ReadFileToString(c / f)) << f;
  }
}

TEST(RenderSynthetic, FramesLookLikeAnEndoscopicView) {
  // Bright near walls, a dark lumen, red-dominated colour, and specular highlights (near-white
  // pixels) in some of the frames.
  const SynthOptions o = SmallOptions(31, 2);
  const TubeScene scene(o, 1.0);
  const std::vector<CameraState> cams = MakeTrajectory(scene, o);
  double near_sum = 0, far_sum = 0;
  int near_n = 0, far_n = 0, white = 0;
  for (int k : {0, 10, 20, 30}) {
    const RenderedFrame f = RenderFrame(scene, o, cams[k], 1);
    const cv::Scalar mean = cv::mean(f.bgr);
    EXPECT_GT(mean[2], 1.5 * mean[1]) << "frame " << k;  // red over green (BGR)
    EXPECT_GT(mean[2], 1.5 * mean[0]) << "frame " << k;  // red over blue
    for (int v = 0; v < f.bgr.rows; ++v) {
      for (int u = 0; u < f.bgr.cols; ++u) {
        const cv::Vec3b p = f.bgr.at<cv::Vec3b>(v, u);
        const double lum = (p[0] + p[1] + p[2]) / 3.0;
        const float z = f.depth.at<float>(v, u);
        if (z > 0 && z < 0.02) near_sum += lum, ++near_n;
        if (z > 0.08) far_sum += lum, ++far_n;
        white += p[0] > 200 && p[1] > 200 && p[2] > 240;
      }
    }
  }
  ASSERT_GT(near_n, 0);
  ASSERT_GT(far_n, 0);
  EXPECT_GT(near_sum / near_n, 3 * (far_sum / far_n));
  EXPECT_GT(white, 0);
}

TEST(SynthOptions, CheckRejectsBadValuesNamingTheKey) {
  struct Case {
    const char* key;
    void (*set)(SynthOptions&);
  };
  const Case cases[] = {
      {"frames", [](SynthOptions& o) { o.frames = 0; }},
      {"width", [](SynthOptions& o) { o.width = 0; }},
      {"height", [](SynthOptions& o) { o.height = -2; }},
      {"fx", [](SynthOptions& o) { o.fx = 0; }},
      {"speed", [](SynthOptions& o) { o.speed = 0; }},
      {"radius_max", [](SynthOptions& o) { o.radius_max = 0.5 * o.radius_min; }},
      {"curvature", [](SynthOptions& o) { o.curvature = 100; }},
      {"max_depth", [](SynthOptions& o) { o.max_depth = 1.0; }},  // > 65535 * 1e-5 m
      {"camera_offset", [](SynthOptions& o) { o.fold_amplitude = 0.6, o.camera_offset = 0.3; }},
      {"noise_sigma", [](SynthOptions& o) { o.noise_sigma = -1; }},
      {"wobble_roll", [](SynthOptions& o) { o.wobble_roll = 3; }},
  };
  for (const Case& c : cases) {
    SynthOptions o;
    c.set(o);
    try {
      o.Check();
      ADD_FAILURE() << "Check() accepted a bad " << c.key;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.key(), c.key);
      EXPECT_NE(std::string(e.what()).find(c.key), std::string::npos) << e.what();
    }
  }
  SynthOptions ok;
  EXPECT_NO_THROW(ok.Check());
  SynthOptions bad;
  bad.frames = -1;
  EXPECT_THROW(RenderSynthetic(bad, testing::TempDir("bad")), ConfigError);
}

TEST(SynthOptions, LoadsFromYamlWithEveryKeyDocumented) {
  const auto o = LoadOptions<SynthOptions>(
      ConfigSource::FromString("frames: 7\nspeed: 0.003\nvideo: true\nseed: 42\n"));
  EXPECT_EQ(o.frames, 7);
  EXPECT_DOUBLE_EQ(o.speed, 0.003);
  EXPECT_TRUE(o.video);
  EXPECT_EQ(o.seed, 42);
  EXPECT_THROW(LoadOptions<SynthOptions>(ConfigSource::FromString("frames: 0\n")), ConfigError);
  const std::string yaml = ToYaml(SynthOptions{});
  for (const char* key : {"fold_amplitude", "deformation_amplitude", "light_falloff",
                          "depth_unit_m", "mesh_resolution"}) {
    EXPECT_NE(yaml.find(key), std::string::npos) << key;
  }
}

TEST(MakeTrajectory, LongDefaultFlightStaysInTheColonMotionRange) {
  // No rendering: the 300-frame default path, checked frame by frame.
  SynthOptions o;
  const TubeScene scene(o, 2 * o.radius_max + 0.005 + o.frames * o.speed + 0.1);
  const std::vector<CameraState> cams = MakeTrajectory(scene, o);
  ASSERT_EQ(cams.size(), 300u);
  double rot_sum = 0, rot_max = 0;
  for (size_t k = 1; k < cams.size(); ++k) {
    const double dt =
        geometry::TranslationDistance(cams[k - 1].scene_from_cam, cams[k].scene_from_cam);
    const double dr =
        geometry::RotationDistance(cams[k - 1].scene_from_cam, cams[k].scene_from_cam) * 180 / M_PI;
    EXPECT_GT(dt, 0.8 * o.speed);
    EXPECT_LT(dt, 1.3 * o.speed);
    rot_sum += dr;
    rot_max = std::max(rot_max, dr);
  }
  const double rot_mean = rot_sum / (cams.size() - 1);
  EXPECT_GT(rot_mean, 0.5);  // degrees per frame: the camera does turn...
  EXPECT_LT(rot_max, 5.0);   // ...within DESIGN.md's 1-5 degrees per frame
}

// sim.wobble_roll scales the wobble's rotation about the view axis (the scope twisted) alone.
TEST(MakeTrajectory, WobbleRollTurnsAboutTheViewAxis) {
  auto mean_abs_rates = [](double roll) {
    SynthOptions o;
    o.frames = 200;
    o.wobble_deg = 12;
    o.wobble_roll = roll;
    const TubeScene scene(o, 2 * o.radius_max + 0.005 + o.frames * o.speed + 0.1);
    const std::vector<CameraState> cams = MakeTrajectory(scene, o);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (size_t k = 1; k < cams.size(); ++k) {
      const Eigen::Matrix3d prev_from_cur =
          cams[k - 1].scene_from_cam.linear().transpose() * cams[k].scene_from_cam.linear();
      const Eigen::AngleAxisd aa(prev_from_cur);
      sum += (aa.angle() * aa.axis()).cwiseAbs();
    }
    return Eigen::Vector3d(sum / (cams.size() - 1));
  };
  const Eigen::Vector3d none = mean_abs_rates(0), strong = mean_abs_rates(2);
  EXPECT_GT(strong.z(), 4 * none.z()) << none.transpose() << " / " << strong.transpose();
  EXPECT_NEAR(strong.x(), none.x(), 0.1 * none.x());  // pitch and yaw unchanged
  EXPECT_NEAR(strong.y(), none.y(), 0.1 * none.y());
}

}  // namespace
}  // namespace bodyslam::sim
