#include "bodyslam/geometry/umeyama.h"

#include <gtest/gtest.h>

#include <random>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::geometry {
namespace {

Eigen::Matrix3Xd RandomPoints(std::mt19937& rng, int n, double spread) {
  std::normal_distribution<double> d(0.0, spread);
  Eigen::Matrix3Xd pts(3, n);
  for (int i = 0; i < n; ++i) pts.col(i) = Eigen::Vector3d(d(rng), d(rng), d(rng));
  return pts;
}

Eigen::Matrix3Xd Transform(const Sim3& s, const Eigen::Matrix3Xd& pts) {
  Eigen::Matrix3Xd out(3, pts.cols());
  for (Eigen::Index i = 0; i < pts.cols(); ++i) out.col(i) = s.Apply(pts.col(i));
  return out;
}

Sim3 KnownSim3() {
  Sim3 s;
  s.scale = 0.37;
  s.rotation = ExpSO3(Eigen::Vector3d(0.4, -1.1, 2.0));
  s.translation = Eigen::Vector3d(0.05, -0.3, 1.2);
  return s;
}

TEST(Umeyama, RecoversExactSim3) {
  std::mt19937 rng(20);
  const Sim3 truth = KnownSim3();
  const Eigen::Matrix3Xd src = RandomPoints(rng, 50, 1.0);
  const Sim3 est = Umeyama(src, Transform(truth, src), /*with_scale=*/true);
  EXPECT_NEAR(est.scale, truth.scale, 1e-12);
  EXPECT_LT((est.rotation - truth.rotation).norm(), 1e-12);
  EXPECT_LT((est.translation - truth.translation).norm(), 1e-12);
}

TEST(Umeyama, RecoversSim3FromNoisyPoints) {
  std::mt19937 rng(21);
  const Sim3 truth = KnownSim3();
  const Eigen::Matrix3Xd src = RandomPoints(rng, 2000, 1.0);
  Eigen::Matrix3Xd dst = Transform(truth, src);
  dst += RandomPoints(rng, 2000, 0.01);  // 1 cm noise on ~37 cm spread
  const Sim3 est = Umeyama(src, dst, true);
  EXPECT_NEAR(est.scale, truth.scale, 2e-3);
  EXPECT_LT(RotationAngleBetween(est.rotation, truth.rotation), 3e-3);
  EXPECT_LT((est.translation - truth.translation).norm(), 3e-3);
  EXPECT_NEAR(est.rotation.determinant(), 1.0, 1e-12);
}

TEST(Umeyama, Se3ModeHasUnitScale) {
  std::mt19937 rng(22);
  Sim3 truth = KnownSim3();
  truth.scale = 1.0;
  const Eigen::Matrix3Xd src = RandomPoints(rng, 100, 2.0);
  Eigen::Matrix3Xd dst = Transform(truth, src) + RandomPoints(rng, 100, 1e-3);
  const Sim3 est = Umeyama(src, dst, /*with_scale=*/false);
  EXPECT_EQ(est.scale, 1.0);
  EXPECT_LT(RotationAngleBetween(est.rotation, truth.rotation), 1e-3);
  EXPECT_LT((est.translation - truth.translation).norm(), 1e-3);
  // With data at a different scale, se3 mode still reports scale 1 while sim3 finds it.
  Sim3 scaled = truth;
  scaled.scale = 3.0;
  const Eigen::Matrix3Xd dst3 = Transform(scaled, src);
  EXPECT_EQ(Umeyama(src, dst3, false).scale, 1.0);
  EXPECT_NEAR(Umeyama(src, dst3, true).scale, 3.0, 1e-12);
}

TEST(Umeyama, HandlesReflectionCase) {
  // A planar configuration whose covariance SVD comes out with det(U) det(V) < 0 for some
  // rotations; the result must still be a proper rotation that fits exactly.
  std::mt19937 rng(23);
  Eigen::Matrix3Xd src = RandomPoints(rng, 30, 1.0);
  src.row(2).setZero();
  for (double angle : {0.5, 1.5, 3.0}) {
    Sim3 truth;
    truth.rotation = ExpSO3(Eigen::Vector3d(angle, 0.2, -0.7).normalized() * angle);
    truth.translation = Eigen::Vector3d(1, 2, 3);
    const Sim3 est = Umeyama(src, Transform(truth, src), true);
    EXPECT_NEAR(est.rotation.determinant(), 1.0, 1e-12);
    EXPECT_LT((est.rotation - truth.rotation).norm(), 1e-9);
    EXPECT_NEAR(est.scale, 1.0, 1e-12);
  }
}

TEST(Umeyama, ThrowsOnDegenerateInput) {
  std::mt19937 rng(24);
  const Eigen::Matrix3Xd two = RandomPoints(rng, 2, 1.0);
  EXPECT_THROW(Umeyama(two, two, true), Error);
  const Eigen::Matrix3Xd a = RandomPoints(rng, 5, 1.0);
  const Eigen::Matrix3Xd b = RandomPoints(rng, 6, 1.0);
  EXPECT_THROW(Umeyama(a, b, true), Error);
  // All points equal: zero variance.
  Eigen::Matrix3Xd same(3, 10);
  same.colwise() = Eigen::Vector3d(1.5, -2, 0.25);
  try {
    Umeyama(same, a.leftCols(1).replicate(1, 10), true);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("zero variance"), std::string::npos) << e.what();
  }
  // Collinear points: rotation about the line is undetermined.
  Eigen::Matrix3Xd line(3, 10);
  for (int i = 0; i < 10; ++i) line.col(i) = Eigen::Vector3d(1, 2, 3) * i;
  try {
    Umeyama(line, line, true);
    FAIL() << "expected an Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("degenerate"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace bodyslam::geometry
