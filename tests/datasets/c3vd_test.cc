// C3VD: a sequence folder with unpadded NNNN_color.png, padded NNNN_depth.tiff (uint16, mm =
// v * 100 / 65535, 0 and 65535 invalid), pose.txt (column-major camera-to-world, mm) and the
// fisheye camera_intrinsics.txt one level up.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/datasets/datasets.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/sequence.h"
#include "support/test_support.h"
#include "test_data.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 30, kH = 24, kFrames = 3;

uint16_t Stored(int u, int v, int frame) {
  if (u == 0 && v == 0) return 0;
  if (u == 1 && v == 0) return 65535;
  return static_cast<uint16_t>(1000 + 97 * u + 1013 * v + 331 * frame);
}

// 16 values a line, column by column (T(r, c) = v[4c + r]), millimetres.
std::string PoseLine(const geometry::Pose3& world_from_cam) {
  Eigen::Matrix4d T = world_from_cam.matrix();
  T.topRightCorner<3, 1>() *= 1000.0;
  std::string line;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) {
      char buf[40];
      std::snprintf(buf, sizeof(buf), "%.17g", T(r, c));
      line += (line.empty() ? "" : ",") + std::string(buf);
    }
  }
  return line + "\n";
}

fs::path MakeSequence(const fs::path& root) {
  const fs::path seq = root / "cecum_t1_a";
  fs::create_directories(seq);
  testing::WriteText(root / "camera_intrinsics.txt",
                     "; omnidirectional camera intrinsics\nwidth = 30\nheight = 24\ncx = 14.7\n"
                     "cy = 11.2\na0 = 17.5\na1 = 0.0\na2 = -0.0005\na3 = -2.7e-07\na4 = -2.2e-10\n"
                     "c = 0.9999\nd = 1.10e-4\ne = -1.83e-4\n");
  std::string poses;
  const auto motion = testing::Motion(kFrames);
  for (int i = 0; i < kFrames; ++i) {
    cv::imwrite((seq / Str(i, "_color.png")).string(), testing::Pattern(kW, kH, i));
    cv::Mat d(kH, kW, CV_16UC1);
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) d.at<uint16_t>(v, u) = Stored(u, v, i);
    char name[32];
    std::snprintf(name, sizeof(name), "%04d_depth.tiff", i);
    cv::imwrite((seq / name).string(), d);
    poses += PoseLine(motion[i]);
  }
  testing::WriteText(seq / "pose.txt", poses);
  return seq;
}

TEST(C3vd, ConvertsDepthPosesAndPinholeApproximation) {
  const fs::path seq_dir = MakeSequence(testing::TempDir("c3vd"));
  ASSERT_EQ(datasets::DetectDatasetKind(seq_dir), datasets::DatasetKind::kC3vd);
  const fs::path out = testing::TempDir("c3vd_out") / "seq";
  datasets::ConvertOptions options;
  options.c3vd.undistort = false;  // original images, pinhole of the image centre
  datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq_dir, out, options);
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_EQ(seq.intrinsics().width, kW);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fx, 0.9999 * 17.5);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fy, 17.5);
  EXPECT_DOUBLE_EQ(seq.intrinsics().cx, 14.7);
  EXPECT_DOUBLE_EQ(seq.intrinsics().cy, 11.2);
  const auto motion = testing::Motion(kFrames);
  for (int i = 0; i < kFrames; ++i) {
    const geometry::Pose3& T = seq.groundtruth()[i].world_from_cam;
    EXPECT_LT((T.translation() - motion[i].translation()).norm(), 1e-9) << i;
    EXPECT_LT(geometry::RotationAngleBetween(T.rotation(), motion[i].rotation()), 1e-9) << i;
    EXPECT_EQ(cv::norm(seq.Rgb(i), testing::Pattern(kW, kH, i), cv::NORM_INF), 0.0);
    const cv::Mat d = seq.Depth(i);
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const uint16_t s = Stored(u, v, i);
        const double want = (s == 0 || s == 65535) ? 0.0 : s * 100.0 / 65535.0 * 1e-3;
        ASSERT_NEAR(d.at<float>(v, u), want, 1e-8) << i << " " << u << "," << v;
      }
    }
  }
}

