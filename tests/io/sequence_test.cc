#include "bodyslam/io/sequence.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/io/image_io.h"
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

Intrinsics TestIntrinsics() {
  Intrinsics intr;
  intr.width = 32;
  intr.height = 24;
  intr.fx = 18.25;
  intr.fy = 18.5;
  intr.cx = 15.5;
  intr.cy = 11.5;
  intr.depth_unit_m = 1e-4;
  intr.fps = 25.0;
  return intr;
}

// Writes a small sequence with known content; frame i has all pixels = (i, 2i, 3i).
void WriteTestSequence(const fs::path& dir, int n, bool depth, bool poses) {
  const Intrinsics intr = TestIntrinsics();
  SequenceWriter writer(dir, intr);
  for (int i = 0; i < n; ++i) {
    const cv::Mat bgr(intr.height, intr.width, CV_8UC3, cv::Scalar(i, 2 * i, 3 * i));
    const cv::Mat d =
        depth ? cv::Mat(intr.height, intr.width, CV_32FC1, cv::Scalar(0.01 * (i + 1))) : cv::Mat();
    std::optional<geometry::Pose3> pose;
    if (poses) {
      pose = geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(0, 0.01 * i, 0)),
                                Eigen::Vector3d(0.001 * i, 0, 0.002 * i));
    }
    writer.Add(bgr, d, 100.0 + 0.04 * i, pose);
  }
  writer.Finish();
}

TEST(Intrinsics, RoundTrip) {
  const fs::path dir = testing::TempDir("intr");
  Intrinsics intr = TestIntrinsics();
  intr.distortion = {0.1, -0.02, 0.001, 0.002, 0.0005};
  intr.num_frames = 17;
  intr.fx = 180.123456789012345;
  WriteIntrinsics(dir / "intrinsics.yaml", intr);
  const Intrinsics back = ReadIntrinsics(dir / "intrinsics.yaml");
  EXPECT_EQ(back.width, intr.width);
  EXPECT_EQ(back.height, intr.height);
  EXPECT_EQ(back.fx, intr.fx);
  EXPECT_EQ(back.fy, intr.fy);
  EXPECT_EQ(back.cx, intr.cx);
  EXPECT_EQ(back.cy, intr.cy);
  EXPECT_EQ(back.depth_unit_m, intr.depth_unit_m);
  EXPECT_EQ(back.distortion, intr.distortion);
  EXPECT_EQ(back.fps, intr.fps);
  EXPECT_EQ(back.num_frames, 17);
  EXPECT_EQ(back.K()(0, 2), intr.cx);
  EXPECT_EQ(back.K()(1, 1), intr.fy);
}

TEST(Intrinsics, DefaultsAndExtraKeyWarning) {
  const fs::path dir = testing::TempDir("intr_extra");
  WriteFileAtomic(dir / "intrinsics.yaml",
                  "width: 320\nheight: 256\nfx: 180\nfy: 180\ncx: 159.5\ncy: 127.5\n"
                  "camera_model: pinhole\n");
  log::OpenFile(dir / "log.txt");
  const Intrinsics intr = ReadIntrinsics(dir / "intrinsics.yaml");
  log::CloseFile();
  EXPECT_EQ(intr.width, 320);
  EXPECT_EQ(intr.depth_unit_m, 1e-4);
  EXPECT_EQ(intr.fps, 30.0);
  EXPECT_EQ(intr.num_frames, -1);
  EXPECT_TRUE(intr.distortion.empty());
  const std::string log_text = ReadFileToString(dir / "log.txt");
  EXPECT_NE(log_text.find("camera_model"), std::string::npos) << log_text;
  EXPECT_NE(log_text.find("intrinsics.yaml:7"), std::string::npos) << log_text;
}

