// The scale filter on synthetic motion with known noise (DESIGN.md "The scale filter (UKF)").
#include "bodyslam/slam/filter/scale_filter.h"

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"

namespace bodyslam::slam {
namespace {

// Colon-like motion (DESIGN.md "Scene scale"): 1.5-3.5 mm per frame, a smoothly turning
// direction. CycleVO-like input: the true translation divided by a drifting network scale
// (metres per network unit, 4 mm +- 20%), its direction rotated by ~3 degrees per axis and its
// length off by ~5%. Measurements: the true translation plus 0.6 mm per-axis noise, 10% missing.
struct Sim {
  std::vector<Eigen::Vector3d> t_true, u;
  std::vector<std::optional<Measurement>> z;
};

constexpr double kMeasSigma = 0.6e-3;

Sim Simulate(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  const double dir_sigma = 3.0 * M_PI / 180.0;
  Sim sim;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d d =
        Eigen::Vector3d(0.3 * std::sin(k / 20.0), 0.2 * std::cos(k / 25.0), 1.0).normalized();
    const Eigen::Vector3d t = (2.5e-3 + 1e-3 * std::sin(k / 30.0)) * d;
    const double s_net = 4e-3 * (1.0 + 0.2 * std::sin(k / 80.0));
    const Eigen::Vector3d w(dir_sigma * g(rng), dir_sigma * g(rng), dir_sigma * g(rng));
    const Eigen::Matrix3d noise_rot =
        Eigen::AngleAxisd(w.norm(), w.normalized()).toRotationMatrix();
    sim.t_true.push_back(t);
    sim.u.push_back((1.0 + 0.05 * g(rng)) * noise_rot * t / s_net);
    if (uni(rng) < 0.1) {
      sim.z.push_back(std::nullopt);
    } else {
      Measurement m;
      m.t_metric_prev_from_cur = t + kMeasSigma * Eigen::Vector3d(g(rng), g(rng), g(rng));
      m.inliers = 100;
      m.rmse_px = 1.0;
      sim.z.push_back(m);
    }
  }
  return sim;
}

// The fixed-noise filter (ukf.noise: fixed) with the simulation's noise levels; the adaptive
// filter is tested in adaptive_noise_test.cc.
UkfOptions TunedOptions(const std::string& model) {
  UkfOptions o;
  o.model = ValueOf(model, kUkfModelNames, "model");
  o.noise = NoiseMode::kFixed;
  o.measurement_sigma = kMeasSigma;
  o.translation_sigma_rel = 0.08;
  o.log_scale_sigma = 0.01;
  return o;
}

double Rmse(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  double sum = 0;
  for (size_t i = 0; i < a.size(); ++i) sum += (a[i] - b[i]).squaredNorm();
  return std::sqrt(sum / a.size());
}

struct Errors {
  double filter, measurement, cyclevo;
};

// RMSE (metres) of the filter, the raw measurements and CycleVO scaled by the least-squares
// scale against the truth (an oracle: the best any single scale can do), over the frames after a
// 20-frame warm-up that have a measurement (so all three are compared on the same frames).
Errors RunAndCompare(const UkfOptions& options, const Sim& sim) {
  ScaleFilter filter(options);
  std::vector<Eigen::Vector3d> truth, fused, meas, unscaled;
  for (size_t k = 0; k < sim.u.size(); ++k) {
    const ScaleFilterResult r = filter.Step(sim.u[k], sim.z[k]);
    if (k < 20 || !sim.z[k]) continue;
    truth.push_back(sim.t_true[k]);
    fused.push_back(r.t_corrected);
    meas.push_back(sim.z[k]->t_metric_prev_from_cur);
    unscaled.push_back(sim.u[k]);
  }
  double num = 0, den = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    num += unscaled[i].dot(truth[i]);
    den += unscaled[i].squaredNorm();
  }
  std::vector<Eigen::Vector3d> scaled;
  for (const auto& u : unscaled) scaled.push_back(num / den * u);
  return {Rmse(fused, truth), Rmse(meas, truth), Rmse(scaled, truth)};
}

