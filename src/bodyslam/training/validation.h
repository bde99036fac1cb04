// Pose-network validation shared by the trainer (networks in memory) and ValidatePoseFile.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/trajectory.h"
#include "bodyslam/models/posenet/frame_input.h"
#include "bodyslam/models/posenet/pose_passes.h"
#include "bodyslam/training/trainer.h"

namespace bodyslam::training {

// prev_from_cur for `count` pairs of pre-cropped RGB crops (count x crop x crop x 3 each).
using CroppedPoseFn = models::CropPoseFn;

// Validation sequences cropped once (their crops are reused at every validation). The network
// runs in `passes` (models/posenet/pose_passes.h) with each sequence's crop intrinsics, as infer
// runs it by default.
class ValidationSet {
 public:
  ValidationSet(const std::vector<std::filesystem::path>& sequences,
                const models::PoseInputSpec& spec, int passes = models::kDefaultPosePasses);
  bool empty() const { return sequences_.empty(); }
  // Chains the poses of consecutive frames from the identity, Sim(3)-aligns to the ground truth
  // (evo's definitions) and returns the mean over sequences of ATE, RTE and RRE rmse.
  ValidationScore Score(const CroppedPoseFn& estimate,
                        std::vector<std::string>* per_sequence = nullptr, int batch = 16) const;
  // The full evo-style evaluation of every sequence (per-pose and per-pair errors, aligned
  // trajectories), in the order of the sequences; `paths` receives their folders.
  std::vector<eval::TrajectoryEvalResult> Evaluate(
      const CroppedPoseFn& estimate, std::vector<std::filesystem::path>* paths = nullptr,
      int batch = 16) const;
  // Trivial baselines scored the same way (checkpoints/README.md reports them next to a network):
  // kFirstStep: the first ground-truth relative pose repeated for every frame;
  // kStraightLine: constant forward motion along the first camera's z axis at the mean
  // ground-truth speed, no rotation, scored without alignment from the first ground-truth pose
  // (a line is degenerate under Sim(3), as zero motion is).
  enum class Baseline { kFirstStep, kStraightLine };
  static constexpr EnumName<Baseline> kBaselineNames[] = {
      {"first_step", Baseline::kFirstStep}, {"straight_line", Baseline::kStraightLine}};
  ValidationScore ScoreBaseline(Baseline baseline,
                                std::vector<std::string>* per_sequence = nullptr) const;

 private:
  struct Item {
    std::filesystem::path path;
    std::vector<uint8_t> crops;  // frames x crop x crop x 3
    size_t frames = 0;
    io::Trajectory groundtruth;
    models::CropIntrinsics camera;  // of the crops
  };
  models::PoseInputSpec spec_;
  int passes_ = 1;
  std::vector<Item> sequences_;
};

}  // namespace bodyslam::training
