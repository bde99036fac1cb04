#include "bodyslam/slam/filter/adaptive_noise.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <vector>

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

namespace {

// chi-square with 3 degrees of freedom: 99.9% (clipping, F13), 99% and 1% (F14).
constexpr double kClipChi2 = 16.27;
constexpr double kMedianHigh = 11.34;
constexpr double kMedianLow = 0.115;
// (F14): the median over this many samples; a restart uses the last kRestartSamples raw ones
// (more than half the window: the median has moved only once they are from the new regime).
constexpr size_t kWindow = 7;
constexpr size_t kRestartSamples = 4;
// (F15): Q's smallest eigenvalue relative to Sigma's mean variance.
constexpr double kMinPredictionRatio = 1e-6;
// (F11) over frames a < b < c with gaps (missing measurements): at most this many frames from a
// to c (the motion must stay smooth over them).
constexpr int64_t kMaxSpan = 6;
// Weight of the prior (in samples).
constexpr double kPriorWeight = 3;

// v^T A^-1 v for a symmetric positive semi-definite A (0 when A is 0).
double Mahalanobis(const Eigen::Vector3d& v, const Eigen::Matrix3d& A) {
  const Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  if (ldlt.info() != Eigen::Success) return 0;
  return v.dot(ldlt.solve(v));
}

Eigen::Matrix3d Sym(const Eigen::Matrix3d& a) { return 0.5 * (a + a.transpose()); }

}  // namespace

FadingCovariance::FadingCovariance(double forgetting) : forgetting_(forgetting) {}

void FadingCovariance::Reset(const Eigen::Matrix3d& value, double weight) {
  value_ = Sym(value);
  weight_ = weight;
}

void FadingCovariance::Add(const Eigen::Matrix3d& sample) {
  weight_ = forgetting_ * weight_ + 1.0;
  value_ = Sym(value_ + (sample - value_) / weight_);
}

void NoiseEstimator::Detector::Push(double norm, const Eigen::Matrix3d& raw) {
  norms.push_back(norm);
  if (norms.size() > kWindow) norms.pop_front();
  samples.push_back(raw);
  if (samples.size() > kRestartSamples) samples.pop_front();
}

bool NoiseEstimator::Detector::Changed() const {
  if (norms.size() < kWindow) return false;
  std::vector<double> v(norms.begin(), norms.end());
  std::nth_element(v.begin(), v.begin() + kWindow / 2, v.end());
  const double median = v[kWindow / 2];
  return median > kMedianHigh || median < kMedianLow;
}

void NoiseEstimator::Detector::Clear() {
  norms.clear();
  samples.clear();
}

NoiseEstimator::NoiseEstimator(double forgetting)
    : forgetting_(forgetting), sigma_(forgetting), q_(forgetting), motion_(forgetting) {}

void NoiseEstimator::Initialize(const Eigen::Vector3d& m0, const Eigen::Vector3d& nu0,
                                double min_variance) {
  if (initialized_) return;
  const double var = std::max({m0.squaredNorm() / 3.0, nu0.squaredNorm() / 3.0, min_variance});
  if (!(var > 0)) throw Error("NoiseEstimator: a prior of zero variance (first input of length 0)");
  sigma_.Reset(var * Eigen::Matrix3d::Identity(), kPriorWeight);
  q_.Reset(2.0 * var * Eigen::Matrix3d::Identity(), kPriorWeight);  // C = Q + Sigma
  c_mean_ = 1.0;
  initialized_ = true;
}

Eigen::Matrix3d NoiseEstimator::PredictionNoise() const {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(
      Sym(q_.value() - c_mean_ * sigma_.value()));
  const double floor = kMinPredictionRatio * std::max(sigma_.value().trace() / 3.0, 0.0);
  const Eigen::Vector3d lambda = eig.eigenvalues().cwiseMax(floor);
  return Sym(eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose());
}

Eigen::Matrix3d NoiseEstimator::MotionNoise() const {
  if (motion_.weight() <= 0) return Eigen::Matrix3d::Zero();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(
      Sym(motion_.value() - motion_c_mean_ * sigma_.value()));
  const double floor = kMinPredictionRatio * std::max(sigma_.value().trace() / 3.0, 0.0);
  const Eigen::Vector3d lambda = eig.eigenvalues().cwiseMax(floor);
  return Sym(eig.eigenvectors() * lambda.asDiagonal() * eig.eigenvectors().transpose());
}

Eigen::Matrix3d NoiseEstimator::MeasurementNoise(double c) const { return c * sigma_.value(); }

bool NoiseEstimator::RestartFrom(FadingCovariance& estimate, Detector& detector) {
  if (detector.samples.empty()) return false;
  Eigen::Matrix3d mean = Eigen::Matrix3d::Zero();
  for (const Eigen::Matrix3d& s : detector.samples) mean += s;
  mean /= static_cast<double>(detector.samples.size());
  estimate.Reset(mean, static_cast<double>(detector.samples.size()));
  detector.Clear();
  return true;
}