TEST(ScaleFilter, BeatsMeasurementAndScaledCycleVoAloneBothModels) {
  for (const std::string model : {"scale", "paper"}) {
    for (uint32_t seed : {1u, 2u, 3u}) {
      const Sim sim = Simulate(400, seed);
      const Errors e = RunAndCompare(TunedOptions(model), sim);
      SCOPED_TRACE(testing::Message() << model << " seed " << seed << ": filter " << e.filter * 1e3
                                      << " mm, measurement " << e.measurement * 1e3
                                      << " mm, scaled CycleVO " << e.cyclevo * 1e3 << " mm");
      std::printf(
          "[ model %s seed %u ] RMSE filter %.3f mm, measurement %.3f mm, scaled CycleVO %.3f mm\n",
          model.c_str(), seed, e.filter * 1e3, e.measurement * 1e3, e.cyclevo * 1e3);
      // Measurement alone: 0.6 mm * sqrt(3) ~ 1.04 mm. CycleVO with the oracle scale suffers
      // the 20% scale drift and the direction noise.
      EXPECT_NEAR(e.measurement, kMeasSigma * std::sqrt(3.0), 0.15e-3);
      EXPECT_LT(e.filter, 0.8 * e.measurement);
      EXPECT_LT(e.filter, 0.8 * e.cyclevo);
    }
  }
}

TEST(ScaleFilter, LearnsTheScaleFromMeasurements) {
  const Sim sim = Simulate(300, 5);
  for (const std::string model : {"scale", "paper"}) {
    ScaleFilter filter(TunedOptions(model));
    double sum_rel = 0;
    int n = 0;
    for (size_t k = 0; k < sim.u.size(); ++k) {
      const ScaleFilterResult r = filter.Step(sim.u[k], sim.z[k]);
      if (k < 30) continue;
      const double s_true = 4e-3 * (1.0 + 0.2 * std::sin(k / 80.0));
      sum_rel += std::abs(r.scale / s_true - 1.0);
      ++n;
    }
    // Mean relative scale error; the per-frame measurement noise is ~25% of the motion.
    EXPECT_LT(sum_rel / n, 0.08) << model;
  }
}

TEST(ScaleFilter, PredictionOnlyStepsKeepTheScale) {
  const Sim sim = Simulate(60, 9);
  for (const std::string model : {"scale", "paper"}) {
    ScaleFilter filter(TunedOptions(model));
    for (int k = 0; k < 50; ++k) filter.Step(sim.u[k], Measurement{sim.t_true[k], 100, 1.0, 1.0});
    const double scale = filter.state().scale;
    ASSERT_TRUE(filter.state().scale_initialized);
    double prev_var = 0;
    for (int k = 50; k < 60; ++k) {
      const ScaleFilterResult r = filter.Step(sim.u[k], std::nullopt);
      EXPECT_FALSE(r.updated);
      EXPECT_NEAR(r.scale, scale, 1e-12 * scale) << model;
      // The mean of exp(log s) over the sigma points exceeds exp(mean) by ~sigma^2 / 2.
      EXPECT_LT((r.t_corrected - scale * sim.u[k]).norm(), 1e-2 * r.t_corrected.norm()) << model;
      if (model == "scale") {
        // Without measurements the scale's uncertainty only grows (random walk).
        EXPECT_GT(filter.state().P(3, 3), prev_var);
        prev_var = filter.state().P(3, 3);
      }
    }
    EXPECT_EQ(filter.state().updates, 50);
    EXPECT_EQ(filter.state().steps, 60);
  }
}

TEST(ScaleFilter, FirstMeasurementInitialisesTheScale) {
  for (const std::string model : {"scale", "paper"}) {
    UkfOptions o = TunedOptions(model);
    o.initial_scale = 1.0;
    ScaleFilter filter(o);
    const Eigen::Vector3d u(0.1, 0.0, 0.5);
    // Before any measurement the filter predicts with initial_scale (the `scale` model's mean
    // is E[exp(l)] u = exp(sigma_l^2 / 2) u, 4.6% more for initial_log_scale_sigma 0.3).
    const ScaleFilterResult r0 = filter.Step(u, std::nullopt);
    EXPECT_FALSE(filter.state().scale_initialized);
    const double bias = model == "scale" ? std::exp(0.5 * 0.3 * 0.3) : 1.0;
    EXPECT_LT((r0.t_corrected - bias * u).norm(), 1e-3 * u.norm()) << model;
    const Eigen::Vector3d z = 0.004 * u;
    const ScaleFilterResult r1 = filter.Step(u, Measurement{z, 100, 1.0, 1.0});
    EXPECT_TRUE(filter.state().scale_initialized);
    EXPECT_NEAR(r1.scale, 0.004, 1e-4) << model;
    EXPECT_LT((r1.t_corrected - z).norm(), 0.05 * z.norm()) << model;
  }
}

