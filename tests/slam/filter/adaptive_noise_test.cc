// The adaptive noise of the scale filter (ukf.noise: adaptive, adaptive_noise.h F11-F16) on
// synthetic streams with known, changing noise: NIS consistency, falling back to the measurement
// when the network carries no information, beating both inputs when it does, and recovering
// from a prediction that the gate would otherwise lock the measurements out behind.
#include "bodyslam/slam/filter/adaptive_noise.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <optional>
#include <random>
#include <vector>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/filter/rotation_fusion.h"
#include "bodyslam/slam/filter/scale_filter.h"

namespace bodyslam::slam {
namespace {

// Smooth colon-like motion (as scale_filter_test.cc): 1.5-3.5 mm per frame, a turning direction.
Eigen::Vector3d TrueStep(int k) {
  const Eigen::Vector3d d =
      Eigen::Vector3d(0.3 * std::sin(k / 20.0), 0.2 * std::cos(k / 25.0), 1.0).normalized();
  return (2.5e-3 + 1e-3 * std::sin(k / 30.0)) * d;
}

// Metres per network unit: drifting by +-20% over the stream (a monocular network's scale).
double NetScale(int k) { return 4e-3 * (1.0 + 0.2 * std::sin(k / 80.0)); }

struct Stream {
  std::vector<Eigen::Vector3d> truth, u;
  std::vector<std::optional<Measurement>> z;
};

// Network: (t + w) / NetScale(k), w ~ N(0, sigma_q(k)^2 I). Measurement: t + v,
// v ~ N(0, sigma_r(k)^2 I), nominal quality (c = 1); a fraction `missing` without one.
template <typename Fq, typename Fr>
Stream MakeStream(int n, uint32_t seed, Fq sigma_q, Fr sigma_r, double missing = 0.0) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  std::uniform_real_distribution<double> uni(0, 1);
  const auto gauss = [&] { return Eigen::Vector3d(g(rng), g(rng), g(rng)); };
  Stream s;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d t = TrueStep(k);
    s.truth.push_back(t);
    s.u.push_back((t + sigma_q(k) * gauss()) / NetScale(k));
    const Eigen::Vector3d v = sigma_r(k) * gauss();
    if (uni(rng) < missing) {
      s.z.push_back(std::nullopt);
    } else {
      s.z.push_back(Measurement{t + v, 100, 1.0, 1.0});
    }
  }
  return s;
}

// The default configuration's filter (configs/infer.yaml: gate 7.81) in the given noise mode;
// `fixed` gets the constants of configs/infer.yaml before this change (calibrated on one seed).
UkfOptions Options(const std::string& noise, const std::string& model = "scale") {
  UkfOptions o;
  o.model = ValueOf(model, kUkfModelNames, "model");
  o.noise = ValueOf(noise, kNoiseModeNames, "noise");
  o.gate_chi2 = 7.81;
  o.translation_sigma_rel = 0;
  o.translation_sigma_abs = 0.28e-3;
  o.measurement_sigma = 0.35e-3;
  return o;
}

struct FilterRun {
  std::vector<ScaleFilterResult> steps;
  ScaleFilterState state;
};

FilterRun RunFilter(const UkfOptions& o, const Stream& s) {
  ScaleFilter f(o);
  FilterRun run;
  for (size_t k = 0; k < s.u.size(); ++k) run.steps.push_back(f.Step(s.u[k], s.z[k]));
  run.state = f.state();
  return run;
}

// RMS error norm over frames [from, to) that have a measurement: of the filter, of the
// measurement, and of the network scaled by the least-squares scale over those frames (an oracle
// scale: the best any single scale does).
struct Errors {
  double fused = 0, measurement = 0, network = 0;
};
Errors Compare(const Stream& s, const FilterRun& run, size_t from, size_t to) {
  double num = 0, den = 0;
  for (size_t k = from; k < to; ++k) {
    num += s.u[k].dot(s.truth[k]);
    den += s.u[k].squaredNorm();
  }
  const double scale = num / den;
  Errors e;
  int n = 0;
  for (size_t k = from; k < to; ++k) {
    if (!s.z[k]) continue;
    e.fused += (run.steps[k].t_corrected - s.truth[k]).squaredNorm();
    e.measurement += (s.z[k]->t_metric_prev_from_cur - s.truth[k]).squaredNorm();
    e.network += (scale * s.u[k] - s.truth[k]).squaredNorm();
    ++n;
  }
  e.fused = std::sqrt(e.fused / n);
  e.measurement = std::sqrt(e.measurement / n);
  e.network = std::sqrt(e.network / n);
  return e;
}

