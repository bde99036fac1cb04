// monodepth2's compute_errors with evaluate_depth.py's masking, median scaling and clamping, on
// hand-computed cases.
#include "bodyslam/eval/depth_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/core.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/io/image_io.h"
#include "support/test_support.h"

namespace bodyslam::eval {
namespace {

cv::Mat Depth(int rows, int cols, std::initializer_list<float> values) {
  cv::Mat m(rows, cols, CV_32F);
  auto it = values.begin();
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) m.at<float>(r, c) = *it++;
  }
  return m;
}

DepthEvalOptions Plain() {
  DepthEvalOptions o;  // preset none: 1e-3 - 80 m, median scaling off
  return o;
}

TEST(DepthErrors, EachFormulaByHand) {
  // Valid pixels (gt, pred): (1, 1), (2, 4), (4, 2); gt = 0 is masked out.
  const auto e = ComputeDepthErrors(Depth(2, 2, {1, 2, 4, 0}), Depth(2, 2, {1, 4, 2, 3}), Plain());
  ASSERT_TRUE(e);
  EXPECT_EQ(e->valid_pixels, 3u);
  EXPECT_DOUBLE_EQ(e->abs_rel, (0.0 + 2.0 / 2 + 2.0 / 4) / 3);  // 0.5
  EXPECT_DOUBLE_EQ(e->sq_rel, (0.0 + 4.0 / 2 + 4.0 / 4) / 3);   // 1
  EXPECT_DOUBLE_EQ(e->rmse, std::sqrt(8.0 / 3));
  EXPECT_NEAR(e->rmse_log, std::sqrt(2 * std::log(2.0) * std::log(2.0) / 3), 1e-15);
  // max(g/p, p/g) = 1, 2, 2: only the first is below 1.25, 1.5625 and 1.953125.
  EXPECT_DOUBLE_EQ(e->a1, 1.0 / 3);
  EXPECT_DOUBLE_EQ(e->a2, 1.0 / 3);
  EXPECT_DOUBLE_EQ(e->a3, 1.0 / 3);
  EXPECT_DOUBLE_EQ(e->scale_ratio, 1.0);
}

TEST(DepthErrors, ThresholdsAreStrict) {
  // ratio exactly 1.25 is not < 1.25 (but is < 1.25^2).
  const auto e = ComputeDepthErrors(Depth(1, 1, {1.0f}), Depth(1, 1, {1.25f}), Plain());
  EXPECT_DOUBLE_EQ(e->a1, 0.0);
  EXPECT_DOUBLE_EQ(e->a2, 1.0);
}

TEST(DepthErrors, MedianScalingPerImage) {
  DepthEvalOptions o = Plain();
  o.median_scaling = MedianScaling::kOn;
  // pred is gt / 2 everywhere: ratio median(gt) / median(pred) = 2, all errors vanish.
  const auto e = ComputeDepthErrors(Depth(1, 3, {2, 4, 6}), Depth(1, 3, {1, 2, 3}), o);
  EXPECT_DOUBLE_EQ(e->scale_ratio, 2.0);
  EXPECT_DOUBLE_EQ(e->abs_rel, 0.0);
  EXPECT_DOUBLE_EQ(e->a1, 1.0);
  // Even count: numpy median averages the middle two. gt {1, 2, 3, 4} -> 2.5; pred {1, 1, 1, 3}
  // -> 1; ratio 2.5.
  const auto f = ComputeDepthErrors(Depth(1, 4, {1, 2, 3, 4}), Depth(1, 4, {1, 1, 3, 1}), o);
  EXPECT_DOUBLE_EQ(f->scale_ratio, 2.5);
  // Presets turn it on by default.
  DepthEvalOptions hamlyn;
  hamlyn.preset = DepthPreset::kHamlyn;
  EXPECT_TRUE(hamlyn.MedianScale());
  EXPECT_FALSE(Plain().MedianScale());
}

