#include "bodyslam/slam/graph/keyframes.h"

#include <gtest/gtest.h>

#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::slam {
namespace {

using geometry::Pose3;

TEST(KeyframeSelector, TranslationRotationAndIntervalThresholds) {
  KeyframeOptions o;
  o.min_translation = 0.0049;  // below 5 steps of 1 mm, whatever the rounding
  o.min_rotation_deg = 5;
  o.max_interval = 0;
  KeyframeSelector sel(o);
  // 1 mm per frame along z: a keyframe every 5 frames.
  std::vector<int> kfs;
  for (int i = 0; i < 21; ++i)
    if (sel.Consider(
            i, geometry::MakePose(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 0.001 * i))))
      kfs.push_back(i);
  EXPECT_EQ(kfs, (std::vector<int>{0, 5, 10, 15, 20}));

  // Pure rotation of 2 degrees per frame: a keyframe every 3 frames (6 >= 5 degrees).
  KeyframeSelector rot(o);
  kfs.clear();
  for (int i = 0; i < 10; ++i)
    if (rot.Consider(
            i, geometry::MakePose(geometry::ExpSO3(Eigen::Vector3d(0, 2.0 * i * M_PI / 180, 0)),
                                  Eigen::Vector3d::Zero())))
      kfs.push_back(i);
  EXPECT_EQ(kfs, (std::vector<int>{0, 3, 6, 9}));

  // At rest: only max_interval makes keyframes.
  o.max_interval = 4;
  KeyframeSelector rest(o);
  kfs.clear();
  for (int i = 0; i < 10; ++i)
    if (rest.Consider(i, Pose3::Identity())) kfs.push_back(i);
  EXPECT_EQ(kfs, (std::vector<int>{0, 4, 8}));
  EXPECT_EQ(rest.last_keyframe_frame(), 8);
}

TEST(KeyframeOptions, Check) {
  KeyframeOptions o;
  o.min_translation = 0;
  EXPECT_THROW(KeyframeSelector{o}, ConfigError);
}

}  // namespace
}  // namespace bodyslam::slam
