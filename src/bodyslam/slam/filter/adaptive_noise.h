// Noise of the filter's two inputs estimated online, per sequence (ukf.noise: adaptive).
//
// Two inputs observe the same 3-vector x_k per frame (the translation `prev_from_cur`, or the
// relative rotation as a rotation vector): the prediction p_k (CycleVO's, through the process
// model) with error covariance Q, and the measurement m_k (feature odometry) with error
// covariance c_k Sigma (c_k the quality factor of (F8), Sigma the nominal noise). From the
// innovation nu_k = m_k - p_k alone only Q + c_k Sigma is identifiable (two white inputs, no
// ground truth: any split gives the same innovation statistics), so the split needs one more
// relation. Here it is the measurement stream's own second difference:
//
// (F11) D_k = m_k - 2 m_{k-1} + m_{k-2} over three consecutive measurements (with gaps: the
//       divided second difference over frames a < b < k, scaled to the same form, spanning at
//       most 6 frames). For errors that are
//       white from frame to frame and motion that is smooth over three frames (its own second
//       difference small against the noise), E[D D^T] = (c_k + 4 c_{k-1} + c_{k-2}) Sigma, so
//       Sigma_hat = D D^T / (c_k + 4 c_{k-1} + c_{k-2}) estimates Sigma without the prediction.
//       (Errors that are increments of an absolute error, lag-1 correlation -1/2, give 10/6 of
//       Sigma; a true second difference of the motion adds to it: both err towards trusting the
//       network more, never towards locking the measurement out.)
// (F12) Covariance matching for Q (Mehra 1972; Mohamed & Schwarz 1999): E[nu nu^T] = P_x + Q +
//       c_k Sigma, with P_x the part of the predicted covariance that is not process noise (the
//       scale's uncertainty propagated along u_k), so Q = C - mean(c) Sigma with C the average
//       of nu nu^T - P_x (formed when read, against the current Sigma). Second moments, not
//       centred: a bias of the prediction counts as its error.
// (F13) Both are averaged with Sage-Husa fading memory, forgetting factor b (ukf.forgetting):
//       W_k = b W_{k-1} + 1, E_k = E_{k-1} + (sample_k - E_{k-1}) / W_k (an exponentially
//       weighted mean over ~1 / (1 - b) frames). Robust: a sample whose Mahalanobis norm under the
//       current estimate exceeds chi2_3(99.9%) = 16.27 is scaled down to it (gross outliers of
//       the measurement, wrong PnP solutions, pull little).
// (F14) Change detection: the median of the last 7 normalised samples (F11's D^T (w Sigma)^-1 D,
//       F12's NIS) is compared with chi2_3's 1% and 99% quantiles (0.115, 11.34); under a
//       correct estimate the median of 7 leaves them with probability 4e-7 per frame. When it
//       does (the noise has changed, or a wrong prediction has been locked out by the gate), the
//       estimate is restarted from the last 4 raw samples (weight 4). A restart of Sigma also
//       drops Q's recent samples (they were matched against the old Sigma).
// (F15) Q is read with its eigenvalues clamped at 1e-6 of Sigma's mean variance (the prediction
//       is never trusted more than a million times the measurement, and Q stays positive).
// (F18) The constant-velocity predictor x_k = x_{k-1}: its error covariance A from consecutive
//       measurements, E[(m_k - m_{k-1})(..)^T] = A + (c_k + c_{k-1}) Sigma, averaged as (F13).
//       Frames without a measurement fuse the network's prediction with the last measured frame's
//       value (covariance g^2 A + its own, g frames back) by their covariances: a network worse
//       than repeating the last motion gives way to it (scale_filter.h, rotation_fusion.h).
// Before the first measurement the estimates are a prior "errors as large as the motion":
// (|m_0|^2 / 3) I for both (weight 3, forgotten like any sample).
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>
#include <string>

namespace bodyslam::slam {

// An exponentially weighted mean of symmetric 3x3 samples with a prior weight (F13).
class FadingCovariance {
 public:
  explicit FadingCovariance(double forgetting = 0.98);
  // Sets the estimate to `value` with the weight of `weight` samples.
  void Reset(const Eigen::Matrix3d& value, double weight);
  void Add(const Eigen::Matrix3d& sample);
  const Eigen::Matrix3d& value() const { return value_; }
  double weight() const { return weight_; }

