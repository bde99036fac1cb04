#include "bodyslam/io/video.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/io/sequence.h"
#include "support/test_support.h"

namespace bodyslam::io {
namespace {

namespace fs = std::filesystem;

constexpr int kFrames = 40;
const cv::Size kSize(96, 64);

// Frame i: a smooth gradient with a bright square whose position encodes i (codec-friendly).
cv::Mat TestFrame(int i) {
  cv::Mat f(kSize, CV_8UC3);
  for (int r = 0; r < f.rows; ++r)
    for (int c = 0; c < f.cols; ++c) f.at<cv::Vec3b>(r, c) = cv::Vec3b(c * 2, r * 3, 100);
  cv::rectangle(f, cv::Rect(2 * i, 20, 12, 12), cv::Scalar(255, 255, 255), cv::FILLED);
  return f;
}

fs::path WriteTestVideo(const fs::path& dir, double fps) {
  const fs::path path = dir / "video.mp4";
  VideoWriter writer(path, fps, kSize);
  for (int i = 0; i < kFrames; ++i) writer.Write(TestFrame(i));
  EXPECT_FALSE(fs::exists(path));  // temp name until Close()
  writer.Close();
  EXPECT_TRUE(fs::exists(path));
  return path;
}

double MeanAbsDiff(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat diff;
  cv::absdiff(a, b, diff);
  const cv::Scalar m = cv::mean(diff);
  return (m[0] + m[1] + m[2]) / 3.0;
}

TEST(Video, WriteReadRoundTrip) {
  const fs::path dir = testing::TempDir("video");
  const fs::path path = WriteTestVideo(dir, 25.0);
  VideoReader reader(path);
  EXPECT_EQ(reader.frame_count(), kFrames);
  EXPECT_NEAR(reader.fps(), 25.0, 1e-6);
  EXPECT_EQ(reader.width(), kSize.width);
  EXPECT_EQ(reader.height(), kSize.height);
  std::vector<cv::Mat> sequential;
  for (int i = 0; i < kFrames; ++i) {
    sequential.push_back(reader.Read(i));
    ASSERT_EQ(sequential.back().type(), CV_8UC3);
    EXPECT_LT(MeanAbsDiff(sequential.back(), TestFrame(i)), 6.0) << "frame " << i;
  }
  // Each frame is closer to its own original than to its neighbours' (the order is right).
  for (int i = 1; i + 1 < kFrames; ++i) {
    const double own = MeanAbsDiff(sequential[i], TestFrame(i));
    EXPECT_LT(own, MeanAbsDiff(sequential[i], TestFrame(i - 1))) << "frame " << i;
    EXPECT_LT(own, MeanAbsDiff(sequential[i], TestFrame(i + 1))) << "frame " << i;
  }
  // Seeking backwards and forwards returns the same decoded image as sequential reading.
  for (int k : {17, 3, 39, 0, 25, 26, 5}) {
    const cv::Mat f = reader.Read(k);
    EXPECT_LT(MeanAbsDiff(f, sequential[k]), 0.5) << "seek to frame " << k;
  }
  try {
    reader.Read(kFrames);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("video.mp4"), std::string::npos) << e.what();
  }
}

TEST(Video, MissingOrCorruptFileIsAnError) {
  const fs::path dir = testing::TempDir("video_bad");
  EXPECT_THROW(VideoReader(dir / "missing.mp4"), Error);
  WriteFileAtomic(dir / "junk.mp4", std::string(4096, 'x'));
  try {
    VideoReader reader(dir / "junk.mp4");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.mp4"), std::string::npos) << e.what();
  }
}

TEST(Video, TruncatedVideoReportsDecodableFrames) {
  const fs::path dir = testing::TempDir("video_trunc");
  const fs::path path = WriteTestVideo(dir, 30.0);
  // mp4 keeps its index (moov) at the end; cutting the file makes it unreadable or shorter,
  // but never a reader that claims frames it cannot decode.
  const std::string bytes = ReadFileToString(path);
  WriteFileAtomic(dir / "cut.mp4", bytes.substr(0, bytes.size() * 2 / 3));
  try {
    VideoReader reader(dir / "cut.mp4");
    for (int i = 0; i < reader.frame_count(); ++i) EXPECT_FALSE(reader.Read(i).empty());
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cut.mp4"), std::string::npos) << e.what();
  }
}

TEST(Video, WriterRejectsWrongFrameAndDropsTempWithoutClose) {
  const fs::path dir = testing::TempDir("video_writer");
  {
    VideoWriter writer(dir / "v.mp4", 30.0, kSize);
    writer.Write(TestFrame(0));
    EXPECT_THROW(writer.Write(cv::Mat(10, 10, CV_8UC3)), Error);
  }
  EXPECT_FALSE(fs::exists(dir / "v.mp4"));
  EXPECT_TRUE(fs::is_empty(dir)) << "temporary file left behind";
}

TEST(Video, SequenceFromVideoWithIntrinsicsBeside) {
  const fs::path dir = testing::TempDir("video_seq");
  const fs::path path = WriteTestVideo(dir, 20.0);
  Intrinsics intr;
  intr.width = kSize.width;
  intr.height = kSize.height;
  intr.fx = intr.fy = 50;
  intr.cx = 47.5;
  intr.cy = 31.5;
  // No intrinsics yet: an error naming the video.
  try {
    Sequence::Open(path);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("video.mp4"), std::string::npos) << e.what();
  }
  WriteIntrinsics(dir / "video.mp4.intrinsics.yaml", intr);
  const Sequence seq = Sequence::Open(path);
  EXPECT_TRUE(seq.is_video());
  ASSERT_EQ(seq.size(), static_cast<size_t>(kFrames));
  EXPECT_NEAR(seq.Timestamp(10), 10 / 20.0, 1e-9);  // the video's fps
  EXPECT_EQ(seq.FrameName(9), "video.mp4#9");
  EXPECT_LT(MeanAbsDiff(seq.Rgb(12), TestFrame(12)), 6.0);
  // Explicit intrinsics with the wrong size: an error naming the video.
  intr.width = 100;
  WriteIntrinsics(dir / "other.yaml", intr);
  try {
    Sequence::Open(path, dir / "other.yaml");
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("video.mp4"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bodyslam::io