// C3VD's calibration scaled to a 30x24 image (a_k scale by s^(1-k), s = 30 / 1350).
constexpr double kCx = 15.06, kCy = 12.07, kA0 = 17.06, kA2 = -0.02666, kA3 = -5.456e-4,
                 kA4 = -1.972e-5, kC = 0.9999, kD = 1.1e-4, kE = -1.83e-4;

// The fisheye ray of pixel (u, v), as C3VD's renderer unprojects (render/Render.cu pixel2Ray):
// (u'', v'') = inverse([[c, e], [d, 1]]) (px - centre), z = a0 + a2 rho^2 + a3 rho^3 + a4 rho^4.
Eigen::Vector3d FisheyeRay(double u, double v) {
  Eigen::Matrix2d M;
  M << kC, kE, kD, 1.0;
  const Eigen::Vector2d p = M.inverse() * Eigen::Vector2d(u - kCx, v - kCy);
  const double rho = p.norm();
  return Eigen::Vector3d(p.x(), p.y(),
                         kA0 + kA2 * rho * rho + kA3 * std::pow(rho, 3) + kA4 * std::pow(rho, 4));
}

// A tilted plane Z = 40 + 0.5 X (mm): the z-depth along a ray.
double PlaneZ(const Eigen::Vector3d& ray) { return 40.0 * ray.z() / (ray.z() - 0.5 * ray.x()); }

TEST(C3vd, UndistortsToAnExactPinholeCamera) {
  const fs::path root = testing::TempDir("c3vd_undistort");
  const fs::path seq_dir = root / "sigmoid_t3_a";
  fs::create_directories(seq_dir);
  testing::WriteText(root / "camera_intrinsics.txt",
                     Str("width = ", kW, "\nheight = ", kH, "\ncx = ", kCx, "\ncy = ", kCy,
                         "\na0 = ", kA0, "\na1 = 0\na2 = ", kA2, "\na3 = ", kA3, "\na4 = ", kA4,
                         "\nc = ", kC, "\nd = ", kD, "\ne = ", kE, "\n"));
  cv::Mat d(kH, kW, CV_16UC1);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u)
      d.at<uint16_t>(v, u) =
          static_cast<uint16_t>(std::lround(PlaneZ(FisheyeRay(u, v)) / 100.0 * 65535.0));
  cv::imwrite((seq_dir / "0000_depth.tiff").string(), d);
  cv::imwrite((seq_dir / "0_color.png").string(), testing::Pattern(kW, kH, 0));
  testing::WriteText(seq_dir / "pose.txt", PoseLine(geometry::Pose3::Identity()));

  const fs::path out = testing::TempDir("c3vd_undistort_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq_dir, out, {});
  const io::Sequence seq = io::Sequence::Open(out);
  const io::Intrinsics& in = seq.intrinsics();
  EXPECT_DOUBLE_EQ(in.fx, kA0);
  EXPECT_DOUBLE_EQ(in.fy, kA0);
  EXPECT_DOUBLE_EQ(in.cx, (kW - 1) / 2.0);
  EXPECT_DOUBLE_EQ(in.cy, (kH - 1) / 2.0);
  const cv::Mat z = seq.Depth(0);
  // Each pinhole pixel takes the nearest fisheye sample: its value must be the stored depth of
  // one of the fisheye pixels whose rays are nearest to the pinhole ray (4 candidates, found by
  // angle, independently of the converter's projection); and close to the exact plane depth.
  std::vector<Eigen::Vector3d> fisheye_rays;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) fisheye_rays.push_back(FisheyeRay(u, v).normalized());
  int valid = 0;
  double sum_error = 0, sum_if_not_undistorted = 0;
  for (int v = 0; v < kH; ++v) {
    for (int u = 0; u < kW; ++u) {
      const double got = z.at<float>(v, u) * 1e3;
      if (got == 0) continue;
      ++valid;
      const Eigen::Vector3d ray((u - in.cx) / in.fx, (v - in.cy) / in.fy, 1.0);
      std::vector<std::pair<double, int>> by_angle;
      for (int k = 0; k < kW * kH; ++k)
        by_angle.push_back({-fisheye_rays[k].dot(ray.normalized()), k});
      std::partial_sort(by_angle.begin(), by_angle.begin() + 4, by_angle.end());
      double best = 1e9;
      for (int n = 0; n < 4; ++n) {
        const int k = by_angle[n].second;
        const double stored =
            std::lround(PlaneZ(FisheyeRay(k % kW, k / kW)) / 100.0 * 65535.0) * 100.0 / 65535.0;
        best = std::min(best, std::abs(got - stored));
      }
      ASSERT_LT(best, 1e-3) << u << "," << v;
      sum_error += std::abs(got - PlaneZ(ray));
      sum_if_not_undistorted += std::abs(PlaneZ(FisheyeRay(u, v)) - PlaneZ(ray));
    }
  }
  EXPECT_GT(valid, kW * kH / 2);
  // Against the exact plane: nearest-neighbour sampling error only (the slope is ~1.2 mm per
  // pixel), well below the error of reading the fisheye depth as if it were pinhole.
  const double mean_error = sum_error / valid, mean_if_not = sum_if_not_undistorted / valid;
  EXPECT_LT(mean_error, 0.7) << "mm";
  EXPECT_LT(mean_error, 0.3 * mean_if_not) << mean_if_not << " mm without undistortion";
}

