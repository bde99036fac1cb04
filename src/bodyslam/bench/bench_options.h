// The config of `bodyslam bench` (sections bench, model, train, pose, depth, tsdf, slam, peak,
// ddp, runtime). Defaults keep `bodyslam bench all` to a few minutes on 2 cores; the long runs (the
// 500..5000-frame scaling curve, more repeats) are flags or --set overrides. Torch-free.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/core/runtime_options.h"
#include "bodyslam/models/cyclevo/options.h"
#include "bodyslam/models/zoe/zoe_config.h"

namespace bodyslam::bench {

// Section `bench`: what every stage shares.
struct BenchCommonOptions {
  // Run the peers (the Python/Open3D scripts under bench/) in the same run.
  bool peers = true;
  // The interpreter of the peers: Debian's, which has python3-torch and python3-open3d.
  std::filesystem::path python = "/usr/bin/python3";
  // Folder holding cyclevo_peer.py, tsdf_peer.py, zoe_peer.py; empty = `bench/` of the current
  // directory, else `bench/` beside the executable's parent folder (the repository).
  std::filesystem::path peer_dir;
  // Scratch folder for rendered frames, meshes and peer outputs; empty = a fresh temporary folder,
  // removed at the end unless keep_work.
  std::filesystem::path work_dir;
  bool keep_work = false;
  // bench all: run each stage in a child process of its own, so its peak RSS (ru_maxrss) is its
  // own and no stage inherits another's allocations.
  bool isolate_stages = true;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `train`: one CycleVO training step (both generators, both discriminators, three Adam
// updates) at the paper's configuration, ours next to bench/cyclevo_peer.py.
struct TrainBenchOptions {
  // A training config (e.g. configs/cyclevo_vs.yaml) whose step to time instead: its model, loss,
  // data.crop, train.batch_size and Adam settings replace crop, batch_size and the paper's
  // defaults (its data is not read: frames and depth are random). Empty = the paper's step.
  std::string config;
  int crop = 128;      // paper: 128
  int batch_size = 4;  // paper: 4
  int pool_size = 50;  // image pool of the discriminators (CycleGAN)
  int warmup = 1;      // untimed steps first
  int repeats = 3;     // timed steps
  cyclevo::Conv3x3Kernel conv3x3 = cyclevo::Conv3x3Kernel::kWinograd;  // train.conv3x3 of ours
  bool fast_layers = true;                                             // train.fast_layers of ours

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `ddp`: data-parallel training throughput through the real path, `bodyslam
// launch --nproc R -- train --distributed` (TCPStore + Gloo on loopback), on a rendered
// sequence. Three runs: 1 rank x 1 thread, `ranks` ranks x 1 thread (batch_size pairs per rank)
// and 1 rank x `ranks` threads at the same global batch (ranks x batch_size). pairs/s comes from
// rank 0's metrics.csv after `warmup` steps; scaling_efficiency = pairs/s(ranks x 1 thread) /
// (ranks x pairs/s(1 x 1 thread)). The network is the `model` section (paper architecture) at
// `crop`: the all-reduced gradients are the paper's size, the compute per pair (crop/128)^2 of it.
struct DdpBenchOptions {
  // The `bodyslam` executable to launch; empty = this executable (tests name the built one).
  std::filesystem::path executable;
  int ranks = 2;       // R (the machine has 2 cores)
  int crop = 64;       // data.crop (paper: 128)
  int batch_size = 2;  // train.batch_size: pairs per step per rank
  int pool_size = 50;  // train.pool_size (per rank)
  int warmup = 2;      // steps excluded from the rate (start-up, first allocations)
  int steps = 6;       // timed steps after the warm-up
  int repeats = 1;     // rounds; each round runs the three configurations in turn
  int frames = 26;     // rendered frames (pairs = frames - 1)
  int width = 96;      // rendered frame size (>= crop)
  int height = 80;
  int64_t seed = 7;        // scene seed
  double timeout_s = 300;  // train.distributed.timeout_s

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `pose`: pose inference (encoder + pose tail of G_AB) through PoseEstimator.
struct PoseBenchOptions {
  // Pose file to time; empty = a randomly initialised network of the `model` section (paper size)
  // exported to the work folder, which the peer mirrors exactly.
  std::filesystem::path checkpoint;
  int crop = 128;                     // crop of the random network (a checkpoint has its own)
  std::vector<int> batches = {1, 8};  // pairs per call (infer's pose.batch is 8)
  int iters = 10;                     // calls per timed sample
  int warmup = 2;                     // untimed calls first
  int repeats = 5;                    // timed samples

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `depth`: ZoeDepth (official full-size architecture, random weights) forward pass.
struct DepthBenchOptions {
  zoe::Variant variant = zoe::Variant::kN;
  int height = 384;
  int width = 512;
  int warmup = 1;
  int repeats = 2;
  // Our rows, one per kernel precision (ZoeDepthImpl::SetPrecision): fp32 is the `ours` row; bf16
  // (the `bf16` entry) runs only on AVX512-BF16 CPUs and is reported as skipped elsewhere.
  std::vector<std::string> precisions = {"fp32", "bf16"};

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `tsdf`: TSDF integration and marching cubes, ours next to Open3D's ScalableTSDFVolume
// on the same rendered frames, poses and voxel size.
struct TsdfBenchOptions {
  int frames = 30;
  int width = 320;
  int height = 256;
  int64_t seed = 3;
  double voxel_size = 0.001;     // metres (map.voxel_size)
  double truncation_voxels = 4;  // truncation distance in voxels, both sides (Open3D sdf_trunc)
  double max_depth = 0.3;        // depth_trunc of Open3D, max_depth of ours
  // Ours with cos(incidence) weighting (infer's default) or without (Open3D's behaviour, so the
  // two meshes are comparable; the default here).
  bool incidence_weighting = false;
  int block_size = 8;             // ours (voxels per block edge)
  int o3d_block_resolution = 16;  // Open3D's volume_unit_resolution (its default)
  bool color = true;              // fuse colour (both)
  int warmup = 1;                 // untimed whole-sequence integrations first
  int repeats = 3;                // timed whole-sequence integrations (fresh volume each)

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `slam`: `infer` end to end (RunInfer) with the sequence depth backend and map, and in
// pose-only mode (depth.backend none), plus the cost-per-frame curves.
struct SlamBenchOptions {
  // The infer config; empty = configs/infer.yaml (current directory, else beside the
  // executable's parent folder). Its pose.checkpoint is used (the shipped cyclevo_synth.pt).
  std::filesystem::path infer_config;
  // Extra `key=value` overrides of the infer config (e.g. [scale.method=rgbd]).
  std::vector<std::string> overrides;
  int frames = 150;
  int width = 320;
  int height = 256;
  int64_t seed = 5;
  int warmup = 1;   // untimed runs first (per mode)
  int repeats = 3;  // timed runs (per mode)
  // Cost per frame vs sequence length (at curve_width x curve_height; one sequence rendered at the
  // longest length, prefixes of it) and vs resolution (at resolution_frames frames). Full mode.
  std::vector<int> curve_lengths = {100, 300};
  int curve_width = 160;
  int curve_height = 128;
  // Width, height pairs, flattened: [w0, h0, w1, h1, ...]. fx scales with the width.
  std::vector<int> resolutions = {160, 128, 320, 256};
  int resolution_frames = 100;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `peak`: dense matrix products of the same LibTorch, the machine's measured limit.
struct PeakBenchOptions {
  std::vector<int> sizes = {1024, 2048};  // square sgemm sizes (torch::mm, OpenBLAS)
  // Also a 1x1 convolution as the same GEMM (oneDNN) and the 3x3 256-channel 32x32 convolution.
  bool conv_kernels = true;
  int repeats = 5;

  void Visit(OptionVisitor& v);
  void Check() const;
};

struct BenchOptions {
  BenchCommonOptions bench;
  cyclevo::NetworkOptions model;  // the CycleVO architecture of `train` and `pose` (paper)
  TrainBenchOptions train;
  PoseBenchOptions pose;
  DepthBenchOptions depth;
  TsdfBenchOptions tsdf;
  SlamBenchOptions slam;
  PeakBenchOptions peak;
  DdpBenchOptions ddp;
  RuntimeOptions runtime;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// `--long`: the scaling curve (500..5000 frames, three resolutions) and more repeats.
std::vector<std::string> LongRunOverrides();

}  // namespace bodyslam::bench
