#include "bodyslam/training/validation.h"

#include "bodyslam/core/error.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/models/posenet/pose_network.h"

namespace bodyslam::training {
namespace fs = std::filesystem;

namespace {
// Scores one chained estimate against its ground truth and adds it to `score`.
void Accumulate(const fs::path& path, const eval::TrajectoryEvalResult& r, const std::string& label,
                ValidationScore& score, std::vector<std::string>* per_sequence) {
  score.ate += r.ate_stats.rmse;
  score.rte += r.rte_stats.rmse;
  score.rre_deg += r.rre_stats.rmse;
  ++score.sequences;
  if (per_sequence)
    per_sequence->push_back(Str(path.string(), ": ", label, "ATE ", r.ate_stats.rmse, " RTE ",
                                r.rte_stats.rmse, " RRE ", r.rre_stats.rmse, " deg (scale ",
                                r.scale, ")"));
}

ValidationScore Averaged(ValidationScore score) {
  if (score.sequences > 0) {
    score.ate /= score.sequences;
    score.rte /= score.sequences;
    score.rre_deg /= score.sequences;
  }
  return score;
}
}  // namespace

ValidationSet::ValidationSet(const std::vector<fs::path>& sequences,
                             const models::PoseInputSpec& spec, int passes)
    : spec_(spec), passes_(passes) {
  const size_t bytes = static_cast<size_t>(spec.crop) * spec.crop * 3;
  for (const auto& path : sequences) {
    io::Sequence sequence = io::Sequence::Open(path);
    if (!sequence.has_groundtruth())
      throw ConfigError("data.val", Str("'", path.string(), "' has no groundtruth.txt"));
    if (sequence.size() < 3)
      throw ConfigError("data.val", Str("'", path.string(), "' has fewer than 3 frames"));
    Item item;
    item.path = path;
    item.frames = sequence.size();
    item.groundtruth = sequence.groundtruth();
    const io::Intrinsics& k = sequence.intrinsics();
    item.camera = models::CropFrameIntrinsics(k.width, k.height, k.fx, k.fy, k.cx, k.cy, spec);
    item.crops.resize(bytes * item.frames);
    for (size_t i = 0; i < item.frames; ++i) {
      const cv::Mat bgr = sequence.Rgb(i);
      if (!models::CropFrameRgb(bgr, spec, item.crops.data() + i * bytes))
        throw ConfigError("data.crop",
                          Str(sequence.FrameName(i), " of '", path.string(), "' (", bgr.cols, "x",
                              bgr.rows, ") is smaller than the crop ", spec.crop));
    }
    sequences_.push_back(std::move(item));
  }
}

namespace {
io::Trajectory Chain(const io::Trajectory& gt, const std::vector<geometry::Pose3>& steps) {
  io::Trajectory est(gt.size());
  est[0] = {gt[0].timestamp, geometry::Pose3::Identity()};
  for (size_t i = 1; i < gt.size(); ++i)
    est[i] = {gt[i].timestamp, geometry::Orthonormalize(est[i - 1].world_from_cam * steps[i - 1])};
  return est;
}
}  // namespace

std::vector<eval::TrajectoryEvalResult> ValidationSet::Evaluate(const CroppedPoseFn& estimate,
                                                                std::vector<fs::path>* paths,
                                                                int batch) const {
  const size_t bytes = static_cast<size_t>(spec_.crop) * spec_.crop * 3;
  std::vector<eval::TrajectoryEvalResult> results;
  for (const Item& item : sequences_) {
    std::vector<geometry::Pose3> steps;
    for (size_t start = 0; start + 1 < item.frames; start += batch) {
      const int n = static_cast<int>(std::min<size_t>(batch, item.frames - 1 - start));
      const auto poses = models::EstimateInPasses(estimate, item.crops.data() + start * bytes,
                                                  item.crops.data() + (start + 1) * bytes, n,
                                                  spec_.crop, item.camera, passes_);
      steps.insert(steps.end(), poses.begin(), poses.end());
    }
    eval::TrajectoryEvalOptions options;
    options.align = eval::Alignment::kSim3;
    results.push_back(
        eval::EvaluateTrajectory(item.groundtruth, Chain(item.groundtruth, steps), options));
    if (paths) paths->push_back(item.path);
  }
  return results;
}

ValidationScore ValidationSet::Score(const CroppedPoseFn& estimate,
                                     std::vector<std::string>* per_sequence, int batch) const {
  ValidationScore score;
  std::vector<fs::path> paths;
  const auto results = Evaluate(estimate, &paths, batch);
  for (size_t i = 0; i < results.size(); ++i)
    Accumulate(paths[i], results[i], "", score, per_sequence);
  return Averaged(score);
}

ValidationScore ValidationSet::ScoreBaseline(Baseline baseline,
                                             std::vector<std::string>* per_sequence) const {
  ValidationScore score;
  for (const Item& item : sequences_) {
    const io::Trajectory& gt = item.groundtruth;
    geometry::Pose3 step = geometry::Pose3::Identity();
    if (baseline == Baseline::kFirstStep) {
      step = geometry::RelativePose(gt[0].world_from_cam, gt[1].world_from_cam);
    } else {
      double length = 0;
      for (size_t i = 1; i < gt.size(); ++i)
        length +=
            (gt[i].world_from_cam.translation() - gt[i - 1].world_from_cam.translation()).norm();
      step.translation() = Eigen::Vector3d(0, 0, length / (gt.size() - 1));
    }
    eval::TrajectoryEvalOptions options;
    options.align = eval::Alignment::kSim3;
    const std::vector<geometry::Pose3> steps(gt.size() - 1, step);
    io::Trajectory est = Chain(gt, steps);
    if (baseline == Baseline::kStraightLine) {
      // A straight line is collinear: Sim(3)/SE(3) alignment is degenerate (the rotation about the
      // line is undetermined; evo refuses it too). It moves at the true mean speed, so it is
      // scored unaligned, starting from the first ground-truth pose.
      options.align = eval::Alignment::kNone;
      for (auto& pose : est) pose.world_from_cam = gt[0].world_from_cam * pose.world_from_cam;
    }
    Accumulate(item.path, eval::EvaluateTrajectory(gt, est, options),
               Str(NameOf(baseline, kBaselineNames), " "), score, per_sequence);
  }
  return Averaged(score);
}

ValidationScore ValidatePoseFile(const fs::path& pose_file, const std::vector<fs::path>& sequences,
                                 Device device, std::vector<std::string>* per_sequence) {
  models::PoseEstimator estimator = models::PoseEstimator::Load(pose_file, device);
  ValidationSet set(sequences, estimator.input());
  return set.Score([&](const uint8_t* prev, const uint8_t* cur,
                       int n) { return estimator.EstimateCropped(prev, cur, n); },
                   per_sequence);
}

}  // namespace bodyslam::training

namespace bodyslam::training {

std::vector<std::string> ValidationReport(const fs::path& pose_file,
                                          const std::vector<fs::path>& sequences, Device device) {
  models::PoseEstimator estimator = models::PoseEstimator::Load(pose_file, device);
  ValidationSet set(sequences, estimator.input());
  std::vector<std::string> lines;
  auto summary = [&](const std::string& label, const ValidationScore& s) {
    lines.push_back(Str(label, ": mean ATE ", s.ate, "  RTE ", s.rte, "  RRE ", s.rre_deg,
                        " deg over ", s.sequences, " sequence(s)"));
  };
  const ValidationScore net =
      set.Score([&](const uint8_t* prev, const uint8_t* cur,
                    int n) { return estimator.EstimateCropped(prev, cur, n); },
                &lines);
  summary(pose_file.filename().string(), net);
  for (const auto& baseline : ValidationSet::kBaselineNames)
    summary(baseline.name, set.ScoreBaseline(baseline.value, &lines));
  return lines;
}

}  // namespace bodyslam::training