// The paper model's update is linear (f constant in x, h = identity): one step equals the KF.
TEST(ScaleFilter, PaperModelStepEqualsKalmanClosedForm) {
  UkfOptions o = TunedOptions("paper");
  ScaleFilter filter(o);
  const Eigen::Vector3d u0(0.0, 0.1, 0.6), z0 = 0.003 * u0;
  filter.Step(u0, Measurement{z0, 100, 1.0, 1.0});
  const double s = filter.state().scale;
  const Eigen::Vector3d u(0.05, 0.1, 0.5), z(0.2e-3, 0.5e-3, 1.4e-3);
  const Measurement m{z, 50, 0.8, 2.0};
  const ScaleFilterResult r = filter.Step(u, m);
  const Eigen::Vector3d t_pred = s * u;
  const double q = o.translation_sigma_rel * t_pred.norm() + o.translation_sigma_abs;
  const Eigen::Matrix3d Q = q * q * Eigen::Matrix3d::Identity();
  // (F8): (100 / 50) * (1 + (2 / 1)^2) / 2 = 5.
  const Eigen::Matrix3d R =
      o.measurement_sigma * o.measurement_sigma * 5.0 * Eigen::Matrix3d::Identity();
  const Eigen::Matrix3d K = Q * (Q + R).inverse();
  const Eigen::Vector3d t_kf = t_pred + K * (z - t_pred);
  const Eigen::Matrix3d P_kf = (Eigen::Matrix3d::Identity() - K) * Q;
  EXPECT_LT((r.t_corrected - t_kf).norm(), 1e-12);
  EXPECT_LT((r.covariance - P_kf).norm(), 1e-12 * P_kf.norm());
  EXPECT_NEAR(r.scale, t_kf.norm() / u.norm(), 1e-12);
}

TEST(ScaleFilter, MeasurementNoiseFollowsQuality) {
  UkfOptions o;
  const Updater updater(o);
  const double nominal = o.measurement_sigma * o.measurement_sigma;
  EXPECT_NEAR(updater.MeasurementNoise({Eigen::Vector3d::Zero(), 100, 1.0, 1.0})(0, 0), nominal,
              1e-15);
  EXPECT_NEAR(updater.MeasurementNoise({Eigen::Vector3d::Zero(), 25, 1.0, 1.0})(1, 1), 4 * nominal,
              1e-15);
  EXPECT_NEAR(updater.MeasurementNoise({Eigen::Vector3d::Zero(), 100, 1.0, 3.0})(2, 2), 5 * nominal,
              1e-15);
  // Clamped at both ends; unknown quality (0 inliers) is nominal.
  EXPECT_NEAR(updater.MeasurementNoise({Eigen::Vector3d::Zero(), 1, 1.0, 10.0})(0, 0),
              o.max_noise_factor * nominal, 1e-15);
  EXPECT_NEAR(updater.MeasurementNoise({Eigen::Vector3d::Zero(), 100000, 1.0, 0.0})(0, 0),
              o.min_noise_factor * nominal, 1e-15);
  EXPECT_NEAR(updater.MeasurementNoise({Eigen::Vector3d::Zero(), 0, 1.0, 0.0})(0, 0), nominal,
              1e-15);
  o.quality_scaling = false;
  EXPECT_NEAR(Updater(o).MeasurementNoise({Eigen::Vector3d::Zero(), 5, 1.0, 9.0})(0, 0), nominal,
              1e-15);

  // A poor measurement pulls the estimate less than a good one.
  const Eigen::Vector3d u(0.0, 0.0, 0.5), z_init = 0.004 * u;
  const Eigen::Vector3d z(0.0, 1e-3, 2e-3);
  double pull[2];
  for (int poor = 0; poor < 2; ++poor) {
    ScaleFilter f(TunedOptions("scale"));
    for (int k = 0; k < 20; ++k) f.Step(u, Measurement{z_init, 100, 1.0, 1.0});
    const ScaleFilterResult r = f.Step(u, Measurement{z, poor ? 10 : 200, 1.0, poor ? 3.0 : 0.5});
    pull[poor] = (r.t_corrected - 0.004 * u).norm();
  }
  EXPECT_GT(pull[0], 3 * pull[1]);
}

TEST(ScaleFilter, GateRejectsAnOutlierMeasurement) {
  UkfOptions o = TunedOptions("scale");
  o.gate_chi2 = 16.27;  // chi-square 3 dof, 99.9%
  ScaleFilter filter(o);
  const Eigen::Vector3d u(0.0, 0.1, 0.5);
  for (int k = 0; k < 30; ++k) filter.Step(u, Measurement{0.004 * u, 100, 1.0, 1.0});
  const double scale = filter.state().scale;
  const ScaleFilterResult r = filter.Step(u, Measurement{0.04 * u, 100, 1.0, 1.0});
  EXPECT_TRUE(r.gated);
  EXPECT_FALSE(r.updated);
  EXPECT_GT(r.nis, o.gate_chi2);
  EXPECT_NEAR(r.scale, scale, 1e-12);
  EXPECT_EQ(filter.state().gated, 1);
  const ScaleFilterResult ok = filter.Step(u, Measurement{0.0041 * u, 100, 1.0, 1.0});
  EXPECT_TRUE(ok.updated);
}