void NoiseEstimator::RestartPrediction() { RestartFrom(q_, q_detector_); }

std::optional<double> NoiseEstimator::Consistency(const Eigen::Vector3d& m, double c) const {
  const std::optional<SecondDifference> d = Difference(m, c, step_ + 1);  // the coming step
  if (!initialized_ || !d) return std::nullopt;
  return Mahalanobis(d->D, d->w * sigma_.value());
}

std::optional<double> NoiseEstimator::MotionConsistency(const Eigen::Vector3d& m, double c) const {
  if (!initialized_ || chain_ == 0 || step_ + 1 - t1_ != 1 || motion_.weight() <= 0)
    return std::nullopt;
  return Mahalanobis(m - m1_, MotionNoise() + (c + c1_) * sigma_.value());
}

std::optional<NoiseEstimator::SecondDifference> NoiseEstimator::Difference(const Eigen::Vector3d& m,
                                                                           double c,
                                                                           int64_t now) const {
  if (chain_ < 2) return std::nullopt;
  // Frames a < b < c = now; the divided second difference cancels constant and linear motion.
  const double ab = static_cast<double>(t1_ - t2_), bc = static_cast<double>(now - t1_);
  if (ab + bc > kMaxSpan) return std::nullopt;
  const double wa = 1.0 / ab, wc = 1.0 / bc, wb = -(wa + wc);
  // Scaled so that consecutive frames give D = m - 2 m1 + m2, w = c + 4 c1 + c2.
  const double k = 1.0 / (wa * wc) / (ab + bc) * 2.0;
  SecondDifference d;
  d.D = k * (wc * m + wb * m1_ + wa * m2_);
  d.w = k * k * (wc * wc * c + wb * wb * c1_ + wa * wa * c2_);
  return d;
}

NoiseEvents NoiseEstimator::Observe(const std::optional<Eigen::Vector3d>& m, double c,
                                    const Eigen::Vector3d& nu, const Eigen::Matrix3d& P_x,
                                    bool outlier) {
  NoiseEvents events;
  ++step_;
  if (!initialized_ || !m) return events;
  // (F11): Sigma from the measurements' second difference.
  const std::optional<SecondDifference> d = outlier ? std::nullopt : Difference(*m, c, step_);
  if (d) {
    const Eigen::Vector3d& D = d->D;
    const double w = d->w;
    const Eigen::Matrix3d raw = D * D.transpose() / w;
    const double norm = Mahalanobis(D, w * sigma_.value());
    sigma_detector_.Push(norm, raw);
    if (sigma_detector_.Changed()) {
      events.measurement_restart = RestartFrom(sigma_, sigma_detector_);
      q_detector_.Clear();  // matched against the old Sigma
    } else {
      sigma_.Add(norm > kClipChi2 ? Eigen::Matrix3d(raw * (kClipChi2 / norm)) : raw);
    }
  }
  // (F18): the constant-velocity predictor's error from consecutive measurements.
  if (!outlier && chain_ > 0 && step_ - t1_ == 1) {
    const Eigen::Vector3d d1 = *m - m1_;
    const Eigen::Matrix3d raw = d1 * d1.transpose();
    const double norm = Mahalanobis(d1, MotionNoise() + (c + c1_) * sigma_.value());
    motion_.Add(motion_.weight() > 0 && norm > kClipChi2 ? Eigen::Matrix3d(raw * (kClipChi2 / norm))
                                                         : raw);
    motion_c_mean_ += (c + c1_ - motion_c_mean_) / motion_.weight();
  }
  if (!outlier) {
    // A measurement too far from the last one starts a new chain.
    if (chain_ > 0 && step_ - t1_ >= kMaxSpan) chain_ = 0;
    m2_ = m1_;
    c2_ = c1_;
    t2_ = t1_;
    m1_ = *m;
    c1_ = c;
    t1_ = step_;
    chain_ = std::min(chain_ + 1, 2);
  }

  // (F12): Q by covariance matching against the (new) Sigma.
  if (events.measurement_restart) return events;
  const Eigen::Matrix3d R = MeasurementNoise(c);
  const Eigen::Matrix3d nunu = nu * nu.transpose();
  const double nis = Mahalanobis(nu, P_x + PredictionNoise() + R);
  q_detector_.Push(nis, nunu - P_x);
  if (q_detector_.Changed()) {
    events.prediction_restart = RestartFrom(q_, q_detector_);
  } else {
    const double clip = nis > kClipChi2 ? kClipChi2 / nis : 1.0;
    q_.Add(clip * nunu - P_x);
    c_mean_ += (c - c_mean_) / q_.weight();
  }
  return events;
}

}  // namespace bodyslam::slam