TEST(Intrinsics, MissingOrInvalidValuesNameFileAndKey) {
  const fs::path dir = testing::TempDir("intr_bad");
  const fs::path p = dir / "intrinsics.yaml";
  WriteFileAtomic(p, "width: 320\nheight: 256\nfx: 180\nfy: 180\ncx: 159.5\n");
  std::string msg = ErrorMessage([&] { ReadIntrinsics(p); });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
  EXPECT_NE(msg.find("'cy'"), std::string::npos) << msg;
  WriteFileAtomic(p, "width: 320\nheight: 256\nfx: abc\nfy: 180\ncx: 159.5\ncy: 1\n");
  msg = ErrorMessage([&] { ReadIntrinsics(p); });
  EXPECT_NE(msg.find(p.string() + ":3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'fx'"), std::string::npos) << msg;
  WriteFileAtomic(p, "width: 320\nheight: -4\nfx: 1\nfy: 180\ncx: 159.5\ncy: 1\n");
  msg = ErrorMessage([&] { ReadIntrinsics(p); });
  EXPECT_NE(msg.find("'height'"), std::string::npos) << msg;
  WriteFileAtomic(p,
                  "width: 320\nheight: 4\nfx: 1\nfy: 180\ncx: 159.5\ncy: 1\ndistortion: [1, 2]\n");
  msg = ErrorMessage([&] { ReadIntrinsics(p); });
  EXPECT_NE(msg.find("'distortion'"), std::string::npos) << msg;
  WriteFileAtomic(p, "width: [320\n");
  msg = ErrorMessage([&] { ReadIntrinsics(p); });
  EXPECT_NE(msg.find(p.string()), std::string::npos) << msg;
}

TEST(Sequence, WriteOpenRoundTrip) {
  const fs::path dir = testing::TempDir("seq");
  WriteTestSequence(dir, 5, /*depth=*/true, /*poses=*/true);
  EXPECT_TRUE(fs::exists(dir / "rgb" / "000004.png"));
  EXPECT_TRUE(fs::exists(dir / "depth" / "000004.png"));
  const Sequence seq = Sequence::Open(dir);
  ASSERT_EQ(seq.size(), 5u);
  EXPECT_EQ(seq.intrinsics().num_frames, 5);
  EXPECT_EQ(seq.intrinsics().fx, 18.25);
  EXPECT_FALSE(seq.is_video());
  ASSERT_TRUE(seq.has_depth());
  ASSERT_TRUE(seq.has_groundtruth());
  for (size_t i = 0; i < seq.size(); ++i) {
    const cv::Mat rgb = seq.Rgb(i);
    ASSERT_EQ(rgb.type(), CV_8UC3);
    EXPECT_EQ(rgb.at<cv::Vec3b>(3, 4), cv::Vec3b(i, 2 * i, 3 * i));
    const cv::Mat depth = seq.Depth(i);
    ASSERT_EQ(depth.type(), CV_32FC1);
    EXPECT_NEAR(depth.at<float>(5, 6), 0.01 * (i + 1), 0.5e-4 + 1e-7);
    EXPECT_DOUBLE_EQ(seq.Timestamp(i), 100.0 + 0.04 * i);
    EXPECT_NEAR(seq.groundtruth()[i].world_from_cam.translation().z(), 0.002 * i, 1e-15);
  }
  EXPECT_EQ(seq.FrameName(3), "rgb/000003.png");
}

TEST(Sequence, TimestampsFromFpsWithoutGroundtruth) {
  const fs::path dir = testing::TempDir("seq_nogt");
  WriteTestSequence(dir, 3, /*depth=*/false, /*poses=*/false);
  EXPECT_FALSE(fs::exists(dir / "groundtruth.txt"));
  const Sequence seq = Sequence::Open(dir);
  EXPECT_FALSE(seq.has_depth());
  EXPECT_FALSE(seq.has_groundtruth());
  EXPECT_DOUBLE_EQ(seq.Timestamp(2), 2.0 / 25.0);
  EXPECT_THROW(seq.Depth(0), Error);
}

