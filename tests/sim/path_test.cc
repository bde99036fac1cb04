// SynthOptions::path: the back-and-forth flight revisits the places of its first half.
#include <gtest/gtest.h>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/sim/render.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/sim/tube.h"

namespace bodyslam::sim {
namespace {

TEST(SynthPath, BackAndForthRevisitsTheFirstHalfAndEndsWhereItStarted) {
  SynthOptions forward;
  forward.frames = 41;
  forward.seed = 4;
  SynthOptions back = forward;
  back.path = SynthPath::kBackAndForth;
  const TubeScene scene(forward, 0.3);
  const std::vector<CameraState> f = MakeTrajectory(scene, forward);
  const std::vector<CameraState> b = MakeTrajectory(scene, back);
  ASSERT_EQ(b.size(), 41u);
  const int n = back.frames;
  for (int k = 0; k < n; ++k) {
    // The first half is the forward flight, frame by frame (the same poses, bit for bit).
    if (k <= (n - 1) / 2) {
      EXPECT_EQ(b[k].s, f[k].s) << k;
      EXPECT_TRUE(b[k].scene_from_cam.matrix() == f[k].scene_from_cam.matrix()) << k;
    }
    // Frame k and frame n - 1 - k are taken at the same place; the wobble follows the frame
    // index, so the views differ by a few degrees, not the positions.
    EXPECT_EQ(b[k].s, b[n - 1 - k].s) << k;
    EXPECT_LT(
        (b[k].scene_from_cam.translation() - b[n - 1 - k].scene_from_cam.translation()).norm(),
        1e-12)
        << k;
    EXPECT_LT(geometry::RotationDistance(b[k].scene_from_cam, b[n - 1 - k].scene_from_cam),
              2 * 2 * forward.wobble_deg * M_PI / 180)
        << k;
  }
  EXPECT_LT((b.back().scene_from_cam.translation() - b.front().scene_from_cam.translation()).norm(),
            1e-12);
  // It does turn around: the farthest point is half the forward flight away.
  const double out =
      (b[(n - 1) / 2].scene_from_cam.translation() - b.front().scene_from_cam.translation()).norm();
  EXPECT_GT(out, 0.8 * forward.speed * (n - 1) / 2);
}

TEST(SynthPath, IsAChoiceNamingItsKey) {
  const auto o = LoadOptions<SynthOptions>(ConfigSource::FromString("path: back_and_forth\n"));
  EXPECT_EQ(o.path, SynthPath::kBackAndForth);
  EXPECT_EQ(SynthOptions{}.path, SynthPath::kForward);
  try {
    LoadOptions<SynthOptions>(ConfigSource::FromString("path: circle\n"));
    FAIL() << "expected a ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("path"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bodyslam::sim
