// Loop detection on rendered revisits of a textured surface.
#include "bodyslam/slam/graph/loop_detector.h"

#include <gtest/gtest.h>

#include <cstdio>

#include "bodyslam/geometry/rotation.h"
#include "test_scene.h"

namespace bodyslam::slam {
namespace {

using geometry::Pose3;

// Keyframe i on a 6 mm circle in front of the surface, turning slightly.
Pose3 KeyframePose(int i, int n) {
  const double a = 2 * M_PI * i / n;
  return geometry::MakePose(
      geometry::ExpSO3(Eigen::Vector3d(0.03 * std::sin(a), 0.03 * std::cos(a), 0.02 * a)),
      Eigen::Vector3d(0.006 * std::cos(a), 0.006 * std::sin(a), 0.002 * std::sin(a)));
}

TEST(LoopDetector, FindsVerifiedRevisitsWithTheirRelativePose) {
  const io::Intrinsics in = testing::SceneIntrinsics();
  const testing::TexturedSurface surface(7);
  LoopDetectorOptions o;
  o.min_keyframe_gap = 4;
  o.max_candidates = 2;
  LoopDetector detector(o, in);
  constexpr int kFrames = 7;
  int loops_found = 0;
  for (int i = 0; i < kFrames; ++i) {
    const Pose3 world_from_cam = KeyframePose(i, kFrames);
    const testing::SceneView v = surface.Render(world_from_cam, in, 1.0);
    const std::vector<LoopClosure> loops = detector.AddKeyframe(i, v.bgr, v.depth, world_from_cam);
    if (i < o.min_keyframe_gap) {
      EXPECT_TRUE(loops.empty()) << "keyframe " << i << " has no old enough candidate";
      continue;
    }
    // The views overlap: every eligible keyframe is a true revisit.
    EXPECT_FALSE(loops.empty()) << "keyframe " << i;
    EXPECT_LE(static_cast<int>(loops.size()), o.max_candidates);
    for (const LoopClosure& l : loops) {
      ++loops_found;
      EXPECT_EQ(l.new_id, i);
      EXPECT_LE(l.old_id, i - o.min_keyframe_gap);
      const Pose3 truth = geometry::RelativePose(KeyframePose(l.old_id, kFrames), world_from_cam);
      const double t_err = (l.old_from_new.translation() - truth.translation()).norm();
      const double r_err =
          geometry::RotationAngleBetween(l.old_from_new.linear(), truth.linear()) * 180 / M_PI;
      std::printf(
          "[ loop %d -> %d ] %d inliers, translation error %.3f mm of %.2f mm, rotation "
          "error %.3f deg\n",
          l.old_id, l.new_id, l.quality.inliers, t_err * 1e3, truth.translation().norm() * 1e3,
          r_err);
      // ORB keypoints (pyramid levels up to 1.2^5) localise to ~0.5-1 px.
      EXPECT_LT(t_err, 0.5e-3);
      EXPECT_LT(r_err, 0.5);
      EXPECT_GE(l.quality.inliers, o.pnp.min_inliers);
      EXPECT_GT(l.information(0, 0), 0);
    }
  }
  // store_closed: false (default): the keyframes that closed a loop are not stored again.
  EXPECT_EQ(detector.size(), static_cast<size_t>(o.min_keyframe_gap));
  EXPECT_GE(loops_found, 3);
}

TEST(LoopDetector, StoresKeyframesThatClosedALoopOnlyWhenAsked) {
  const io::Intrinsics in = testing::SceneIntrinsics();
  const testing::SceneView a = testing::TexturedSurface(11).Render(Pose3::Identity(), in, 1.0);
  const testing::SceneView b = testing::TexturedSurface(12).Render(Pose3::Identity(), in, 1.0);
  for (const bool store_closed : {false, true}) {
    LoopDetectorOptions o;
    o.min_keyframe_gap = 1;
    o.store_closed = store_closed;
    LoopDetector detector(o, in);
    detector.AddKeyframe(0, a.bgr, a.depth, Pose3::Identity());
    detector.AddKeyframe(1, b.bgr, b.depth, Pose3::Identity());
    // Revisits of place a, five times: each closes a loop (with keyframe 0 at least).
    for (int id = 2; id < 7; ++id) {
      const auto loops = detector.AddKeyframe(id, a.bgr, a.depth, Pose3::Identity());
      ASSERT_FALSE(loops.empty()) << "keyframe " << id;
      for (const LoopClosure& l : loops) {
        EXPECT_EQ(l.new_id, id);
        if (!store_closed) EXPECT_EQ(l.old_id, 0) << "only keyframes 0 and 1 are stored";
      }
    }
    EXPECT_EQ(detector.size(), store_closed ? 7u : 2u);
  }
}

TEST(LoopDetector, NoLoopWithAnUnrelatedPlaceOrWhenDisabled) {
  const io::Intrinsics in = testing::SceneIntrinsics();
  const testing::SceneView a = testing::TexturedSurface(11).Render(Pose3::Identity(), in, 1.0);
  const testing::SceneView b = testing::TexturedSurface(12).Render(Pose3::Identity(), in, 1.0);
  for (const bool enabled : {true, false}) {
    LoopDetectorOptions o;
    o.min_keyframe_gap = 1;
    o.enabled = enabled;
    LoopDetector detector(o, in);
    EXPECT_TRUE(detector.AddKeyframe(0, a.bgr, a.depth, Pose3::Identity()).empty());
    EXPECT_TRUE(detector.AddKeyframe(1, b.bgr, b.depth, Pose3::Identity()).empty());
    if (!enabled) {
      // The same place again, but detection is off.
      EXPECT_TRUE(detector.AddKeyframe(2, a.bgr, a.depth, Pose3::Identity()).empty());
    } else {
      // The same place again: found, with keyframe 0.
      const auto loops = detector.AddKeyframe(2, a.bgr, a.depth, Pose3::Identity());
      ASSERT_EQ(loops.size(), 1u);
      EXPECT_EQ(loops[0].old_id, 0);
      EXPECT_LT(loops[0].old_from_new.translation().norm(), 1e-4);
    }
  }
}

}  // namespace
}  // namespace bodyslam::slam
