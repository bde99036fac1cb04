#include "bodyslam/slam/loop/pose_source.h"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "bodyslam/core/error.h"
#include "bodyslam/geometry/rotation.h"
#include "bodyslam/models/posenet/pose_network.h"

namespace bodyslam::slam {
namespace {

using geometry::kDegToRad;

// A rotation by a random axis and an angle ~ N(0, sigma) (radians).
Eigen::Matrix3d RandomSmallRotation(std::mt19937_64& rng, double sigma_rad) {
  if (sigma_rad <= 0) return Eigen::Matrix3d::Identity();
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d w(normal(rng), normal(rng), normal(rng));
  w *= sigma_rad / std::sqrt(3.0);  // each axis sigma/sqrt(3): |w| has rms sigma
  const double angle = w.norm();
  if (angle < 1e-15) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, w / angle).toRotationMatrix();
}

class CycleVoPoseSource : public PoseSource {
  static models::PoseInferenceOptions Inference(const PoseSourceOptions& options) {
    models::PoseInferenceOptions inference;
    inference.precision = options.precision;
    return inference;
  }

 public:
  CycleVoPoseSource(const PoseSourceOptions& options, const io::Intrinsics& camera, Device device)
      : file_(options.checkpoint.string()),
        passes_(options.passes),
        estimator_(models::PoseEstimator::Load(options.checkpoint, device, Inference(options))),
        crop_camera_(models::CropFrameIntrinsics(camera.width, camera.height, camera.fx, camera.fy,
                                                 camera.cx, camera.cy, estimator_.input())) {}
  std::vector<geometry::Pose3> Estimate(const std::vector<size_t>&, const std::vector<size_t>&,
                                        const std::vector<cv::Mat>& prev,
                                        const std::vector<cv::Mat>& cur) override {
    return estimator_.Estimate(prev, cur, crop_camera_, passes_);
  }
  std::string Describe() const override {
    return Str("CycleVO pose network ", file_, " (", estimator_.path(), ", ", passes_,
               passes_ == 1 ? " pass" : " passes", ", crop ", estimator_.input().crop,
               estimator_.input().resize_shorter > 0
                   ? Str(", shorter side resized to ", estimator_.input().resize_shorter)
                   : std::string(),
               ")",
               estimator_.provenance().empty()
                   ? std::string("; no provenance recorded (a file older than 2026-12-18)")
                   : "; trained by:\n" + estimator_.provenance());
  }

 private:
  std::string file_;
  int passes_ = 1;
  models::PoseEstimator estimator_;
  models::CropIntrinsics crop_camera_;
};

class GroundTruthPoseSource : public PoseSource {
 public:
  GroundTruthPoseSource(const PoseSourceOptions& options, const io::Sequence& sequence)
      : options_(options), poses_(GroundTruthOraclePoses(options, sequence.groundtruth())) {}
  std::vector<geometry::Pose3> Estimate(const std::vector<size_t>& prev_index,
                                        const std::vector<size_t>& cur_index,
                                        const std::vector<cv::Mat>&,
                                        const std::vector<cv::Mat>&) override {
    std::vector<geometry::Pose3> out;
    out.reserve(cur_index.size());
    for (size_t i = 0; i < cur_index.size(); ++i) {
      // Over a gap (skipped frames) the oracle's steps compose.
      geometry::Pose3 rel = poses_.at(cur_index[i]);
      for (size_t k = cur_index[i] - 1; k > prev_index.at(i); --k) rel = poses_.at(k) * rel;
      out.push_back(rel);
    }
    return out;
  }
  std::string Describe() const override {
    return Str("ground-truth oracle (scale ", options_.groundtruth_scale, " units/m",
               options_.groundtruth_direction_only ? ", direction only" : "", ", length noise ",
               options_.groundtruth_length_noise, ", scale drift ",
               options_.groundtruth_scale_drift, ", direction noise ",
               options_.groundtruth_direction_noise_deg, " deg, rotation noise ",
               options_.groundtruth_rotation_noise_deg, " deg)");
  }

 private:
  PoseSourceOptions options_;
  std::vector<geometry::Pose3> poses_;
};

// pose.source: feature. There is no network: the frame loop takes the whole relative pose from
// the scale estimator; this source only fills the batch with identities.
class NoNetworkPoseSource : public PoseSource {
 public:
  std::vector<geometry::Pose3> Estimate(const std::vector<size_t>&,
                                        const std::vector<size_t>& cur_index,
                                        const std::vector<cv::Mat>&,
                                        const std::vector<cv::Mat>&) override {
    return std::vector<geometry::Pose3>(cur_index.size(), geometry::Pose3::Identity());
  }
  std::string Describe() const override {
    return "none: the feature odometry alone (pose.source: feature)";
  }
};

}  // namespace

std::vector<geometry::Pose3> GroundTruthOraclePoses(const PoseSourceOptions& o,
                                                    const io::Trajectory& gt) {
  std::vector<geometry::Pose3> out(gt.size(), geometry::Pose3::Identity());
  std::mt19937_64 rng(static_cast<uint64_t>(o.groundtruth_seed));
  std::normal_distribution<double> normal(0.0, 1.0);
  double log_drift = 0.0;
  Eigen::Vector3d last_dir = Eigen::Vector3d::UnitZ();
  for (size_t k = 1; k < gt.size(); ++k) {
    const geometry::Pose3 rel =
        geometry::RelativePose(gt[k - 1].world_from_cam, gt[k].world_from_cam);
    const Eigen::Matrix3d R =
        RandomSmallRotation(rng, o.groundtruth_rotation_noise_deg * kDegToRad) * rel.linear();
    const Eigen::Vector3d t = rel.translation();
    const double length = t.norm();
    Eigen::Vector3d dir = length > 1e-12 ? Eigen::Vector3d(t / length) : last_dir;
    last_dir = dir;
    dir = RandomSmallRotation(rng, o.groundtruth_direction_noise_deg * kDegToRad) * dir;
    log_drift += o.groundtruth_scale_drift * normal(rng);
    const double jitter = std::max(0.0, 1.0 + o.groundtruth_length_noise * normal(rng));
    const double L = o.groundtruth_direction_only ? 1.0 : length;
    out[k] = geometry::Orthonormalize(
        geometry::MakePose(R, o.groundtruth_scale * std::exp(log_drift) * jitter * L * dir));
  }
  return out;
}

std::unique_ptr<PoseSource> MakePoseSource(const PoseSourceOptions& options,
                                           const io::Sequence& sequence, Device device) {
  if (options.source == PoseSourceKind::kGroundTruth) {
    if (!sequence.has_groundtruth()) {
      throw ConfigError("pose.source", Str("is groundtruth, but ", sequence.path().string(),
                                           " has no groundtruth.txt"));
    }
    return std::make_unique<GroundTruthPoseSource>(options, sequence);
  }
  if (options.source == PoseSourceKind::kFeature) return std::make_unique<NoNetworkPoseSource>();
  return std::make_unique<CycleVoPoseSource>(options, sequence.intrinsics(), device);
}

}  // namespace bodyslam::slam
