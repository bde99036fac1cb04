#include "bodyslam/slam/map/preview.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

#include "bodyslam/slam/map/tsdf_volume.h"
#include "support/test_support.h"

namespace bodyslam::slam {
namespace {

TEST(RenderPreview, ShadesASphereInTheMiddleOfTheImage) {
  TsdfVolume volume;
  const Eigen::Vector3d c(0.01, 0.02, 0.05);
  volume.IntegrateSdf([&](const Eigen::Vector3d& p) { return (p - c).norm() - 0.01; },
                      Eigen::AlignedBox3d(c.array() - 0.02, c.array() + 0.02), 1.0f,
                      Eigen::Vector3f(220, 120, 100));
  const io::Mesh mesh = volume.ExtractMesh();
  PreviewOptions o;
  o.width = 200;
  o.height = 160;
  const cv::Mat image = RenderPreview(mesh, o);
  ASSERT_EQ(image.type(), CV_8UC3);
  ASSERT_EQ(image.size(), cv::Size(200, 160));
  cv::imwrite((bodyslam::testing::TempDir("preview") / "sphere.png").string(), image);
  // The sphere fills a disc of diameter ~ 0.9 * 160 px in the centre; corners stay background.
  const cv::Vec3b bg(40, 40, 40);
  EXPECT_EQ(image.at<cv::Vec3b>(2, 2), bg);
  EXPECT_EQ(image.at<cv::Vec3b>(157, 197), bg);
  const cv::Vec3b centre = image.at<cv::Vec3b>(80, 100), rim = image.at<cv::Vec3b>(80, 100 - 68);
  EXPECT_NE(centre, bg);
  EXPECT_NE(rim, bg);
  // Head light: brightest facing the viewer, darker towards the rim; colour keeps red > blue.
  EXPECT_GT(centre[2], rim[2] + 40);
  EXPECT_GT(centre[2], centre[0]);
  EXPECT_NEAR(centre[2], 220, 8);
  int covered = 0;
  for (int y = 0; y < image.rows; ++y)
    for (int x = 0; x < image.cols; ++x) covered += image.at<cv::Vec3b>(y, x) != bg;
  const double disc = M_PI * 0.25 * 0.9 * 160 * 0.9 * 160;
  EXPECT_NEAR(covered / disc, 1.0, 0.06);
  // An empty mesh gives the background.
  EXPECT_EQ(cv::countNonZero(RenderPreview(io::Mesh{}, o).reshape(1) != 40), 0);
}

}  // namespace
}  // namespace bodyslam::slam