double MeanNis(const FilterRun& run, const Stream& s, size_t from, size_t to,
               int* count = nullptr) {
  double sum = 0;
  int n = 0;
  for (size_t k = from; k < to; ++k) {
    if (!s.z[k]) continue;
    sum += run.steps[k].nis;
    ++n;
  }
  if (count) *count = n;
  return sum / n;
}

// Two-sided bounds (95%: z = 1.96; 99%: 2.576) of the mean of n chi-square(3) samples
// (Wilson-Hilferty for chi2(3n)).
std::pair<double, double> MeanNisBounds(int n, double z = 1.959964) {
  const double dof = 3.0 * n;
  const auto q = [&](double zz) {
    const double a = 2.0 / (9.0 * dof);
    return dof * std::pow(1.0 - a + zz * std::sqrt(a), 3) / n;
  };
  return {q(-z), q(z)};
}

// Consistency: the measurement's noise grows 10x half-way (e.g. the lighting changes), the
// network's stays. Mean NIS (the predictive innovation's, against the filter's own S) over each
// half after a short transient must be inside the chi-square 95% bounds. The fixed-noise filter
// (the old default's constants, right for the first half) is outside in the second half, with
// its lock-out recovery (ukf.max_rejections) and far outside without it (the old filter).
TEST(AdaptiveNoise, NisStaysConsistentWhenTheMeasurementNoiseJumps) {
  const int n = 1200, half = 600, transient = 25, warmup = 50;
  for (const std::string model : {"scale", "paper"}) {
    for (uint32_t seed : {1u, 2u}) {
      const Stream s = MakeStream(
          n, seed, [](int) { return 0.28e-3; }, [&](int k) { return k < half ? 0.35e-3 : 3.5e-3; });
      const FilterRun adaptive = RunFilter(Options("adaptive", model), s);
      const FilterRun fixed = RunFilter(Options("fixed", model), s);
      UkfOptions old = Options("fixed", model);
      old.max_rejections = 0;
      const FilterRun locked = RunFilter(old, s);
      int n1 = 0, n2 = 0;
      const double a1 = MeanNis(adaptive, s, warmup, half, &n1);
      const double a2 = MeanNis(adaptive, s, half + transient, n, &n2);
      const double f1 = MeanNis(fixed, s, warmup, half);
      const double f2 = MeanNis(fixed, s, half + transient, n);
      const double l2 = MeanNis(locked, s, half + transient, n);
      const auto b1 = MeanNisBounds(n1), b2 = MeanNisBounds(n2);
      std::printf(
          "[ %s seed %u ] mean NIS first half: adaptive %.3f fixed %.3f (bounds %.3f..%.3f);"
          " second half: adaptive %.3f fixed %.3f, without recovery %.3f (bounds "
          "%.3f..%.3f)\n",
          model.c_str(), seed, a1, f1, b1.first, b1.second, a2, f2, l2, b2.first, b2.second);
      EXPECT_GT(a1, b1.first) << model << " seed " << seed;
      EXPECT_LT(a1, b1.second) << model << " seed " << seed;
      EXPECT_GT(a2, b2.first) << model << " seed " << seed;
      EXPECT_LT(a2, b2.second) << model << " seed " << seed;
      // The fixed filter: consistent only where its constants are right.
      EXPECT_GT(f2, b2.second) << model << " seed " << seed;
      EXPECT_GT(l2, 10 * b2.second) << model << " seed " << seed;
    }
  }
}

