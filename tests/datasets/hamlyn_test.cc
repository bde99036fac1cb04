// Hamlyn (rectified, Recasens et al.): the training layout rectifiedNN/rectifiedNN/{image01,
// depth01, image02, depth02} with calibration/NN/intrinsics.txt, and the tracking layout
// rectifiedNN/{color, depth, intrinsics.txt (3x4)}; uint16 millimetre depth, valid 1-300 mm.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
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
  right.hamlyn.camera = "right";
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

}  // namespace
}  // namespace bodyslam
