// Rotation fusion (F9) on synthetic rotations with known noise.
#include "bodyslam/slam/filter/rotation_fusion.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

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
  o.rotation = RotationSource::kFused;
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
  std::printf(
      "[rotation fusion] rms angle error: network %.3f deg, measurement %.3f deg, "
      "fused %.3f deg\n",
      rms_net, rms_meas, rms_fused);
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
  o.rotation = RotationSource::kFused;
  const RotationFusionResult none = FuseRotation(o, Rn, nullptr);
  EXPECT_TRUE(none.R.isApprox(Rn, 1e-15));
  EXPECT_DOUBLE_EQ(none.gain, 0);
  EXPECT_NEAR(none.sigma_rad, o.rotation_sigma_deg * kDeg, 1e-15);
}

TEST(FuseRotation, PoorerMeasurementsWeighLess) {
  UkfOptions o;
  o.rotation = RotationSource::kFused;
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

TEST(FuseRotation, MeasuredModeTakesTheMeasurementWithItsQuality) {
  UkfOptions o;
  o.rotation = RotationSource::kMeasured;
  o.rotation_sigma_deg = 0.5;
  o.measurement_rotation_sigma_deg = 2.0;  // noisier than the network: still the measurement
  const Eigen::Matrix3d Rn = geometry::ExpSO3(Eigen::Vector3d(0.01, 0.02, -0.03));
  const Eigen::Matrix3d Rm = geometry::ExpSO3(Eigen::Vector3d(0.0, 0.0, 0.05));
  const RotationFusionResult r = FuseRotation(o, Rn, &Rm, 25, 2.0);  // c = 4 * 2.5 = 10
  EXPECT_TRUE(r.R.isApprox(Rm, 1e-12));
  EXPECT_DOUBLE_EQ(r.gain, 1.0);
  EXPECT_NEAR(r.sigma_rad, 2.0 * kDeg * std::sqrt(10.0), 1e-12);
  const RotationFusionResult none = FuseRotation(o, Rn, nullptr);
  EXPECT_TRUE(none.R.isApprox(Rn, 1e-15));
  EXPECT_DOUBLE_EQ(none.gain, 0);
  EXPECT_NEAR(none.sigma_rad, 0.5 * kDeg, 1e-15);
  const Eigen::Matrix3d bad = Rm * NAN;
  EXPECT_THROW(FuseRotation(o, Rn, &bad), Error);
}

// A network whose rotation error is a bias, not white noise: it predicts almost no rotation
// (5% of the true 0.8 deg per frame) while the camera turns smoothly (the shipped checkpoint's
// behaviour, docs/slam_results.md). Per frame, `fused` with the network's measured per-frame
// error beats the measurement alone; over a trajectory the share of the bias that `fused` lets
// into every frame integrates linearly, so `measured` (F10) gives far less orientation drift.
TEST(FuseRotation, MeasuredModeBeatsFusedWhenTheNetworkErrorIsABias) {
  constexpr int kN = 150;
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  std::vector<Eigen::Matrix3d> truth, net, meas;
  const double sigma_m = 0.4 * kDeg;
  double net_se = 0;
  for (int k = 0; k < kN; ++k) {
    const Eigen::Vector3d axis =
        Eigen::Vector3d(std::sin(k / 40.0), std::cos(k / 55.0), 0.3).normalized();
    const Eigen::Vector3d w = 0.8 * kDeg * axis;
    truth.push_back(geometry::ExpSO3(w));
    net.push_back(
        geometry::ExpSO3(0.05 * w + 0.03 * kDeg * Eigen::Vector3d(g(rng), g(rng), g(rng))));
    meas.push_back(geometry::ExpSO3(sigma_m * Eigen::Vector3d(g(rng), g(rng), g(rng))) * truth[k]);
    net_se += geometry::LogSO3(net[k] * truth[k].transpose()).squaredNorm();
  }
  UkfOptions o;
  o.rotation_sigma_deg = std::sqrt(net_se / (3 * kN)) / kDeg;  // per-axis, as slam_eval.sh measures
  o.measurement_rotation_sigma_deg = 0.4;
  struct Score {
    double per_frame_rms = 0, drift_rms = 0;
  };
  const auto run = [&](const std::string& mode) {
    o.rotation = ValueOf(mode, kRotationSourceNames, "rotation");
    Eigen::Matrix3d W_true = Eigen::Matrix3d::Identity(), W = W_true;
    Score s;
    for (int k = 0; k < kN; ++k) {
      const Eigen::Matrix3d R = FuseRotation(o, net[k], &meas[k], 100, 1.0).R;
      s.per_frame_rms += std::pow(geometry::RotationAngleBetween(R, truth[k]), 2);
      W = W * R;
      W_true = W_true * truth[k];
      s.drift_rms += std::pow(geometry::RotationAngleBetween(W, W_true), 2);
    }
    s.per_frame_rms = std::sqrt(s.per_frame_rms / kN) / kDeg;
    s.drift_rms = std::sqrt(s.drift_rms / kN) / kDeg;
    std::printf("[rotation %s] per-frame rms %.3f deg, orientation drift rms %.2f deg\n",
                mode.c_str(), s.per_frame_rms, s.drift_rms);
    return s;
  };
  const Score network = run("network"), fused = run("fused"), measured = run("measured");
  EXPECT_LT(fused.per_frame_rms, measured.per_frame_rms);  // why per-frame weighting picks it
  EXPECT_LT(measured.drift_rms, 0.5 * fused.drift_rms);
  EXPECT_LT(measured.drift_rms, 0.5 * network.drift_rms);
}

}  // namespace
}  // namespace bodyslam::slam