// The same with the network's noise growing 10x half-way (a motion the network has not seen),
// checked at the 99% bounds over four seeds (the default `scale` model; the `paper` model's
// prediction s_{k-1} u_k is a product of two noisy terms, heavy-tailed at this noise, so only
// its error is checked). After the change the fused error is the measurement's.
TEST(AdaptiveNoise, NisStaysConsistentWhenTheNetworkNoiseJumps) {
  const int n = 1200, half = 600, transient = 25, warmup = 50;
  for (const std::string model : {"scale", "paper"}) {
    for (uint32_t seed : {3u, 4u, 5u, 6u}) {
      const Stream s = MakeStream(
          n, seed, [&](int k) { return k < half ? 0.2e-3 : 2.0e-3; }, [](int) { return 0.35e-3; });
      const FilterRun adaptive = RunFilter(Options("adaptive", model), s);
      int n1 = 0, n2 = 0;
      const double a1 = MeanNis(adaptive, s, warmup, half, &n1);
      const double a2 = MeanNis(adaptive, s, half + transient, n, &n2);
      const auto b1 = MeanNisBounds(n1, 2.575829), b2 = MeanNisBounds(n2, 2.575829);
      const Errors e = Compare(s, adaptive, half + transient, n);
      std::printf(
          "[ %s seed %u ] network noise x10: mean NIS %.3f (%.3f..%.3f), then %.3f "
          "(%.3f..%.3f); fused %.3f mm, measurement %.3f mm\n",
          model.c_str(), seed, a1, b1.first, b1.second, a2, b2.first, b2.second, e.fused * 1e3,
          e.measurement * 1e3);
      if (model == "scale") {
        EXPECT_GT(a1, b1.first) << seed;
        EXPECT_LT(a1, b1.second) << seed;
        EXPECT_GT(a2, b2.first) << seed;
        EXPECT_LT(a2, b2.second) << seed;
      }
      EXPECT_LT(e.fused, 1.05 * e.measurement) << model << " seed " << seed;
    }
  }
}

// A network that carries no information: its translations are drawn independently of the
// motion (random direction, random length), or constant. The fused result falls back to the
// measurement. The fixed filter (the old default constants) believes the random prediction.
TEST(AdaptiveNoise, NetworkWithoutInformationFallsBackToTheMeasurement) {
  for (const std::string model : {"scale", "paper"}) {
    for (int constant = 0; constant < 2; ++constant) {
      Stream s = MakeStream(
          600, 4, [](int) { return 0.0; }, [](int) { return 0.3e-3; });
      std::mt19937 rng(40);
      std::normal_distribution<double> g(0, 1);
      for (Eigen::Vector3d& u : s.u)
        u = constant ? Eigen::Vector3d(0.0, 0.0, 0.6)
                     : Eigen::Vector3d(0.6 * Eigen::Vector3d(g(rng), g(rng), g(rng)));
      const FilterRun adaptive = RunFilter(Options("adaptive", model), s);
      const FilterRun fixed = RunFilter(Options("fixed", model), s);
      const Errors a = Compare(s, adaptive, 50, s.u.size());
      const Errors f = Compare(s, fixed, 50, s.u.size());
      std::printf(
          "[ %s, %s network ] fused adaptive %.3f mm, fixed %.3f mm, measurement %.3f "
          "mm, scaled network %.3f mm\n",
          model.c_str(), constant ? "constant" : "random", a.fused * 1e3, f.fused * 1e3,
          a.measurement * 1e3, a.network * 1e3);
      EXPECT_LT(a.fused, 1.05 * a.measurement) << model << " constant " << constant;
      if (!constant) EXPECT_GT(f.fused, 1.5 * f.measurement) << model;
    }
  }
}

// Frames without a measurement (30% here): the feature odometry alone repeats the last measured
// step there. The fused output (F18) gives way to that constant-velocity prediction when the
// network carries no information, and beats it when the network is good.
TEST(AdaptiveNoise, WithoutAMeasurementTheFusedStepIsNoWorseThanTheLastMotion) {
  for (int good = 0; good < 2; ++good) {
    Stream s = MakeStream(
        600, 10, [](int) { return 0.1e-3; }, [](int) { return 0.3e-3; }, 0.3);
    std::mt19937 rng(41);
    std::normal_distribution<double> g(0, 1);
    if (!good)
      for (Eigen::Vector3d& u : s.u) u = 0.6 * Eigen::Vector3d(g(rng), g(rng), g(rng));
    const FilterRun adaptive = RunFilter(Options("adaptive"), s);
    const FilterRun fixed = RunFilter(Options("fixed"), s);
    double e_fused = 0, e_fixed = 0, e_cv = 0;
    int n = 0;
    Eigen::Vector3d last = Eigen::Vector3d::Zero();
    for (size_t k = 0; k < s.u.size(); ++k) {
      if (s.z[k]) last = s.z[k]->t_metric_prev_from_cur;
      if (k < 50 || s.z[k]) continue;
      e_fused += (adaptive.steps[k].t_corrected - s.truth[k]).squaredNorm();
      e_fixed += (fixed.steps[k].t_corrected - s.truth[k]).squaredNorm();
      e_cv += (last - s.truth[k]).squaredNorm();
      ++n;
    }
    e_fused = std::sqrt(e_fused / n);
    e_fixed = std::sqrt(e_fixed / n);
    e_cv = std::sqrt(e_cv / n);
    std::printf(
        "[ %s network, frames without a measurement ] fused %.3f mm (fixed %.3f mm), last "
        "measured step %.3f mm\n",
        good ? "good" : "random", e_fused * 1e3, e_fixed * 1e3, e_cv * 1e3);
    if (good) {
      EXPECT_LT(e_fused, 0.8 * e_cv);
    } else {
      EXPECT_LT(e_fused, 1.05 * e_cv);
      EXPECT_GT(e_fixed, 2 * e_cv);
    }
  }
}

