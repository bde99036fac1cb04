#include "bodyslam/models/posenet/pose_passes.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::models {
namespace {

constexpr int kCrop = 96;
const CropIntrinsics kCamera{36.0, 36.0, 47.5, 47.5};  // the default camera at the 96 crop

// A crop with one Gaussian blob of sigma 3 px centred on pixel (u, v).
std::vector<uint8_t> BlobCrop(double u, double v) {
  std::vector<uint8_t> rgb(kCrop * kCrop * 3);
  for (int y = 0; y < kCrop; ++y)
    for (int x = 0; x < kCrop; ++x) {
      const double r2 = (x - u) * (x - u) + (y - v) * (y - v);
      const auto value = static_cast<uint8_t>(std::lround(20 + 230 * std::exp(-r2 / 18.0)));
      for (int c = 0; c < 3; ++c) rgb[(y * kCrop + x) * 3 + c] = value;
    }
  return rgb;
}

// The ray through the blob's brightness centroid (background 20 removed), in the camera frame.
Eigen::Vector3d BlobRay(const uint8_t* rgb) {
  double sum = 0, su = 0, sv = 0;
  for (int y = 0; y < kCrop; ++y)
    for (int x = 0; x < kCrop; ++x) {
      const double w = std::max(0, rgb[(y * kCrop + x) * 3] - 20);
      sum += w;
      su += w * x;
      sv += w * y;
    }
  return Eigen::Vector3d((su / sum - kCamera.cx) / kCamera.fx, (sv / sum - kCamera.cy) / kCamera.fy,
                         1.0)
      .normalized();
}

// A stand-in for the pose network with a known answer: it reads the rotation that takes the
// blob's ray in cur to its ray in prev (prev_from_cur) with a gain of 0.5, the under-reading
// passes exist for; its translation counts the calls, so the test sees whose it keeps.
class HalfGainReader {
 public:
  std::vector<geometry::Pose3> operator()(const uint8_t* prev, const uint8_t* cur, int count) {
    ++calls_;
    std::vector<geometry::Pose3> poses;
    const size_t bytes = kCrop * kCrop * 3;
    for (int i = 0; i < count; ++i) {
      const Eigen::Quaterniond full =
          Eigen::Quaterniond::FromTwoVectors(BlobRay(cur + i * bytes), BlobRay(prev + i * bytes));
      const Eigen::AngleAxisd turn(full);
      poses.push_back(
          geometry::MakePose(Eigen::AngleAxisd(0.5 * turn.angle(), turn.axis()).toRotationMatrix(),
                             Eigen::Vector3d(0, 0, calls_)));
    }
    return poses;
  }
  int calls() const { return calls_; }

 private:
  int calls_ = 0;
};

TEST(PosePasses, TurnCropMovesAPixelAlongTheRotationsHomography) {
  const std::vector<uint8_t> centre = BlobCrop(kCamera.cx, kCamera.cy);
  const Eigen::Matrix3d turned_from_cam =
      Eigen::AngleAxisd(5 * geometry::kDegToRad, Eigen::Vector3d::UnitY()).toRotationMatrix();
  std::vector<uint8_t> turned(centre.size());
  TurnCrop(centre.data(), kCrop, kCamera, turned_from_cam, turned.data());
  // The blob's ray (the optical axis) seen from the turned camera: turned_from_cam * z.
  const Eigen::Vector3d expected = turned_from_cam * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d got = BlobRay(turned.data());
  EXPECT_LT(std::acos(std::min(1.0, got.dot(expected))), 0.2 * geometry::kDegToRad);
  EXPECT_GT(std::abs(expected.x() / expected.z()) * kCamera.fx, 3.0);  // it did move (3.1 px)
}

TEST(PosePasses, EachPassReadsWhatTheLastLeft) {
  // prev sees the blob at the centre; cur is prev's camera turned by a yaw of 6 deg, so
  // prev_from_cur is that yaw. A reader with gain 0.5 finds 0.5, 0.75, 0.875 of it in 1-3 passes.
  const double yaw = 6 * geometry::kDegToRad;
  const Eigen::Matrix3d prev_from_cur =
      Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const std::vector<uint8_t> prev = BlobCrop(kCamera.cx, kCamera.cy);
  std::vector<uint8_t> cur(prev.size());
  TurnCrop(prev.data(), kCrop, kCamera, prev_from_cur.transpose(), cur.data());
  const double expected[] = {0.5, 0.75, 0.875};
  for (int passes = 1; passes <= 3; ++passes) {
    HalfGainReader reader;
    const auto poses =
        EstimateInPasses(std::ref(reader), prev.data(), cur.data(), 1, kCrop, kCamera, passes);
    ASSERT_EQ(poses.size(), 1u);
    EXPECT_EQ(reader.calls(), passes);
    const Eigen::AngleAxisd got(Eigen::Matrix3d(poses[0].linear()));
    EXPECT_NEAR(got.angle() * got.axis().y(), expected[passes - 1] * yaw, 0.2 * geometry::kDegToRad)
        << passes << " passes";
    EXPECT_NEAR(got.angle() * std::hypot(got.axis().x(), got.axis().z()), 0.0, 1e-3);
    EXPECT_DOUBLE_EQ(poses[0].translation().z(), passes) << "the last pass's translation";
  }
}

TEST(PosePasses, FewerThanOnePassIsAnError) {
  const std::vector<uint8_t> prev = BlobCrop(kCamera.cx, kCamera.cy);
  HalfGainReader reader;
  EXPECT_THROW(EstimateInPasses(std::ref(reader), prev.data(), prev.data(), 1, kCrop, kCamera, 0),
               Error);
}

}  // namespace
}  // namespace bodyslam::models