TEST(C3vd, RowMajorPoseFileIsRejectedWithItsLine) {
  const fs::path seq_dir = MakeSequence(testing::TempDir("c3vd_rowmajor"));
  // The same matrices written row by row: the translation lands in the last row.
  std::string lines;
  for (const auto& p : testing::Motion(kFrames)) {
    Eigen::Matrix4d T = p.matrix();
    T.topRightCorner<3, 1>() *= 1000.0;
    std::string line;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) line += (line.empty() ? "" : ",") + Str(T(r, c));
    lines += line + "\n";
  }
  testing::WriteText(seq_dir / "pose.txt", lines);
  try {
    datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq_dir, testing::TempDir("x") / "s",
                             {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("pose.txt:1"), std::string::npos) << e.what();
  }
}

TEST(C3vd, PinholeOptionAndMissingCalibration) {
  const fs::path root = testing::TempDir("c3vd_pin");
  const fs::path seq_dir = MakeSequence(root);
  fs::remove(root / "camera_intrinsics.txt");
  EXPECT_THROW(datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq_dir,
                                        testing::TempDir("y") / "s", {}),
               Error);
  datasets::ConvertOptions options;
  options.c3vd.pinhole = {20, 21, 14.5, 11.5};
  const fs::path out = testing::TempDir("c3vd_pin_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq_dir, out, options);
  EXPECT_DOUBLE_EQ(io::Sequence::Open(out).intrinsics().fy, 21.0);
}

std::string G17(double v) {
  char buf[40];
  std::snprintf(buf, sizeof(buf), "%.17g", v);
  return buf;
}

// The first release's calibration/cfhq190l_omnidirectional_params/ (values + format files): the
// numbers of an equivalent C3VDv2 key file with cx, cy 1-based (MATLAB) and c, d, e as e, f, g.
void WriteFirstReleaseCalibration(const fs::path& root, int w, int h, double cx, double cy,
                                  double a0, double a2, double a3, double a4, double c, double d,
                                  double e) {
  const fs::path dir = root / "calibration/cfhq190l_omnidirectional_params";
  testing::WriteText(dir / "cfhq190l_omnidirectional_values.txt",
                     Str(w, " ", h, " ", G17(cx + 1), " ", G17(cy + 1), " ", G17(a0), " ", G17(a2),
                         " ", G17(a3), " ", G17(a4), " ", G17(c), " ", G17(d), " ", G17(e), "\n"));
  testing::WriteText(dir / "cfhq190l_omnidirectional_format.txt",
                     "width height cx cy a0 a2 a3 a4 e f g\n");
}