// A good network and a noisy measurement: the fused result beats both, without being told
// which is better (the noise levels are the adaptive filter's own estimates).
TEST(AdaptiveNoise, GoodNetworkAndNoisyMeasurementBeatsBoth) {
  for (const std::string model : {"scale", "paper"}) {
    for (uint32_t seed : {5u, 6u}) {
      const Stream s = MakeStream(
          600, seed, [](int) { return 0.3e-3; }, [](int) { return 0.5e-3; }, 0.1);
      const FilterRun adaptive = RunFilter(Options("adaptive", model), s);
      const Errors e = Compare(s, adaptive, 50, s.u.size());
      std::printf(
          "[ %s seed %u ] good network: fused %.3f mm, measurement %.3f mm, scaled "
          "network %.3f mm\n",
          model.c_str(), seed, e.fused * 1e3, e.measurement * 1e3, e.network * 1e3);
      EXPECT_LT(e.fused, 0.8 * e.measurement) << model;
      EXPECT_LT(e.fused, 0.95 * e.network) << model;
    }
  }
}

// The network turns wrong after 200 frames (its direction off by 90 degrees): every measurement
// is then far outside the gate of a filter that still believes the network. The old filter
// (fixed noise, no recovery: max_rejections 0) keeps the measurements locked out for good.
// Fixed noise with the recovery restarts from the measurement and inflates Q. The adaptive
// filter is not locked out at all: the measurements' own consistency (F17) and the innovations'
// Q take over. With measurements too sparse for (F11) (one in 8 frames: Sigma stays at its
// prior, the split of the innovations between the inputs is unknown) it is still not locked out.
TEST(AdaptiveNoise, PersistentRejectionRecovers) {
  const int n = 600, change = 200;
  for (const int every : {2, 3, 8}) {
    Stream s = MakeStream(
        n, 7, [](int) { return 0.1e-3; }, [](int) { return 0.3e-3; });
    for (int k = 0; k < n; ++k)
      if (k % every != 0) s.z[k] = std::nullopt;
    const Eigen::Matrix3d turn = Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()).matrix();
    for (int k = change; k < n; ++k) s.u[k] = turn * s.u[k];
    const FilterRun adaptive = RunFilter(Options("adaptive"), s);
    const FilterRun fixed = RunFilter(Options("fixed"), s);
    UkfOptions old = Options("fixed");
    old.max_rejections = 0;
    const FilterRun locked = RunFilter(old, s);
    const Errors a = Compare(s, adaptive, change + 50, n);
    const Errors f = Compare(s, fixed, change + 50, n);
    const Errors l = Compare(s, locked, change + 50, n);
    std::printf(
        "[ measurement every %d frames ] wrong network from frame %d: fused adaptive %.3f "
        "mm (%ld recoveries, %ld gated), fixed %.3f mm (%ld recoveries), old %.3f mm "
        "(%ld gated); measurement %.3f mm\n",
        every, change, a.fused * 1e3, static_cast<long>(adaptive.state.recoveries),
        static_cast<long>(adaptive.state.gated), f.fused * 1e3,
        static_cast<long>(fixed.state.recoveries), l.fused * 1e3,
        static_cast<long>(locked.state.gated), a.measurement * 1e3);
    if (every <= 3) {
      EXPECT_LT(a.fused, 1.2 * a.measurement) << every;
    } else {
      EXPECT_LT(a.fused, 0.5 * l.fused) << every;
    }
    EXPECT_GT(l.fused, 5 * l.measurement) << every;
    EXPECT_GE(fixed.state.recoveries, 1) << every;
    EXPECT_LT(f.fused, 0.5 * l.fused) << every;
    // A recovery is flagged on its step.
    bool flagged = false;
    for (int k = change; k < n; ++k) flagged |= fixed.steps[k].recovered;
    EXPECT_TRUE(flagged) << every;
  }
}

