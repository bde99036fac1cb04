// The tube's parametric and implicit descriptions agree, and ray casting lands on the wall.
#include "bodyslam/sim/tube.h"

#include <gtest/gtest.h>

#include <cmath>

#include "bodyslam/core/error.h"
#include "bodyslam/sim/noise.h"
#include "support/test_support.h"

namespace bodyslam::sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

TEST(TubeScene, ParametricPointsLieOnTheImplicitSurface) {
  SynthOptions o;
  o.seed = 4;
  const TubeScene scene(o, 0.3);
  SplitMix64 rng(7);
  for (int i = 0; i < 200; ++i) {
    const double s = rng.Uniform(0.03, 0.27), th = rng.Uniform(-kPi, kPi);
    const Eigen::Vector3d p = scene.Point(s, th, 0.0);
    // Start the closest-point search 5 mm away, as the ray caster's warm start would be.
    const TubeScene::Local l = scene.Locate(p, s + 0.005, 0.0);
    ASSERT_TRUE(l.valid);
    EXPECT_NEAR(l.s, s, 1e-9);
    EXPECT_NEAR(std::remainder(std::atan2(l.sin_th, l.cos_th) - th, 2 * kPi), 0.0, 1e-8);
    EXPECT_NEAR(l.f, 0.0, 1e-9);
    // Inside (towards the centreline) F > 0, outside F < 0.
    const Eigen::Vector3d n = scene.Normal(s, th, 0.0);
    EXPECT_GT(scene.Locate(p + 1e-4 * n, s, 0.0).f, 0.0);
    EXPECT_LT(scene.Locate(p - 1e-4 * n, s, 0.0).f, 0.0);
  }
}

TEST(TubeScene, RadiusStaysInTheConfiguredRange) {
  SynthOptions o;
  o.seed = 2;
  const TubeScene scene(o, 0.5);
  double lo = 1e9, hi = 0;
  for (double s = 0; s <= 0.5; s += 0.0007) {
    const double r = scene.BaseRadius(s);
    lo = std::min(lo, r);
    hi = std::max(hi, r);
  }
  EXPECT_GE(lo, o.radius_min - 1e-12);
  EXPECT_LE(hi, o.radius_max + 1e-12);
  EXPECT_GT(hi - lo, 0.2 * (o.radius_max - o.radius_min));  // it does vary
  EXPECT_NEAR(scene.max_curvature(), o.curvature, 0.05 * o.curvature);
  // Folds and cross-section narrow the lumen below the base radius, but never to zero.
  EXPECT_GT(scene.radius_floor(), 0.5 * o.radius_min * (1 - o.fold_amplitude));
}

TEST(TubeScene, RaysFromTheCentrelineHitTheParametricWall) {
  SynthOptions o;
  o.seed = 9;
  const TubeScene scene(o, 0.3);
  SplitMix64 rng(3);
  for (int i = 0; i < 100; ++i) {
    const double s = rng.Uniform(0.05, 0.25), th = rng.Uniform(-kPi, kPi);
    const Eigen::Vector3d target = scene.Point(s, th, 0.0);
    const Eigen::Vector3d origin = scene.Frame(s).c;
    // In the normal plane the wall is star-shaped around c(s): the first hit is the target.
    // dir is not unit: the ray parameter is then not the distance.
    const Eigen::Vector3d dir = 0.7 * (target - origin).normalized();
    TubeScene::Hit hit;
    ASSERT_TRUE(scene.Intersect(origin, dir, 1e-4, 0.2, s, 0.0, &hit));
    EXPECT_LT((hit.point - target).norm(), 2 * TubeScene::kRootTolerance);
    EXPECT_NEAR(hit.z * dir.norm(), (target - origin).norm(), 2 * TubeScene::kRootTolerance);
    EXPECT_NEAR(hit.s, s, 1e-7);
  }
}

TEST(TubeScene, NormalsPointIntoTheLumenAndAreOrthogonalToTheWall) {
  SynthOptions o;
  const TubeScene scene(o, 0.2);
  for (double s = 0.05; s < 0.15; s += 0.0123) {
    for (double th = -3.0; th < 3.0; th += 0.7) {
      const Eigen::Vector3d p = scene.Point(s, th, 0.0);
      const Eigen::Vector3d n = scene.Normal(s, th, 0.0);
      EXPECT_NEAR(n.norm(), 1.0, 1e-12);
      EXPECT_GT(n.dot(scene.Frame(s).c - p), 0.0);
      const double h = 1e-6;
      const Eigen::Vector3d ts =
          (scene.Point(s + h, th, 0.0) - scene.Point(s - h, th, 0.0)).normalized();
      const Eigen::Vector3d tt =
          (scene.Point(s, th + h, 0.0) - scene.Point(s, th - h, 0.0)).normalized();
      EXPECT_NEAR(n.dot(ts), 0.0, 1e-3);
      EXPECT_NEAR(n.dot(tt), 0.0, 1e-3);
    }
  }
}

TEST(TubeScene, DeformationMovesTheWallOnlyWhenEnabled) {
  SynthOptions rigid;
  const TubeScene a(rigid, 0.2);
  EXPECT_EQ(a.Radius(0.1, 1, 0, 0.0), a.Radius(0.1, 1, 0, 0.37));
  SynthOptions moving;
  moving.deformation_amplitude = 0.1;
  const TubeScene b(moving, 0.2);
  EXPECT_EQ(b.Radius(0.1, 1, 0, 0.0), b.Radius(0.1, 1, 0, moving.deformation_period));
  EXPECT_GT(std::abs(b.Radius(0.1, 1, 0, 0.0) - b.Radius(0.1, 1, 0, 0.25)), 1e-4);
}

TEST(TubeScene, TooTightBendsAreRejectedNamingCurvature) {
  SynthOptions o;
  o.curvature = 40;  // bend radius 25 mm = radius_max
  try {
    TubeScene scene(o, 0.3);
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "curvature");
  }
}

TEST(TubeScene, TextureIsPinkishRedAndVaries) {
  SynthOptions o;
  const TubeScene scene(o, 0.2);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), lo = Eigen::Vector3d::Constant(1),
                  hi = Eigen::Vector3d::Zero();
  int n = 0;
  for (double s = 0.02; s < 0.18; s += 0.0011) {
    for (double th = -3.1; th < 3.1; th += 0.13) {
      const Eigen::Vector3d a = scene.Albedo(s, th);
      mean += a;
      lo = lo.cwiseMin(a);
      hi = hi.cwiseMax(a);
      ++n;
    }
  }
  mean /= n;
  EXPECT_GT(mean.x(), 2.5 * mean.y());  // red dominates green and blue
  EXPECT_GT(mean.x(), 2.5 * mean.z());
  EXPECT_GT(hi.x() - lo.x(), 0.2);  // mottling and vessels
}

}  // namespace
}  // namespace bodyslam::sim
