#include "bodyslam/io/image_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam::io {
namespace {

namespace fs = std::filesystem;

template <typename Fn>
std::string ErrorMessage(Fn fn) {
  try {
    fn();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(ImageIo, ColorRoundTripIsExactForPng) {
  const fs::path dir = testing::TempDir("img");
  cv::Mat bgr(48, 64, CV_8UC3);
  cv::randu(bgr, 0, 256);
  WriteImage(dir / "a.png", bgr);
  const cv::Mat back = ReadColorImage(dir / "a.png");
  ASSERT_EQ(back.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(back, bgr, cv::NORM_INF), 0.0);
  // Channel order is BGR (OpenCV's): a pure-blue pixel stays in channel 0.
  cv::Mat blue(4, 4, CV_8UC3, cv::Scalar(255, 0, 0));
  WriteImage(dir / "blue.png", blue);
  EXPECT_EQ(ReadColorImage(dir / "blue.png").at<cv::Vec3b>(0, 0), cv::Vec3b(255, 0, 0));
  // Grey images are expanded to 3 channels.
  cv::Mat grey(4, 4, CV_8UC1, cv::Scalar(77));
  WriteImage(dir / "grey.png", grey);
  EXPECT_EQ(ReadColorImage(dir / "grey.png").at<cv::Vec3b>(1, 1), cv::Vec3b(77, 77, 77));
}

TEST(ImageIo, MissingAndCorruptFilesNameTheFile) {
  const fs::path dir = testing::TempDir("img_bad");
  std::string msg = ErrorMessage([&] { ReadColorImage(dir / "nope.png"); });
  EXPECT_NE(msg.find("nope.png"), std::string::npos) << msg;
  // Truncated PNG: the first half of a valid file.
  cv::Mat bgr(64, 64, CV_8UC3);
  cv::randu(bgr, 0, 256);
  WriteImage(dir / "full.png", bgr);
  const std::string bytes = ReadFileToString(dir / "full.png");
  WriteFileAtomic(dir / "trunc.png", bytes.substr(0, bytes.size() / 2));
  msg = ErrorMessage([&] { ReadColorImage(dir / "trunc.png"); });
  EXPECT_NE(msg.find("trunc.png"), std::string::npos) << msg;
  WriteFileAtomic(dir / "text.png", "this is not an image");
  msg = ErrorMessage([&] { ReadColorImage(dir / "text.png", "rgb/000003.png"); });
  EXPECT_NE(msg.find("rgb/000003.png"), std::string::npos) << msg;
  msg = ErrorMessage([&] { WriteImage(dir / "x.unknownext", bgr); });
  EXPECT_NE(msg.find("x.unknownext"), std::string::npos) << msg;
}

TEST(ImageIo, DepthPngRoundTripWithinHalfUnit) {
  const fs::path dir = testing::TempDir("depth");
  const double unit = 1e-4;
  cv::Mat depth(30, 40, CV_32FC1);
  cv::randu(depth, 0.008, 0.3);  // colon depths, metres
  depth.at<float>(0, 0) = 0.0f;
  depth.at<float>(0, 1) = -1.0f;
  depth.at<float>(0, 2) = std::numeric_limits<float>::quiet_NaN();
  depth.at<float>(0, 3) = std::numeric_limits<float>::infinity();
  depth.at<float>(0, 4) = 10.0f;  // 100000 units > 65535: invalid, with a warning
  WriteDepthPng(dir / "d.png", depth, unit);
  const cv::Mat raw = cv::imread((dir / "d.png").string(), cv::IMREAD_UNCHANGED);
  ASSERT_EQ(raw.type(), CV_16UC1);
  const cv::Mat back = ReadDepthPng(dir / "d.png", unit);
  ASSERT_EQ(back.type(), CV_32FC1);
  for (int c = 0; c < 5; ++c) EXPECT_EQ(back.at<float>(0, c), 0.0f) << "column " << c;
  double max_err = 0;
  for (int r = 1; r < depth.rows; ++r) {
    for (int c = 0; c < depth.cols; ++c) {
      max_err = std::max(max_err, std::abs(double(back.at<float>(r, c)) - depth.at<float>(r, c)));
    }
  }
  EXPECT_LE(max_err, unit / 2 * (1 + 1e-3));  // float32 rounding of the stored metres
  EXPECT_GT(max_err, 0.0);                    // it is really quantised
  // Rounds to nearest: 0.00016 m -> 2 units.
  cv::Mat one(1, 1, CV_32FC1, cv::Scalar(0.00016));
  WriteDepthPng(dir / "one.png", one, unit);
  EXPECT_EQ(cv::imread((dir / "one.png").string(), cv::IMREAD_UNCHANGED).at<uint16_t>(0, 0), 2);
}

TEST(ImageIo, DepthPngRejectsWrongType) {
  const fs::path dir = testing::TempDir("depth_bad");
  cv::Mat rgb(8, 8, CV_8UC3, cv::Scalar(1, 2, 3));
  WriteImage(dir / "rgb.png", rgb);
  std::string msg = ErrorMessage([&] { ReadDepthPng(dir / "rgb.png", 1e-4, "depth/000001.png"); });
  EXPECT_NE(msg.find("depth/000001.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("16-bit"), std::string::npos) << msg;
  cv::Mat grey8(8, 8, CV_8UC1, cv::Scalar(1));
  WriteImage(dir / "grey8.png", grey8);
  EXPECT_THROW(ReadDepthPng(dir / "grey8.png", 1e-4), Error);
  EXPECT_THROW(WriteDepthPng(dir / "x.png", rgb, 1e-4), Error);
  EXPECT_THROW(WriteDepthPng(dir / "x.png", cv::Mat(2, 2, CV_32FC1, cv::Scalar(1)), 0.0), Error);
}

}  // namespace
}  // namespace bodyslam::io