// A precise measurement (1 um, the dense tracker's level) and a network that misses an abrupt
// reversal of the motion (an endoscope pulled back): from frame 200 the truth is -TrueStep, the
// network still predicts TrueStep. The gate rejects the first reversed measurements, and they
// are inconsistent with the measurements before them (the reversal is a jump), so without more
// the loop takes the wrong prediction until the lock-out recovery. A measurement flagged
// beats_prediction (the images are explained better by it: ScaleEstimator::ComparePoses) is
// applied at once.
TEST(AdaptiveNoise, AMeasurementThatExplainsTheImagesBetterIsAppliedOverAWrongPrediction) {
  const int n = 260, reversal = 200;
  Stream s = MakeStream(
      n, 11, [](int) { return 0.3e-3; }, [](int) { return 1e-6; });
  std::mt19937 rng(5);
  std::normal_distribution<double> g(0, 1);
  for (int k = reversal; k < n; ++k) {
    s.truth[k] = -TrueStep(k);
    s.z[k]->t_metric_prev_from_cur = s.truth[k] + 1e-6 * Eigen::Vector3d(g(rng), g(rng), g(rng));
  }
  const auto worst_after_reversal = [&](bool flag) {
    Stream flagged = s;
    for (int k = reversal; k < n; ++k) flagged.z[k]->beats_prediction = flag;
    const FilterRun run = RunFilter(Options("adaptive"), flagged);
    double worst = 0;
    for (int k = reversal; k < reversal + 10; ++k)
      worst = std::max(worst, (run.steps[k].t_corrected - s.truth[k]).norm());
    return worst;
  };
  const double with_flag = worst_after_reversal(true), without = worst_after_reversal(false);
  std::printf("largest error in the 10 frames after the reversal: %.4f mm flagged, %.4f mm not\n",
              with_flag * 1e3, without * 1e3);
  EXPECT_GT(without, 1e-3);       // the wrong prediction taken: millimetres
  EXPECT_LT(with_flag, 0.02e-3);  // the measurement taken
}

// The estimator's own covariance (Measurement::covariance, the dense tracker's) is the update's
// measurement noise in adaptive mode; without one, c Sigma.
TEST(AdaptiveNoise, TheMeasurementsOwnCovarianceIsItsNoise) {
  Stream s = MakeStream(
      40, 3, [](int) { return 0.3e-3; }, [](int) { return 0.1e-3; });
  const Eigen::Matrix3d given = Eigen::Vector3d(1e-12, 2e-12, 3e-12).asDiagonal();
  Stream with = s;
  for (auto& z : with.z) z->covariance = given;
  const FilterRun a = RunFilter(Options("adaptive"), with);
  const FilterRun b = RunFilter(Options("adaptive"), s);
  EXPECT_TRUE(a.steps.back().measurement_noise.isApprox(given));
  EXPECT_GT(b.steps.back().measurement_noise.trace(), 1e3 * given.trace());
  // With the tiny covariance the fused step is the measurement.
  EXPECT_LT((a.steps.back().t_corrected - s.z.back()->t_metric_prev_from_cur).norm(), 1e-7);
}

// The estimates themselves: Sigma and Q converge to the simulated levels (per-axis variances).
TEST(AdaptiveNoise, EstimatesTheSimulatedNoiseLevels) {
  const double sq = 0.25e-3, sr = 0.5e-3;
  const Stream s = MakeStream(
      800, 8, [&](int) { return sq; }, [&](int) { return sr; });
  ScaleFilter f(Options("adaptive", "paper"));
  double q_sum = 0, r_sum = 0;
  int n = 0;
  for (size_t k = 0; k < s.u.size(); ++k) {
    const ScaleFilterResult r = f.Step(s.u[k], s.z[k]);
    if (k < 100) continue;
    q_sum += r.process_noise.trace() / 3;
    r_sum += r.measurement_noise.trace() / 3;
    ++n;
  }
  const double q = std::sqrt(q_sum / n), r = std::sqrt(r_sum / n);
  std::printf(
      "estimated per-axis sigma: network %.3f mm (true %.3f), measurement %.3f mm (true "
      "%.3f)\n",
      q * 1e3, sq * 1e3, r * 1e3, sr * 1e3);
  EXPECT_NEAR(r, sr, 0.15 * sr);
  EXPECT_NEAR(q, sq, 0.3 * sq);
}

