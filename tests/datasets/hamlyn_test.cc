// Hamlyn (rectified, Recasens et al.): the training layout rectifiedNN/rectifiedNN/{image01,
// depth01, image02, depth02} with calibration/NN/intrinsics.txt, and the tracking layout
// rectifiedNN/{color, depth, intrinsics.txt (3x4)}; uint16 millimetre depth, valid 1-300 mm.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/datasets/datasets.h"
#include "bodyslam/io/sequence.h"
#include "support/test_support.h"
#include "test_data.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 40, kH = 30;

uint16_t StoredMm(int u, int v, int frame, int camera) {
  if (v == 0 && u == 0) return 0;    // invalid
  if (v == 0 && u == 1) return 305;  // beyond the 300 mm saturation: invalid
  if (v == 0 && u == 2) return 300;  // saturated, kept
  if (v == 0 && u == 3) return 1;    // the lower bound, kept
  return static_cast<uint16_t>(20 + u + 2 * v + 7 * frame + 100 * camera);
}

void WriteView(const fs::path& images, const fs::path& depth, int frames, int camera,
               const char* ext) {
  fs::create_directories(images);
  fs::create_directories(depth);
  for (int i = 0; i < frames; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%010d", i);
    cv::imwrite((images / (std::string(name) + ext)).string(),
                testing::Pattern(kW, kH, i + 3 * camera));
    cv::Mat d(kH, kW, CV_16UC1);
    for (int v = 0; v < kH; ++v)
      for (int u = 0; u < kW; ++u) d.at<uint16_t>(v, u) = StoredMm(u, v, i, camera);
    cv::imwrite((depth / (std::string(name) + ".png")).string(), d);
  }
}

void ExpectDepth(const io::Sequence& seq, int camera) {
  for (size_t i = 0; i < seq.size(); ++i) {
    const cv::Mat d = seq.Depth(i);
    for (int v = 0; v < kH; ++v) {
      for (int u = 0; u < kW; ++u) {
        const uint16_t mm = StoredMm(u, v, static_cast<int>(i), camera);
        const double want = (mm >= 1 && mm <= 300) ? mm * 1e-3 : 0.0;
        ASSERT_NEAR(d.at<float>(v, u), want, 1e-7) << "frame " << i << " " << u << "," << v;
      }
    }
  }
}

TEST(Hamlyn, NestedTrainingLayoutWithSeparateCalibration) {
  const fs::path root = testing::TempDir("hamlyn");
  const fs::path dir = root / "rectified01";
  WriteView(dir / "rectified01/image01", dir / "rectified01/depth01", 3, 0, ".jpg");
  WriteView(dir / "rectified01/image02", dir / "rectified01/depth02", 3, 1, ".jpg");
  testing::WriteText(root / "calibration/01/intrinsics.txt",
                     "383.1 0 155.8\n0 383.2 124.5\n0 0 1\n");
  testing::WriteText(root / "calibration/01/extrinsics.txt", "1 0 0 -5.2\n0 1 0 0\n0 0 1 0\n");
  ASSERT_EQ(datasets::DetectDatasetKind(dir), datasets::DatasetKind::kHamlyn);

  const fs::path out = testing::TempDir("hamlyn_out") / "seq";
  const auto s = datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, dir, out, {});
  EXPECT_EQ(s.frames, 3u);
  EXPECT_FALSE(s.has_poses);
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 3u);
  EXPECT_FALSE(seq.has_groundtruth());
  EXPECT_EQ(seq.intrinsics().width, kW);
  EXPECT_EQ(seq.intrinsics().height, kH);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fx, 383.1);
  EXPECT_DOUBLE_EQ(seq.intrinsics().fy, 383.2);
  EXPECT_DOUBLE_EQ(seq.intrinsics().cx, 155.8);
  EXPECT_DOUBLE_EQ(seq.intrinsics().cy, 124.5);
  EXPECT_DOUBLE_EQ(seq.intrinsics().depth_unit_m, 1e-3);
  ExpectDepth(seq, 0);
  for (size_t i = 0; i < seq.size(); ++i) {
    // JPEG frames: close to the pattern of the left view, far from the right view's.
    cv::Mat diff;
    cv::absdiff(seq.Rgb(i), testing::Pattern(kW, kH, static_cast<int>(i)), diff);
    EXPECT_LT(cv::mean(diff)[0], 3.0) << "frame " << i;
  }

  datasets::ConvertOptions right;
  right.hamlyn.camera = datasets::HamlynCamera::kRight;
  const fs::path out_right = testing::TempDir("hamlyn_right") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, dir, out_right, right);
  ExpectDepth(io::Sequence::Open(out_right), 1);
}

