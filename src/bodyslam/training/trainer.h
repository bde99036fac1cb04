// `bodyslam train`: CycleVO training on unlabelled video (paper section 3.1). Torch-free header.
//
// Writes RUN/config.yaml, RUN/metrics.csv (one row per logged step: losses, lr, pairs/s; then
// validation rows), RUN/samples/step_NNNNNNN.png, RUN/checkpoints/{last,step_NNNNNNN}.pt and
// RUN/best.pt (the checkpoint that scored best on train.best_metric), RUN/log.txt.
// Checkpoints hold both generators, both discriminators, the three Adam states, the image pools,
// step, epoch, the torch RNG state and the resolved config, written atomically; `resume` continues
// from RUN/checkpoints/last.pt with exactly the losses an uninterrupted run would have had.
#pragma once

#include <atomic>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/training/train_options.h"

namespace bodyslam::training {

struct ValidationScore {
  double ate = 0, rte = 0, rre_deg = 0;  // Sim(3)-aligned rmse over the val sequences (means)
  int sequences = 0;
};

struct TrainSummary {
  int64_t start_step = 0;  // 0, or the step a resumed run continued from
  int64_t final_step = 0;
  bool interrupted = false;  // stopped by SIGINT/SIGTERM (a checkpoint was written)
  double seconds = 0;
  double pairs_per_second = 0;
  double last_generator_loss = 0;
  bool has_validation = false;
  ValidationScore last_validation, best_validation;
  int64_t best_step = -1;
  std::filesystem::path best_checkpoint;
  int64_t skipped_nonfinite_steps = 0;
  // Data-parallel runs: this process's rank and the number of ranks (1 and 0 otherwise);
  // pairs_per_second then counts the pairs of all ranks.
  int rank = 0;
  int world_size = 1;
  // FNV-1a over the bytes of every parameter and buffer of the four networks at the end: the
  // ranks of a distributed run agree on it (the trainer checks), and equal runs give equal hashes.
  uint64_t parameter_hash = 0;
};

struct TrainRequest {
  std::filesystem::path run_dir;
  bool resume = false;
  // Stop after this many steps of this invocation (-1 = run to train.steps): tests use it to
  // interrupt a run at a given step and resume it.
  int64_t max_steps_this_run = -1;
  // Set from signal handlers; the trainer checkpoints and returns with interrupted = true.
  const std::atomic<bool>* stop_flag = nullptr;
  // Join the data-parallel group described by torchrun's environment (RANK, WORLD_SIZE,
  // MASTER_ADDR, MASTER_PORT; training/distributed.h): each rank trains on its shard of every
  // global batch of WORLD_SIZE x train.batch_size pairs, gradients are averaged over the ranks,
  // and rank 0 alone writes the run folder.
  bool distributed = false;
};

TrainSummary TrainCycleVo(const CycleVoTrainConfig& config, const TrainRequest& request);

// Scores a pose network file (exported or a training checkpoint) on sequences with ground truth:
// chains prev_from_cur poses of consecutive frames, Sim(3)-aligns, and returns the mean of the
// per-sequence ATE / RTE / RRE rmse. `per_sequence` receives one line per sequence when given.
// The same plus the trivial baselines of ValidationSet::ScoreBaseline, as printable lines.
std::vector<std::string> ValidationReport(const std::filesystem::path& pose_file,
                                          const std::vector<std::filesystem::path>& sequences,
                                          Device device = Device::kCpu);

ValidationScore ValidatePoseFile(const std::filesystem::path& pose_file,
                                 const std::vector<std::filesystem::path>& sequences,
                                 Device device = Device::kCpu,
                                 std::vector<std::string>* per_sequence = nullptr);

}  // namespace bodyslam::training