std::string KeyFile(int w, int h, double cx, double cy, double a0, double a2, double a3, double a4,
                    double c, double d, double e) {
  return Str("; omnidirectional camera intrinsics\nwidth = ", w, "\nheight = ", h,
             "\ncx = ", G17(cx), "\ncy = ", G17(cy), "\na0 = ", G17(a0),
             "\na1 = 0.0\na2 = ", G17(a2), "\na3 = ", G17(a3), "\na4 = ", G17(a4), "\nc = ", G17(c),
             "\nd = ", G17(d), "\ne = ", G17(e), "\n");
}

// Issue #20: the first release's positional calibration is read, found in its own folder, and
// gives the undistortion of the equivalent C3VDv2 file: projections within 1e-9 px, converted
// colour and depth identical.
TEST(C3vd, FirstReleaseCalibrationUndistortsLikeTheEquivalentC3vdv2File) {
  // CF-HQ190L values as the first release stores them (DurrLab/C3VD's loader: cx, cy 1 less).
  const fs::path real = testing::TempDir("c3vd_real_calib");
  WriteFirstReleaseCalibration(real, 1350, 1080, 678.544839263292, 542.975887548343,
                               769.243600037458, -0.000812770624150226, 6.25674244578925e-07,
                               -1.19662182144280e-09, 0.999986882249990, 0.00288273829525059,
                               -0.00296316513429569);
  testing::WriteText(real / "camera_intrinsics.txt",
                     KeyFile(1350, 1080, 678.544839263292, 542.975887548343, 769.243600037458,
                             -0.000812770624150226, 6.25674244578925e-07, -1.19662182144280e-09,
                             0.999986882249990, 0.00288273829525059, -0.00296316513429569));
  const datasets::OmniIntrinsics first = datasets::ReadOmniIntrinsics(
      real / "calibration/cfhq190l_omnidirectional_params/cfhq190l_omnidirectional_values.txt");
  const datasets::OmniIntrinsics v2 = datasets::ReadOmniIntrinsics(real / "camera_intrinsics.txt");
  EXPECT_NEAR(first.cx, 678.544839263292, 1e-9);
  EXPECT_NEAR(first.cy, 542.975887548343, 1e-9);
  EXPECT_EQ(first.c, v2.c);
  EXPECT_EQ(first.d, v2.d);
  EXPECT_EQ(first.e, v2.e);
  double worst = 0;
  int projected = 0;
  for (double x = -1.2; x <= 1.2; x += 0.05) {
    for (double y = -1.0; y <= 1.0; y += 0.05) {
      const auto a = datasets::OmniProject(first, Eigen::Vector3d(x, y, 1));
      const auto b = datasets::OmniProject(v2, Eigen::Vector3d(x, y, 1));
      ASSERT_EQ(a.has_value(), b.has_value());
      if (!a) continue;
      worst = std::max(worst, (*a - *b).norm());
      ++projected;
    }
  }
  EXPECT_GT(projected, 1000);
  EXPECT_LT(worst, 1e-9) << "px";

  // A whole conversion at 30x24 (undistorted, the default): the same images and intrinsics.
  const fs::path root1 = testing::TempDir("c3vd_first");
  const fs::path seq1 = MakeSequence(root1);
  fs::remove(root1 / "camera_intrinsics.txt");
  WriteFirstReleaseCalibration(root1, kW, kH, kCx, kCy, kA0, kA2, kA3, kA4, kC, kD, kE);
  const fs::path root2 = testing::TempDir("c3vd_v2");
  const fs::path seq2 = MakeSequence(root2);
  testing::WriteText(root2 / "camera_intrinsics.txt",
                     KeyFile(kW, kH, kCx, kCy, kA0, kA2, kA3, kA4, kC, kD, kE));
  const fs::path out1 = testing::TempDir("c3vd_first_out") / "seq";
  const fs::path out2 = testing::TempDir("c3vd_v2_out") / "seq";
  const auto s1 = datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq1, out1, {});
  datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq2, out2, {});
  const io::Sequence a = io::Sequence::Open(out1), b = io::Sequence::Open(out2);
  ASSERT_EQ(a.size(), b.size());
  EXPECT_DOUBLE_EQ(a.intrinsics().fx, b.intrinsics().fx);
  EXPECT_DOUBLE_EQ(a.intrinsics().cx, b.intrinsics().cx);
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(cv::norm(a.Rgb(i), b.Rgb(i), cv::NORM_INF), 0.0) << i;
    EXPECT_EQ(cv::norm(a.Depth(i), b.Depth(i), cv::NORM_INF), 0.0) << i;
  }
  bool said = false;
  for (const auto& c : s1.conventions)
    said |= c.find("cfhq190l_omnidirectional_values.txt (positional values") != std::string::npos;
  EXPECT_TRUE(said);
}