TEST(Hamlyn, TrackingLayoutWithProjectionMatrixAndFrameSelection) {
  const fs::path dir = testing::TempDir("hamlyn_track") / "rectified14";
  WriteView(dir / "color", dir / "depth", 5, 0, ".png");
  testing::WriteText(dir / "intrinsics.txt", "417.9 0 157.3 0\n0 417.9 138.9 0\n0 0 1 0\n");
  datasets::ConvertOptions options;
  options.stride = 2;
  const fs::path out = testing::TempDir("hamlyn_track_out") / "seq";
  datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, dir, out, options);
  const io::Sequence seq = io::Sequence::Open(out);
  ASSERT_EQ(seq.size(), 3u);  // frames 0, 2, 4
  EXPECT_DOUBLE_EQ(seq.intrinsics().cx, 157.3);
  EXPECT_EQ(cv::norm(seq.Rgb(1), testing::Pattern(kW, kH, 2), cv::NORM_INF), 0.0);
  EXPECT_NEAR(seq.Depth(1).at<float>(5, 5), (20 + 5 + 10 + 14) * 1e-3, 1e-7);
}

TEST(Hamlyn, MissingCalibrationNamesWhereItLooked) {
  const fs::path dir = testing::TempDir("hamlyn_nocal") / "rectified03";
  WriteView(dir / "image01", dir / "depth01", 1, 0, ".png");
  try {
    datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, dir, testing::TempDir("x") / "s", {});
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("calibration/03/intrinsics.txt"), std::string::npos)
        << e.what();
  }
}

// A 640x480 rectified folder (two frames, no depth) with the given intrinsics.txt text.
fs::path MakeVga(const std::string& name, const std::string& intrinsics) {
  const fs::path dir = testing::TempDir(name) / name;
  fs::create_directories(dir / "image01");
  for (int i = 0; i < 2; ++i) {
    char file[32];
    std::snprintf(file, sizeof(file), "%010d.png", i);
    cv::imwrite((dir / "image01" / file).string(), testing::Pattern(640, 480, i));
  }
  testing::WriteText(dir / "intrinsics.txt", intrinsics);
  return dir;
}

std::vector<std::string> IntrinsicsWarnings(const datasets::ConvertSummary& s) {
  std::vector<std::string> found;
  for (const auto& w : s.warnings)
    if (w.find("do not fit") != std::string::npos) found.push_back(w);
  return found;
}

// Issue #20: rectified01's released calibration is for half resolution (fx 383.19, cx 155.97,
// cy 124.33 at 640x480; the same rig's rectified06: fx 765.82, cx 276.47, cy 253.68).
TEST(Hamlyn, IntrinsicsThatDoNotFitTheImagesAreReported) {
  const fs::path r01 = MakeVga("rectified01",
                               "383.1901395 0 155.9659519195557\n0 383.1901395 124.3335933685303\n"
                               "0 0 1\n");
  const fs::path out = testing::TempDir("hamlyn_r01_out") / "seq";
  const auto s = datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, r01, out, {});
  const auto w = IntrinsicsWarnings(s);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("rectified01/intrinsics.txt: the intrinsics do not fit the 640x480"),
            std::string::npos)
      << w[0];
  EXPECT_NE(w[0].find("principal point"), std::string::npos) << w[0];
  EXPECT_NE(w[0].find("hamlyn.intrinsics_scale=2"), std::string::npos) << w[0];
  EXPECT_DOUBLE_EQ(io::Sequence::Open(out).intrinsics().fx, 383.1901395);  // kept as stored
  EXPECT_NE(ReadFileToString(out / "source.yaml").find("do not fit the 640x480"),
            std::string::npos);

  // Scaled by 2 it fits: no warning, and source.yaml says what was done.
  datasets::ConvertOptions options;
  options.hamlyn.intrinsics_scale = 2;
  const fs::path out2 = testing::TempDir("hamlyn_r01_scaled") / "seq";
  const auto s2 = datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, r01, out2, options);
  EXPECT_TRUE(IntrinsicsWarnings(s2).empty());
  const io::Intrinsics in = io::Sequence::Open(out2).intrinsics();
  EXPECT_DOUBLE_EQ(in.fx, 2 * 383.1901395);
  EXPECT_DOUBLE_EQ(in.cx, (155.9659519195557 + 0.5) * 2 - 0.5);
  EXPECT_NE(ReadFileToString(out2 / "source.yaml").find("scaled by hamlyn.intrinsics_scale = 2"),
            std::string::npos);

  // rectified06's calibration fits its 640x480 images.
  const fs::path r06 = MakeVga("rectified06",
                               "765.8236885 0 276.4727783203125\n0 765.8236885 253.6752815246582\n"
                               "0 0 1\n");
  EXPECT_TRUE(
      IntrinsicsWarnings(datasets::ConvertDataset(datasets::DatasetKind::kHamlyn, r06,
                                                  testing::TempDir("hamlyn_r06_out") / "seq", {}))
          .empty());

  // A centred principal point with an implausible focal length (162 degrees across).
  const fs::path wide = MakeVga("rectified99", "50 0 319.5\n0 50 239.5\n0 0 1\n");
  const auto w3 = IntrinsicsWarnings(datasets::ConvertDataset(
      datasets::DatasetKind::kHamlyn, wide, testing::TempDir("hamlyn_wide_out") / "seq", {}));
  ASSERT_EQ(w3.size(), 1u);
  EXPECT_NE(w3[0].find("field of view"), std::string::npos) << w3[0];
}

}  // namespace
}  // namespace bodyslam