// Known motion and noise with gross outliers: 8% of the measurements are off by 6 mm along a
// random axis (a wrong PnP solution). The Mahalanobis gate (chi-square 3 dof, 95%) rejects
// them, so the gated filter beats the ungated one and either input alone, in both models.
TEST(ScaleFilter, GateBeatsEitherInputWithOutlierMeasurements) {
  for (const std::string model : {"scale", "paper"}) {
    for (uint32_t seed : {4u, 5u}) {
      Sim sim = Simulate(400, seed);
      std::mt19937 rng(100 + seed);
      std::uniform_real_distribution<double> uni(0, 1);
      int outliers = 0;
      for (auto& z : sim.z) {
        if (!z || uni(rng) >= 0.08) continue;
        z->t_metric_prev_from_cur[static_cast<int>(uni(rng) * 3) % 3] += 6e-3;
        ++outliers;
      }
      ASSERT_GT(outliers, 15);
      UkfOptions o = TunedOptions(model);
      const Errors open = RunAndCompare(o, sim);
      o.gate_chi2 = 7.81;
      const Errors gated = RunAndCompare(o, sim);
      std::printf(
          "[ gate %s seed %u ] RMSE gated %.3f mm, ungated %.3f mm, measurement %.3f "
          "mm, scaled CycleVO %.3f mm (%d outliers)\n",
          model.c_str(), seed, gated.filter * 1e3, open.filter * 1e3, gated.measurement * 1e3,
          gated.cyclevo * 1e3, outliers);
      EXPECT_LT(gated.filter, 0.8 * open.filter);
      EXPECT_LT(gated.filter, 0.5 * gated.measurement);
      EXPECT_LT(gated.filter, 0.9 * gated.cyclevo);
    }
  }
}

TEST(ScaleFilter, CovarianceStaysSymmetricPositiveDefinite) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> inl(5, 400);
  std::uniform_real_distribution<double> rm(0.1, 4.0);
  const Sim sim = Simulate(500, 11);
  for (const std::string model : {"scale", "paper"}) {
    for (const std::string noise : {"fixed", "adaptive"}) {
      UkfOptions o = TunedOptions(model);
      o.noise = ValueOf(noise, kNoiseModeNames, "noise");
      ScaleFilter filter(o);
      for (size_t k = 0; k < sim.u.size(); ++k) {
        std::optional<Measurement> z = sim.z[k];
        if (z) {
          z->inliers = inl(rng);
          z->rmse_px = rm(rng);
        }
        // Occasional near-zero motion (the camera at rest).
        const Eigen::Vector3d u = (k % 97 == 0) ? Eigen::Vector3d(1e-12, 0, 0) : sim.u[k];
        const ScaleFilterResult r = filter.Step(u, z);
        const Eigen::MatrixXd& P = filter.state().P;
        ASSERT_LT((P - P.transpose()).norm(), 1e-15 * (1 + P.norm())) << model << " step " << k;
        const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(P);
        ASSERT_GT(eig.eigenvalues().minCoeff(), 0.0) << model << " step " << k;
        ASSERT_TRUE(r.t_corrected.allFinite());
        ASSERT_GT(r.scale, 0.0);
      }
    }
  }
}

TEST(ScaleFilter, RejectsNonFiniteInputs) {
  ScaleFilter filter{UkfOptions{}};
  EXPECT_THROW(filter.Step(Eigen::Vector3d(std::nan(""), 0, 0), std::nullopt), Error);
  EXPECT_THROW(filter.Step(Eigen::Vector3d(0, 0, 1),
                           Measurement{Eigen::Vector3d(0, INFINITY, 0), 10, 1.0, 1.0}),
               Error);
}

TEST(UkfOptions, LoadsFromYamlAndChecksValues) {
  const auto o = LoadOptions<UkfOptions>(ConfigSource::FromString("model: paper\nalpha: 0.5\n"));
  EXPECT_EQ(o.model, UkfModel::kPaper);
  EXPECT_EQ(o.alpha, 0.5);
  EXPECT_THROW(LoadOptions<UkfOptions>(ConfigSource::FromString("model: kalman\n")), ConfigError);
  try {
    LoadOptions<UkfOptions>(ConfigSource::FromString("measurement_sigma: -1\n"));
    FAIL() << "expected ConfigError";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "measurement_sigma");
  }
  UkfOptions bad;
  bad.max_noise_factor = 0.5 * bad.min_noise_factor;
  EXPECT_THROW(ScaleFilter{bad}, ConfigError);
}

}  // namespace
}  // namespace bodyslam::slam