TEST(C3vd, FirstReleaseCalibrationErrorsNameTheFile) {
  const fs::path dir = testing::TempDir("c3vd_bad_values");
  testing::WriteText(dir / "cfhq190l_omnidirectional_values.txt", "1350 1080 679.5 543.9 769.2\n");
  try {
    datasets::ReadOmniIntrinsics(dir / "cfhq190l_omnidirectional_values.txt");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(
        std::string(e.what()).find("cfhq190l_omnidirectional_values.txt: expected 11 numbers"),
        std::string::npos)
        << e.what();
  }
}

// The release leaves the order of the stretch matrix ambiguous (docs/datasets.md): c3vd.stretch
// chooses it. `loader` ([[c, d], [e, 1]]) converts exactly as `renderer` ([[c, e], [d, 1]], the
// default) does with d and e exchanged in the file, and source.yaml names the order used. The
// stretch is exaggerated (d, e = +-0.08) so that the two orders give other images.
TEST(C3vd, TheStretchOrderIsAnOptionThatTheConventionsName) {
  const double d = 0.08, e = -0.08;
  auto convert = [&](const std::string& name, double file_d, double file_e,
                     const std::string& stretch, datasets::ConvertSummary* summary) {
    const fs::path root = testing::TempDir(name);
    const fs::path seq = MakeSequence(root);
    testing::WriteText(root / "camera_intrinsics.txt",
                       KeyFile(kW, kH, kCx, kCy, kA0, kA2, kA3, kA4, kC, file_d, file_e));
    datasets::ConvertOptions options;
    options.c3vd.stretch = ValueOf(stretch, datasets::kStretchNames, "stretch");
    const fs::path out = testing::TempDir(name + "_out") / "seq";
    *summary = datasets::ConvertDataset(datasets::DatasetKind::kC3vd, seq, out, options);
    return io::Sequence::Open(out);
  };
  datasets::ConvertSummary loader_summary, swapped_summary, renderer_summary;
  const io::Sequence loader = convert("c3vd_loader", d, e, "loader", &loader_summary);
  const io::Sequence swapped = convert("c3vd_swapped", e, d, "renderer", &swapped_summary);
  const io::Sequence renderer = convert("c3vd_renderer", d, e, "renderer", &renderer_summary);
  ASSERT_EQ(loader.size(), swapped.size());
  double differs = 0;
  for (size_t i = 0; i < loader.size(); ++i) {
    EXPECT_EQ(cv::norm(loader.Rgb(i), swapped.Rgb(i), cv::NORM_INF), 0.0) << i;
    EXPECT_EQ(cv::norm(loader.Depth(i), swapped.Depth(i), cv::NORM_INF), 0.0) << i;
    differs = std::max(differs, cv::norm(loader.Rgb(i), renderer.Rgb(i), cv::NORM_INF));
  }
  EXPECT_GT(differs, 0.0) << "the two orders gave the same images: the test sees no stretch";
  auto says = [](const datasets::ConvertSummary& s, const std::string& text) {
    for (const auto& c : s.conventions)
      if (c.find(text) != std::string::npos) return true;
    return false;
  };
  EXPECT_TRUE(says(loader_summary, "stretch [[c, d], [e, 1]] (c3vd.stretch: loader"));
  EXPECT_TRUE(says(renderer_summary, "stretch [[c, e], [d, 1]] (c3vd.stretch: renderer"));
}

}  // namespace
}  // namespace bodyslam