TEST(Sequence, IncompleteFolderAndCountMismatch) {
  const fs::path dir = testing::TempDir("seq_incomplete");
  {
    SequenceWriter writer(dir, TestIntrinsics());
    writer.Add(cv::Mat(24, 32, CV_8UC3, cv::Scalar(0)), cv::Mat(), 0.0, std::nullopt);
    // No Finish(): no intrinsics.yaml, the folder is visibly incomplete.
  }
  std::string msg = ErrorMessage([&] { Sequence::Open(dir); });
  EXPECT_NE(msg.find("intrinsics.yaml"), std::string::npos) << msg;

  const fs::path dir2 = testing::TempDir("seq_mismatch");
  WriteTestSequence(dir2, 3, false, true);
  WriteFileAtomic(dir2 / "groundtruth.txt", "0 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n");
  msg = ErrorMessage([&] { Sequence::Open(dir2); });
  EXPECT_NE(msg.find("groundtruth.txt"), std::string::npos) << msg;
  EXPECT_NE(msg.find("2 poses"), std::string::npos) << msg;
}

TEST(Sequence, RewritingRemovesStaleFrames) {
  const fs::path dir = testing::TempDir("seq_rewrite");
  WriteTestSequence(dir, 5, true, true);
  WriteTestSequence(dir, 2, true, true);
  const Sequence seq = Sequence::Open(dir);
  EXPECT_EQ(seq.size(), 2u);
}

TEST(Sequence, FrameSizeMismatchNamesTheFrame) {
  const fs::path dir = testing::TempDir("seq_size");
  WriteTestSequence(dir, 4, false, false);
  WriteImage(dir / "rgb" / "000002.png", cv::Mat(20, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
  const Sequence seq = Sequence::Open(dir);
  EXPECT_NO_THROW(seq.Rgb(1));
  const std::string msg = ErrorMessage([&] { seq.Rgb(2); });
  EXPECT_NE(msg.find("rgb/000002.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("32x20"), std::string::npos) << msg;
}

TEST(Sequence, CorruptFrameNamesTheFrame) {
  const fs::path dir = testing::TempDir("seq_corrupt");
  WriteTestSequence(dir, 3, true, false);
  const std::string bytes = ReadFileToString(dir / "rgb" / "000001.png");
  WriteFileAtomic(dir / "rgb" / "000001.png", bytes.substr(0, bytes.size() / 2));
  WriteFileAtomic(dir / "depth" / "000002.png", "garbage");
  const Sequence seq = Sequence::Open(dir);
  std::string msg = ErrorMessage([&] { seq.Rgb(1); });
  EXPECT_NE(msg.find("rgb/000001.png"), std::string::npos) << msg;
  msg = ErrorMessage([&] { seq.Depth(2); });
  EXPECT_NE(msg.find("depth/000002.png"), std::string::npos) << msg;
}

TEST(Sequence, AcceptsOtherImageExtensionsOrderedByName) {
  const fs::path dir = testing::TempDir("seq_jpg");
  EnsureDirectory(dir / "rgb");
  WriteIntrinsics(dir / "intrinsics.yaml", TestIntrinsics());
  // Written out of order; frames are ordered by file name. JPEG is lossy: use flat colours.
  WriteImage(dir / "rgb" / "b.jpg", cv::Mat(24, 32, CV_8UC3, cv::Scalar(200, 200, 200)));
  WriteImage(dir / "rgb" / "a.bmp", cv::Mat(24, 32, CV_8UC3, cv::Scalar(10, 10, 10)));
  WriteFileAtomic(dir / "rgb" / "notes.txt", "not a frame");
  const Sequence seq = Sequence::Open(dir);
  ASSERT_EQ(seq.size(), 2u);
  EXPECT_EQ(seq.FrameName(0), "rgb/a.bmp");
  EXPECT_EQ(seq.Rgb(0).at<cv::Vec3b>(0, 0), cv::Vec3b(10, 10, 10));
  EXPECT_NEAR(seq.Rgb(1).at<cv::Vec3b>(0, 0)[0], 200, 2);
}

}  // namespace
}  // namespace bodyslam::io
