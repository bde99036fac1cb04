// Rotation fusion (F9) on synthetic rotations with known noise.
#include "bodyslam/slam/filter/rotation_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"

namespace bodyslam::slam {
namespace {

constexpr double kDeg = M_PI / 180.0;

Eigen::Matrix3d Perturbed(const Eigen::Matrix3d& R, double sigma_rad, std::mt19937& rng) {
  std::normal_distribution<double> g(0, sigma_rad);
  return geometry::ExpSO3(Eigen::Vector3d(g(rng), g(rng), g(rng))) * R;
}

// Per-axis noise 1.5 deg (network) and 0.5 deg (measurement, nominal quality): the fused error
// must beat both, and match the Kalman prediction sigma^2 = s_n^2 s_m^2 / (s_n^2 + s_m^2).
TEST(FuseRotation, BeatsEitherInputWithKnownNoise) {
  UkfOptions o;
  o.rotation = "fused";
  o.rotation_sigma_deg = 1.5;
  o.measurement_rotation_sigma_deg = 0.5;
  std::mt19937 rng(3);
  double se_net = 0, se_meas = 0, se_fused = 0;
  constexpr int kN = 4000;
  for (int i = 0; i < kN; ++i) {
    const Eigen::Matrix3d truth =
        geometry::ExpSO3(Eigen::Vector3d(0.03 * std::sin(i), 0.02 * std::cos(0.3 * i), 0.01));
    const Eigen::Matrix3d Rn = Perturbed(truth, o.rotation_sigma_deg * kDeg, rng);
    const Eigen::Matrix3d Rm = Perturbed(truth, o.measurement_rotation_sigma_deg * kDeg, rng);
    // 100 inliers at 1 px: the nominal quality (factor 1).
    const RotationFusionResult r = FuseRotation(o, Rn, &Rm, 100, 1.0);
    se_net += std::pow(geometry::RotationAngleBetween(Rn, truth), 2);
    se_meas += std::pow(geometry::RotationAngleBetween(Rm, truth), 2);
    se_fused += std::pow(geometry::RotationAngleBetween(r.R, truth), 2);
    EXPECT_NEAR(r.gain, 0.9, 1e-12);  // 1.5^2 / (1.5^2 + 0.5^2)
  }
  const double rms_net = std::sqrt(se_net / kN) / kDeg, rms_meas = std::sqrt(se_meas / kN) / kDeg,
               rms_fused = std::sqrt(se_fused / kN) / kDeg;
  std::printf("[rotation fusion] rms angle error: network %.3f deg, measurement %.3f deg, "
              "fused %.3f deg\n", rms_net, rms_meas, rms_fused);
  EXPECT_LT(rms_fused, rms_meas);
  EXPECT_LT(rms_fused, rms_net);
  // Angle rms = sqrt(3) * per-axis sigma; the Kalman per-axis sigma is 0.4743 deg.
  const double predicted = std::sqrt(3.0) * std::sqrt(1.5 * 1.5 * 0.25 / (1.5 * 1.5 + 0.25));
  EXPECT_NEAR(rms_fused, predicted, 0.03 * predicted);
}

TEST(FuseRotation, NetworkModeAndMissingMeasurementKeepTheNetworkRotation) {
  UkfOptions o;  // rotation: network (DESIGN.md's formulation)
  const Eigen::Matrix3d Rn = geometry::ExpSO3(Eigen::Vector3d(0.01, 0.02, -0.03));
  const Eigen::Matrix3d Rm = geometry::ExpSO3(Eigen::Vector3d(0.0, 0.0, 0.05));
  EXPECT_TRUE(FuseRotation(o, Rn, &Rm, 100, 1).R.isApprox(Rn, 1e-15));
  o.rotation = "fused";
  const RotationFusionResult none = FuseRotation(o, Rn, nullptr);
  EXPECT_TRUE(none.R.isApprox(Rn, 1e-15));
  EXPECT_DOUBLE_EQ(none.gain, 0);
  EXPECT_NEAR(none.sigma_rad, o.rotation_sigma_deg * kDeg, 1e-15);
}

TEST(FuseRotation, PoorerMeasurementsWeighLess) {
  UkfOptions o;
  o.rotation = "fused";
  o.rotation_sigma_deg = 1.0;
  o.measurement_rotation_sigma_deg = 1.0;
  const Eigen::Matrix3d Rn = Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d Rm = geometry::ExpSO3(Eigen::Vector3d(0, 0.02, 0));
  const RotationFusionResult good = FuseRotation(o, Rn, &Rm, 400, 1.0);  // c = 0.25
  const RotationFusionResult poor = FuseRotation(o, Rn, &Rm, 25, 2.0);   // c = 10
  EXPECT_NEAR(good.gain, 1.0 / 1.25, 1e-12);
  EXPECT_NEAR(poor.gain, 1.0 / 11.0, 1e-12);
  // The fused rotation lies on the geodesic from R_n to R_m at the gain's fraction.
  EXPECT_NEAR(geometry::RotationAngleBetween(good.R, Rn), good.gain * 0.02, 1e-9);
  EXPECT_LT(good.sigma_rad, poor.sigma_rad);
  EXPECT_THROW(FuseRotation(o, Rn * NAN, &Rm), Error);
}

}  // namespace
}  // namespace bodyslam::slam