// Rotation (ukf.rotation: fused, adaptive): a good network rotation and a noisier measured one
// fuse to better than either; a network that predicts no rotation at all falls back to the
// measured rotation.
TEST(AdaptiveNoise, RotationFusionAdaptsToEitherInput) {
  std::mt19937 rng(9);
  std::normal_distribution<double> g(0, 1);
  const double deg = M_PI / 180.0;
  UkfOptions o;
  o.rotation = RotationSource::kFused;
  for (int constant_network = 0; constant_network < 2; ++constant_network) {
    RotationFusion fusion(o);
    double e_fused = 0, e_net = 0, e_meas = 0;
    int n = 0;
    for (int k = 0; k < 600; ++k) {
      const Eigen::Vector3d w(2 * deg * std::sin(k / 9.0), 3 * deg * std::cos(k / 13.0),
                              deg * std::sin(k / 7.0));
      const Eigen::Matrix3d R = geometry::ExpSO3(w);
      const Eigen::Vector3d en = 0.3 * deg * Eigen::Vector3d(g(rng), g(rng), g(rng));
      const Eigen::Vector3d em = 0.4 * deg * Eigen::Vector3d(g(rng), g(rng), g(rng));
      const Eigen::Matrix3d Rn = constant_network ? Eigen::Matrix3d::Identity()
                                                  : Eigen::Matrix3d(geometry::ExpSO3(en) * R);
      const Eigen::Matrix3d Rm = geometry::ExpSO3(em) * R;
      const RotationFusionResult r = fusion.Step(Rn, &Rm, 100, 1.0);
      if (k < 50) continue;
      const auto err = [&](const Eigen::Matrix3d& A) {
        return geometry::LogSO3(A * R.transpose()).squaredNorm();
      };
      e_fused += err(r.R);
      e_net += err(Rn);
      e_meas += err(Rm);
      ++n;
    }
    e_fused = std::sqrt(e_fused / n) / deg;
    e_net = std::sqrt(e_net / n) / deg;
    e_meas = std::sqrt(e_meas / n) / deg;
    std::printf("[ rotation, %s network ] fused %.3f deg, network %.3f deg, measured %.3f deg\n",
                constant_network ? "constant" : "good", e_fused, e_net, e_meas);
    if (constant_network) {
      EXPECT_LT(e_fused, 1.05 * e_meas);
    } else {
      EXPECT_LT(e_fused, 0.9 * e_net);
      EXPECT_LT(e_fused, 0.9 * e_meas);
    }
  }
}

TEST(AdaptiveNoise, OptionsParseOnceAndNameTheKey) {
  EXPECT_EQ(ValueOf("adaptive", kNoiseModeNames, "noise"), NoiseMode::kAdaptive);
  EXPECT_EQ(std::string(NameOf(NoiseMode::kFixed, kNoiseModeNames)), "fixed");
  EXPECT_THROW(ValueOf("sage", kNoiseModeNames, "noise"), ConfigError);
  const auto o =
      LoadOptions<UkfOptions>(ConfigSource::FromString("noise: fixed\nrotation: measured\n"));
  EXPECT_EQ(o.noise, NoiseMode::kFixed);
  EXPECT_EQ(o.rotation, RotationSource::kMeasured);
  EXPECT_EQ(UkfOptions{}.noise, NoiseMode::kAdaptive);
  for (const char* bad : {"noise: sage\n", "forgetting: 1.0\n", "max_rejections: -1\n"}) {
    try {
      const auto b = LoadOptions<UkfOptions>(ConfigSource::FromString(bad));
      b.Check();
      ADD_FAILURE() << "expected a ConfigError for " << bad;
    } catch (const ConfigError& e) {
      EXPECT_EQ(std::string(bad).substr(0, e.key().size()), e.key()) << bad;
    }
  }
}

}  // namespace
}  // namespace bodyslam::slam