TEST(DepthErrors, PresetMasksAndClamping) {
  DepthEvalOptions hamlyn;
  hamlyn.preset = DepthPreset::kHamlyn;  // 1 mm < gt < 300 mm, clamp to [1, 300] mm
  hamlyn.median_scaling = MedianScaling::kOff;
  // gt 0.5 mm and 350 mm masked; gt 100 mm with pred 5 m clamped to 0.3 m: abs_rel = 2.
  const auto e = ComputeDepthErrors(Depth(1, 3, {0.0005f, 0.35f, 0.1f}),
                                    Depth(1, 3, {0.1f, 0.1f, 5.0f}), hamlyn);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->valid_pixels, 1u);
  EXPECT_NEAR(e->abs_rel, (0.3 - 0.1) / 0.1, 1e-6);
  // A prediction below the minimum is clamped up to 1 mm.
  const auto low = ComputeDepthErrors(Depth(1, 1, {0.01f}), Depth(1, 1, {0.0f}), hamlyn);
  EXPECT_NEAR(low->abs_rel, (0.01 - 0.001) / 0.01, 1e-6);

  DepthEvalOptions scared;
  scared.preset =
      DepthPreset::kScared;  // the peers' 1e-3 mm floor: 0.5 mm is kept, only 0 is masked
  scared.median_scaling = MedianScaling::kOff;
  const auto s = ComputeDepthErrors(Depth(1, 3, {0.0005f, 0.0f, 0.16f}),
                                    Depth(1, 3, {0.0005f, 0.1f, 0.1f}), scared);
  EXPECT_EQ(s->valid_pixels, 1u);
  // --min/--max override the preset.
  scared.max_depth = 0.2;
  EXPECT_EQ(ComputeDepthErrors(Depth(1, 3, {0.0005f, 0.0f, 0.16f}),
                               Depth(1, 3, {0.0005f, 0.1f, 0.1f}), scared)
                ->valid_pixels,
            2u);
}

TEST(DepthErrors, NoValidPixelIsSkippedAndSizesAreResized) {
  EXPECT_FALSE(ComputeDepthErrors(Depth(1, 2, {0, 0}), Depth(1, 2, {1, 1}), Plain()));
  // A constant prediction at half resolution is resized to the ground truth's size.
  const auto e = ComputeDepthErrors(cv::Mat(4, 4, CV_32F, cv::Scalar(2.0f)),
                                    cv::Mat(2, 2, CV_32F, cv::Scalar(1.0f)), Plain());
  ASSERT_TRUE(e);
  EXPECT_EQ(e->valid_pixels, 16u);
  EXPECT_NEAR(e->abs_rel, 0.5, 1e-12);
}

TEST(DepthEvalFolders, MeansOverImagesAndPerImageValues) {
  const auto dir = testing::TempDir("depth_folders");
  std::filesystem::create_directories(dir / "gt");
  std::filesystem::create_directories(dir / "pred");
  // Image 0: perfect. Image 1: pred = 2 x gt (median scaling off: abs_rel 1). 16-bit PNGs in mm.
  io::WriteDepthPng(dir / "gt/000000.png", cv::Mat(3, 3, CV_32F, cv::Scalar(0.05f)), 1e-3);
  io::WriteDepthPng(dir / "pred/000000.png", cv::Mat(3, 3, CV_32F, cv::Scalar(0.05f)), 1e-3);
  io::WriteDepthPng(dir / "gt/000001.png", cv::Mat(3, 3, CV_32F, cv::Scalar(0.04f)), 1e-3);
  io::WriteDepthPng(dir / "pred/000001.png", cv::Mat(3, 3, CV_32F, cv::Scalar(0.08f)), 1e-3);
  DepthEvalOptions o;
  o.preset = DepthPreset::kScared;
  o.median_scaling = MedianScaling::kOff;
  const DepthEvalResult r = EvaluateDepthFolders(dir / "gt", dir / "pred", o, 1e-3, 1e-3);
  ASSERT_EQ(r.per_image.size(), 2u);
  EXPECT_NEAR(r.per_image[0].errors.abs_rel, 0.0, 1e-12);
  EXPECT_NEAR(r.per_image[1].errors.abs_rel, 1.0, 1e-12);
  EXPECT_NEAR(r.mean.abs_rel, 0.5, 1e-12);
  EXPECT_NEAR(r.mean.a1, 0.5, 1e-12);
  // With median scaling (the preset's default) both are perfect.
  o.median_scaling = MedianScaling::kAuto;
  EXPECT_NEAR(EvaluateDepthFolders(dir / "gt", dir / "pred", o, 1e-3, 1e-3).mean.abs_rel, 0.0,
              1e-12);
  // A ground truth without a prediction names the file.
  std::filesystem::remove(dir / "pred/000001.png");
  try {
    EvaluateDepthFolders(dir / "gt", dir / "pred", o, 1e-3, 1e-3);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("000001.png"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bodyslam::eval
