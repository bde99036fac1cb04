#include "bodyslam/geometry/rotation.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "support/test_support.h"

namespace bodyslam::geometry {
namespace {

Eigen::Quaterniond RandomQuaternion(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Quaterniond(n(rng), n(rng), n(rng), n(rng)).normalized();
}

Eigen::Vector3d RandomAxis(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

void ExpectRotation(const Eigen::Matrix3d& R, double tol = 1e-12) {
  EXPECT_LT((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), tol);
  EXPECT_NEAR(R.determinant(), 1.0, tol);
}

TEST(Rotation, QuaternionOrdersAreNamed) {
  const Eigen::Quaterniond a = QuaternionFromWxyz(0.1, 0.2, 0.3, 0.4);
  const Eigen::Quaterniond b = QuaternionFromXyzw(0.2, 0.3, 0.4, 0.1);
  EXPECT_EQ(a.w(), 0.1);
  EXPECT_EQ(a.x(), 0.2);
  EXPECT_EQ(a.z(), 0.4);
  EXPECT_TRUE(a.coeffs().isApprox(b.coeffs()));
  EXPECT_EQ(QuaternionToWxyz(a), Eigen::Vector4d(0.1, 0.2, 0.3, 0.4));
  EXPECT_EQ(QuaternionToXyzw(a), Eigen::Vector4d(0.2, 0.3, 0.4, 0.1));
  // 90 degrees about z, w-first: (cos 45, 0, 0, sin 45) maps x to y.
  const double h = std::sqrt(0.5);
  const Eigen::Matrix3d Rz = QuaternionFromWxyz(h, 0, 0, h).toRotationMatrix();
  EXPECT_TRUE((Rz * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-15));
}

TEST(Rotation, QuaternionRotationQuaternionRoundTrip) {
  std::mt19937 rng(1);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Quaterniond q = CanonicalQuaternion(RandomQuaternion(rng));
    const Eigen::Matrix3d R = q.toRotationMatrix();
    ExpectRotation(R);
    const Eigen::Quaterniond back = CanonicalQuaternion(Eigen::Quaterniond(R));
    EXPECT_LT((back.coeffs() - q.coeffs()).norm(), 1e-12) << "sample " << i;
    EXPECT_GE(back.w(), 0.0);
  }
}

TEST(Rotation, CanonicalQuaternionPicksNonNegativeW) {
  const Eigen::Quaterniond q = CanonicalQuaternion(QuaternionFromWxyz(-0.5, 0.5, -0.5, 0.5));
  EXPECT_EQ(QuaternionToWxyz(q), Eigen::Vector4d(0.5, -0.5, 0.5, -0.5));
  // w = 0: the first non-zero of x, y, z decides.
  const Eigen::Quaterniond p = CanonicalQuaternion(QuaternionFromWxyz(0, 0, -1, 0));
  EXPECT_EQ(QuaternionToWxyz(p), Eigen::Vector4d(0, 0, 1, 0));
}

TEST(Rotation, ExpLogRoundTripGeneric) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> angle(0.0, M_PI - 1e-3);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d w = RandomAxis(rng) * angle(rng);
    const Eigen::Matrix3d R = ExpSO3(w);
    ExpectRotation(R);
    EXPECT_TRUE(R.isApprox(Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix(), 1e-12));
    EXPECT_LT((LogSO3(R) - w).norm(), 1e-10) << "sample " << i;
    EXPECT_NEAR(RotationAngle(R), w.norm(), 1e-10);
  }
}

