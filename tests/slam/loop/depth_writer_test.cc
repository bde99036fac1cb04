// DepthWriter: the frame loop's background writer of depth PNGs (output.write_depth).
#include "bodyslam/slam/loop/depth_writer.h"

#include <gtest/gtest.h>

#include <fstream>

#include "bodyslam/core/error.h"
#include "bodyslam/io/image_io.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {
namespace fs = std::filesystem;

cv::Mat Ramp(int i) {
  cv::Mat d(12, 16, CV_32FC1);
  for (int y = 0; y < d.rows; ++y)
    for (int x = 0; x < d.cols; ++x) d.at<float>(y, x) = 0.01f * static_cast<float>(1 + i + x + y);
  return d;
}

TEST(DepthWriter, WritesEveryQueuedFrameBeforeFinishReturns) {
  const fs::path dir = bodyslam::testing::TempDir("depth_writer");
  constexpr double kUnit = 1e-5;
  DepthWriter writer(kUnit, /*capacity=*/2);  // smaller than the frames: Push must wait
  for (int i = 0; i < 20; ++i) writer.Push(dir / (std::to_string(i) + ".png"), Ramp(i));
  writer.Finish();
  EXPECT_EQ(writer.written(), 20u);
  for (int i = 0; i < 20; ++i) {
    const cv::Mat back = io::ReadDepthPng(dir / (std::to_string(i) + ".png"), kUnit);
    ASSERT_EQ(back.size(), Ramp(i).size());
    EXPECT_LT(cv::norm(back, Ramp(i), cv::NORM_INF), kUnit) << "frame " << i;
  }
  writer.Finish();  // idempotent
}

TEST(DepthWriter, AWriteErrorNamesTheFileAndIsRethrown) {
  const fs::path dir = bodyslam::testing::TempDir("depth_writer_error");
  std::ofstream(dir / "not_a_folder") << "x";
  const fs::path bad = dir / "not_a_folder" / "000003.png";
  DepthWriter writer(1e-5, 4);
  writer.Push(dir / "000002.png", Ramp(2));
  writer.Push(bad, Ramp(3));
  try {
    for (int i = 4; i < 100; ++i) writer.Push(dir / (std::to_string(i) + ".png"), Ramp(i));
    writer.Finish();
    FAIL() << "expected an Error naming " << bad;
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("000003.png"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(dir / "000002.png"));
}

}  // namespace
}  // namespace bodyslam::slam
