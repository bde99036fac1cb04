// Frame pairs for CycleVO training from any mix of sequence folders and video files, and a
// background loader that decodes, crops and batches them so the trainer never waits on I/O.
//
// Determinism: batch k of a run is a pure function of (seed, k, batch size, rank, world size): the
// pair order of epoch e is a permutation seeded by (seed, e), batch k of every epoch takes the next
// world_size * batch_size pairs (the last incomplete global batch is dropped) and rank r takes its
// slice. Augmentation is seeded by (seed, epoch, pair). So a run resumed at step k sees exactly the
// batches an uninterrupted run would have seen, whatever the number of worker threads.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "bodyslam/training/data_options.h"

namespace bodyslam::training {

// One batch: `prev` and `cur` hold batch_size crops each, RGB uint8, row-major N x H x W x 3.
// With data.depth: sequence also the crops' z-depth (metres, 0 = none, N x H x W) and their
// intrinsics (fx, fy, cx, cy per sample, in crop pixels); empty otherwise.
struct PairBatch {
  int64_t step = 0;
  int64_t epoch = 0;
  int batch_size = 0, height = 0, width = 0;
  std::vector<uint8_t> prev, cur;
  std::vector<float> prev_depth, cur_depth;
  std::vector<float> intrinsics;
  std::vector<int64_t> pair_ids;  // dataset pair index of each sample
  bool has_depth() const { return !prev_depth.empty(); }
};

// Where Load writes a pair's depth and intrinsics (data.depth: sequence).
struct PairGeometry {
  float* prev_depth = nullptr;  // crop * crop floats each
  float* cur_depth = nullptr;
  float* intrinsics = nullptr;  // 4 floats: fx, fy, cx, cy of the crops
};

class PairDataset {
 public:
  // Opens every source (counting frames, checking sizes against the crop). Errors name the source;
  // a crop larger than a source's frames (after resize_shorter) is a ConfigError on `data.crop`.
  PairDataset(const std::vector<std::filesystem::path>& sources, const DataOptions& options);
  ~PairDataset();

  struct PairRef {
    int source = 0;
    int prev = 0, cur = 0;  // frame indices within the source
  };
  size_t size() const { return pairs_.size(); }
  const PairRef& pair(size_t i) const { return pairs_[i]; }
  size_t num_sources() const { return sources_.size(); }
  const std::filesystem::path& source_path(int s) const { return sources_[s]; }
  int crop() const { return options_.crop; }
  const DataOptions& options() const { return options_; }

  // Loads pair `i` into two crop x crop x 3 RGB buffers, augmented with `aug_seed` when enabled.
  // Thread-safe (each thread reads through its own frame readers). Throws Error naming the frame.
  void Load(size_t i, uint64_t aug_seed, uint8_t* prev_rgb, uint8_t* cur_rgb) const {
    Load(i, aug_seed, prev_rgb, cur_rgb, PairGeometry{});
  }
  // The same, and with data.depth: sequence the depth and intrinsics into `geometry` (flipped
  // with the frames when augmented). Error naming the frame when its depth cannot be read.
  void Load(size_t i, uint64_t aug_seed, uint8_t* prev_rgb, uint8_t* cur_rgb,
            const PairGeometry& geometry) const;
  bool loads_depth() const { return options_.depth == DataDepth::kSequence; }

  // Frames skipped under `bad_frames: skip` so far, as "source: frame" lines.
  std::vector<std::string> skipped() const;

  struct Impl;

 private:
  std::vector<std::filesystem::path> sources_;
  DataOptions options_;
  std::vector<PairRef> pairs_;
  std::vector<std::array<float, 4>> crop_intrinsics_;  // per source: fx, fy, cx, cy of the crops
  std::unique_ptr<Impl> impl_;
};

// Pair order of `epoch` (a permutation of [0, size)).
std::vector<int64_t> EpochOrder(size_t size, uint64_t seed, int64_t epoch);

class PairLoader {
 public:
  // Starts `options.workers` threads producing batches from `start_step` on.
  PairLoader(const PairDataset& dataset, int batch_size, uint64_t seed, int64_t start_step,
             int rank = 0, int world_size = 1);
  ~PairLoader();  // stops and joins the workers
  PairLoader(const PairLoader&) = delete;
  PairLoader& operator=(const PairLoader&) = delete;

  // The batch for the next step (blocks until it is ready); rethrows a worker's error.
  PairBatch Next();
  int64_t batches_per_epoch() const { return batches_per_epoch_; }

  struct Impl;

 private:
  int64_t batches_per_epoch_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace bodyslam::training