TEST(Rotation, ExpLogNearZero) {
  std::mt19937 rng(3);
  for (double theta : {0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-5, 1e-4, 2e-4, 1e-3}) {
    const Eigen::Vector3d w = RandomAxis(rng) * theta;
    const Eigen::Matrix3d R = ExpSO3(w);
    ExpectRotation(R, 1e-14);
    // Relative accuracy of the rotation vector, not just absolute.
    EXPECT_LE((LogSO3(R) - w).norm(), 1e-9 * theta + 1e-300) << "theta " << theta;
    EXPECT_NEAR(RotationAngle(R), theta, 1e-9 * theta + 1e-300) << "theta " << theta;
  }
  EXPECT_EQ(LogSO3(Eigen::Matrix3d::Identity()), Eigen::Vector3d::Zero());
  EXPECT_EQ(RotationAngle(Eigen::Matrix3d::Identity()), 0.0);
}

TEST(Rotation, ExpLogNearPi) {
  std::mt19937 rng(4);
  for (double eps : {0.0, 1e-12, 1e-9, 1e-6, 1e-3}) {
    for (int k = 0; k < 20; ++k) {
      const Eigen::Vector3d axis = RandomAxis(rng);
      const double theta = M_PI - eps;
      const Eigen::Matrix3d R = ExpSO3(axis * theta);
      ExpectRotation(R);
      const Eigen::Vector3d w = LogSO3(R);
      EXPECT_NEAR(w.norm(), theta, 1e-9) << "eps " << eps;
      // At exactly pi the axis sign is ambiguous: R(w) == R(-w). Compare rotations.
      EXPECT_LT((ExpSO3(w) - R).norm(), 1e-9) << "eps " << eps;
      if (eps > 1e-7) {
        EXPECT_LT((w - axis * theta).norm(), 1e-6) << "eps " << eps;
      }
      EXPECT_NEAR(RotationAngle(R), theta, 1e-9) << "eps " << eps;
    }
  }
}

TEST(Rotation, RotationAngleMatchesArccosForm) {
  // evo's older definition: arccos(clamp((tr - 1) / 2)). Ours agrees away from 0 and pi.
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> angle(1e-3, M_PI - 1e-3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d R = ExpSO3(RandomAxis(rng) * angle(rng));
    const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
    EXPECT_NEAR(RotationAngle(R), std::acos(c), 1e-10);
  }
  EXPECT_NEAR(
      RotationAngleBetween(ExpSO3(Eigen::Vector3d(0, 0, 0.3)), ExpSO3(Eigen::Vector3d(0, 0, 0.5))),
      0.2, 1e-14);
}

TEST(Rotation, ProjectToSO3OfNoisyRotation) {
  std::mt19937 rng(6);
  std::normal_distribution<double> noise(0.0, 1e-3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::Matrix3d R = RandomQuaternion(rng).toRotationMatrix();
    Eigen::Matrix3d noisy = R;
    for (int k = 0; k < 9; ++k) noisy.data()[k] += noise(rng);
    const Eigen::Matrix3d P = ProjectToSO3(noisy);
    ExpectRotation(P);
    // Closer to the noisy matrix than the truth is (it is the nearest rotation), and near R.
    EXPECT_LE((P - noisy).norm(), (R - noisy).norm() + 1e-15);
    EXPECT_LT(RotationAngleBetween(P, R), 1e-2);
  }
  // A rotation is its own projection; a reflection becomes a proper rotation.
  const Eigen::Matrix3d R = ExpSO3(Eigen::Vector3d(0.3, -0.2, 0.1));
  EXPECT_LT((ProjectToSO3(R) - R).norm(), 1e-14);
  Eigen::Matrix3d reflection = Eigen::Matrix3d::Identity();
  reflection(2, 2) = -1;
  ExpectRotation(ProjectToSO3(reflection));
  ExpectRotation(ProjectToSO3(2.5 * R));
  EXPECT_LT((ProjectToSO3(2.5 * R) - R).norm(), 1e-14);
}

TEST(Rotation, SkewIsCrossProduct) {
  const Eigen::Vector3d a(1, -2, 3), b(0.5, 4, -1);
  EXPECT_TRUE((Skew(a) * b).isApprox(a.cross(b)));
}

}  // namespace
}  // namespace bodyslam::geometry
