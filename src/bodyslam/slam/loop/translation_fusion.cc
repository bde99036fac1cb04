#include "bodyslam/slam/loop/translation_fusion.h"

#include <cmath>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/slam/filter/updater.h"

namespace bodyslam::slam {
namespace {
using geometry::Pose3;

using geometry::kDegToRad;

Eigen::Matrix3d IsotropicCovariance(double sigma) {
  return Eigen::Matrix3d::Identity() * sigma * sigma;
}

// The covariance of a step that does not come out of the filter: the filter's process-noise model
// sigma_rel |t| + sigma_abs.
Eigen::Matrix3d ProcessCovariance(const UkfOptions& o, const Eigen::Vector3d& t) {
  return IsotropicCovariance(o.translation_sigma_rel * t.norm() + o.translation_sigma_abs);
}

// The graph edge's rotation std for the network's rotation as it is.
double NetworkRotationSigma(const InferOptions& o) {
  return o.graph.odometry_rotation_sigma_deg * kDegToRad;
}

class UkfFusion : public TranslationFusion {
 public:
  explicit UkfFusion(const InferOptions& o) : o_(o), filter_(o.ukf) {}
  FusionStep Step(const FusionInput& in, const std::string& frame) override {
    FusionStep s;
    s.R = in.rotation.R;
    s.rotation_sigma = o_.ukf.rotation != RotationSource::kNetwork ? in.rotation.sigma_rad
                                                                   : NetworkRotationSigma(o_);
    const ScaleFilterResult r = filter_.Step(in.source.translation(), in.z);
    if (r.recovered)
      log::Warn(frame, ": scale filter: ", o_.ukf.max_rejections,
                " measurements in a row rejected by the gate (ukf.gate_chi2 ", o_.ukf.gate_chi2,
                "): the prediction is taken to be wrong, restarted from the measurement");
    if (r.prediction_outlier)
      log::Debug(frame, ": scale filter: measurement outside the gate (NIS ", r.nis,
                 ") but consistent with the ones before it: applied");
    if (r.noise_restart)
      log::Debug(frame, ": scale filter: a noise level changed (estimates restarted)");
    s.t = r.t_corrected;
    s.t_cov = r.covariance;
    s.scale = r.scale;
    s.updated = r.updated;
    return s;
  }
  bool ScaleKnown() const override { return filter_.state().scale_initialized; }
  double Scale() const override { return filter_.state().scale; }
  std::string Summary() const override {
    const ScaleFilterState& f = filter_.state();
    return Str("scale filter (noise ", NameOf(o_.ukf.noise, kNoiseModeNames), "): ", f.updates,
               " measurements applied, ", f.gated, " rejected by the gate, ", f.prediction_outliers,
               " applied over a prediction outlier, ", f.recoveries, " lock-out recoveries");
  }
  FusionMode mode() const override { return FusionMode::kUkf; }

 private:
  const InferOptions& o_;
  ScaleFilter filter_;
};

class MeasurementFusion : public TranslationFusion {
 public:
  explicit MeasurementFusion(const InferOptions& o) : o_(o), scale_(o.ukf.initial_scale) {}
  FusionStep Step(const FusionInput& in, const std::string&) override {
    FusionStep s;
    const Eigen::Vector3d u = in.source.translation();
    s.R = in.source.linear();
    s.rotation_sigma = NetworkRotationSigma(o_);
    if (in.z) {
      s.t = in.z->t_metric_prev_from_cur;
      if (u.norm() > o_.ukf.min_translation_norm) {
        scale_ = s.t.norm() / u.norm();
        known_ = true;
      }
      s.t_cov = IsotropicCovariance(o_.ukf.measurement_sigma);
    } else {
      s.t = scale_ * u;
      s.t_cov = ProcessCovariance(o_.ukf, s.t);
    }
    return s;
  }
  bool ScaleKnown() const override { return known_; }
  double Scale() const override { return scale_; }
  FusionMode mode() const override { return FusionMode::kMeasurement; }

 private:
  const InferOptions& o_;
  double scale_;  // the last measured |z| / |u|
  bool known_ = false;
};

class NetworkFusion : public TranslationFusion {
 public:
  explicit NetworkFusion(const InferOptions& o) : o_(o) {}
  FusionStep Step(const FusionInput& in, const std::string&) override {
    FusionStep s;
    s.t = in.source.translation();
    s.R = in.source.linear();
    s.rotation_sigma = NetworkRotationSigma(o_);
    s.t_cov = ProcessCovariance(o_.ukf, s.t);
    return s;
  }
  bool ScaleKnown() const override { return true; }  // no scale to wait for
  double Scale() const override { return o_.ukf.initial_scale; }
  FusionMode mode() const override { return FusionMode::kNetwork; }

 private:
  const InferOptions& o_;
};

class FeatureOdometry : public TranslationFusion {
 public:
  explicit FeatureOdometry(const InferOptions& o) : o_(o) {}
  FusionStep Step(const FusionInput& in, const std::string&) override {
    FusionStep s;
    if (in.measured) {
      last_step_ = *in.measured;
    } else {
      ++fallbacks_;
    }
    s.t = last_step_.translation();
    s.R = last_step_.linear();
    const double sigma_r =
        o_.ukf.measurement_rotation_sigma_deg * kDegToRad *
        std::sqrt(QualityFactor(o_.ukf, in.z ? in.z->inliers : 0, in.z ? in.z->rmse_px : 0.0));
    s.rotation_sigma = in.measured ? sigma_r : o_.ukf.rotation_sigma_deg * kDegToRad;
    s.t_cov =
        in.measured ? Updater(o_.ukf).MeasurementNoise(*in.z) : ProcessCovariance(o_.ukf, s.t);
    return s;
  }
  bool ScaleKnown() const override { return true; }  // metric from the start
  double Scale() const override { return o_.ukf.initial_scale; }
  std::string Summary() const override {
    if (fallbacks_ == 0) return {};
    return Str("feature odometry: ", fallbacks_,
               " frame pair(s) without a measurement repeated the previous step");
  }
  FusionMode mode() const override { return FusionMode::kFeature; }

 private:
  const InferOptions& o_;
  Pose3 last_step_ = Pose3::Identity();  // constant-velocity fallback
  int fallbacks_ = 0;
};

}  // namespace

FusionMode ChooseFusionMode(const InferOptions& o) {
  if (o.PoseOnly()) return FusionMode::kNetwork;
  if (o.pose.source == PoseSourceKind::kFeature) return FusionMode::kFeature;
  if (o.fusion == Fusion::kUkf) return FusionMode::kUkf;
  if (o.fusion == Fusion::kMeasurement) return FusionMode::kMeasurement;
  return FusionMode::kNetwork;
}

const char* FusionModeName(FusionMode mode) {
  switch (mode) {
    case FusionMode::kUkf:
      return "ukf";
    case FusionMode::kMeasurement:
      return "measurement";
    case FusionMode::kNetwork:
      return "network";
    case FusionMode::kFeature:
      return "feature";
  }
  return "?";
}

std::unique_ptr<TranslationFusion> MakeTranslationFusion(FusionMode mode,
                                                         const InferOptions& options) {
  switch (mode) {
    case FusionMode::kUkf:
      return std::make_unique<UkfFusion>(options);
    case FusionMode::kMeasurement:
      return std::make_unique<MeasurementFusion>(options);
    case FusionMode::kNetwork:
      return std::make_unique<NetworkFusion>(options);
    case FusionMode::kFeature:
      return std::make_unique<FeatureOdometry>(options);
  }
  throw Error("unknown fusion mode");
}

}  // namespace bodyslam::slam