 private:
  double forgetting_;
  Eigen::Matrix3d value_ = Eigen::Matrix3d::Zero();
  double weight_ = 0;
};

// What one Observe() call changed.
struct NoiseEvents {
  bool measurement_restart = false;  // (F14) on Sigma
  bool prediction_restart = false;   // (F14) on Q
};

// Adaptive Q and Sigma of one pair of inputs, (F11)-(F15). Not thread-safe.
class NoiseEstimator {
 public:
  explicit NoiseEstimator(double forgetting);

  bool initialized() const { return initialized_; }
  // Sets the prior from the first measurement m_0 (and its innovation); later calls do nothing.
  // `min_variance` > 0 floors the prior variance (for a first measurement of zero length).
  void Initialize(const Eigen::Vector3d& m0, const Eigen::Vector3d& nu0, double min_variance);

  // Q (F15) and c Sigma. Only after Initialize().
  Eigen::Matrix3d PredictionNoise() const;
  Eigen::Matrix3d MeasurementNoise(double c) const;
  // (F18) The error covariance of the constant-velocity predictor x_k = x_{k-1} (the last
  // frame's value for this one): E[(m_k - m_{k-1})(m_k - m_{k-1})^T] - (c_k + c_{k-1}) Sigma over
  // consecutive measurements, clamped like Q. False from has_motion_noise() before two
  // consecutive measurements.
  Eigen::Matrix3d MotionNoise() const;
  bool has_motion_noise() const { return motion_.weight() > 0; }

  // (F17) The measurement's consistency with the two before it: D^T (w Sigma)^-1 D of (F11)
  // for a measurement m with quality factor c (chi-square, 3 dof, when m's error is like the
  // others'), or nullopt when the two measurements before it are not both there.
  std::optional<double> Consistency(const Eigen::Vector3d& m, double c) const;
  // (F19) The measurement's consistency with the one of the frame before under the
  // constant-velocity predictor of (F18): d^T (A + (c + c_1) Sigma)^-1 d with d = m - m_1
  // (chi-square, 3 dof), or nullopt when the frame before has no measurement or A is not
  // estimated yet. A second opinion for (F17), whose second difference spikes where the motion's
  // own jerk does (a measurement far more precise than the motion is smooth).
  std::optional<double> MotionConsistency(const Eigen::Vector3d& m, double c) const;

  // After a step: the measurement m (nullopt: none; breaks the chain of (F11)), its quality
  // factor c, the innovation nu = m - p, and P_x of (F12) (the predicted covariance less the
  // process noise). Updates Sigma first, then Q against the new Sigma. An `outlier` measurement
  // (rejected by the gate and inconsistent with its neighbours) adds to neither Sigma nor the
  // chain of (F11), only its (clipped) innovation to Q.
  NoiseEvents Observe(const std::optional<Eigen::Vector3d>& m, double c, const Eigen::Vector3d& nu,
                      const Eigen::Matrix3d& P_x, bool outlier = false);

  // Restarts Q from its last raw samples (F14): after a run of gated measurements.
  void RestartPrediction();

 private:
  struct Detector {
    std::deque<double> norms;             // last kWindow normalised samples
    std::deque<Eigen::Matrix3d> samples;  // last kRestartSamples raw samples
    void Push(double norm, const Eigen::Matrix3d& raw);
    bool Changed() const;  // (F14)
    void Clear();
  };
  bool RestartFrom(FadingCovariance& estimate, Detector& detector);
  // (F11) for m now with the last two measurements, and the factor w of Sigma in its covariance.
  struct SecondDifference {
    Eigen::Vector3d D;
    double w;
  };
  std::optional<SecondDifference> Difference(const Eigen::Vector3d& m, double c, int64_t now) const;

  double forgetting_;
  bool initialized_ = false;
  // Sigma, and C = E[nu nu^T - P_x] of (F12) (Q = C - mean(c) Sigma is formed when read, so
  // that it always matches the current Sigma), with mean(c) the quality factors' mean.
  FadingCovariance sigma_, q_;
  double c_mean_ = 1.0;
  // (F18): E[(m_k - m_{k-1})(m_k - m_{k-1})^T] and the mean of c_k + c_{k-1}.
  FadingCovariance motion_;
  double motion_c_mean_ = 2.0;
  Detector sigma_detector_, q_detector_;
  // The last two measurements and their quality factors, for (F11); count = how many of them
  // are consecutive with the next one (0..2).
  Eigen::Vector3d m1_ = Eigen::Vector3d::Zero(), m2_ = Eigen::Vector3d::Zero();
  double c1_ = 1, c2_ = 1;
  int64_t t1_ = 0, t2_ = 0;  // their steps
  int64_t step_ = 0;         // Observe() calls so far (the current step after the increment)
  int chain_ = 0;
};

}  // namespace bodyslam::slam
