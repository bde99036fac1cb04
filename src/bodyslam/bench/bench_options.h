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
  bool peers = true;
  std::filesystem::path python = "/usr/bin/python3";
  std::filesystem::path peer_dir;
  std::filesystem::path work_dir;
  bool keep_work = false;
  bool isolate_stages = true;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `train`: one CycleVO training step (both generators, both discriminators, three Adam
// updates) at the paper's configuration, ours next to bench/cyclevo_peer.py.
struct TrainBenchOptions {
  std::string config;
  int crop = 128;
  int batch_size = 4;
  int pool_size = 50;
  int warmup = 1;
  int repeats = 3;
  cyclevo::Conv3x3Kernel conv3x3 = cyclevo::Conv3x3Kernel::kWinograd;
  bool fast_layers = true;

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
  std::filesystem::path executable;
  int ranks = 2;
  int crop = 64;
  int batch_size = 2;
  int pool_size = 50;
  int warmup = 2;
  int steps = 6;
  int repeats = 1;
  int frames = 26;
  int width = 96;
  int height = 80;
  int64_t seed = 7;
  double timeout_s = 300;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `pose`: pose inference (encoder + pose tail of G_AB) through PoseEstimator.
struct PoseBenchOptions {
  std::filesystem::path checkpoint;
  int crop = 128;
  std::vector<int> batches = {1, 8};
  int iters = 10;
  int warmup = 2;
  int repeats = 5;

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
  double voxel_size = 0.001;
  double truncation_voxels = 4;
  double max_depth = 0.3;
  bool incidence_weighting = false;
  int block_size = 8;
  int o3d_block_resolution = 16;
  bool color = true;
  int warmup = 1;
  int repeats = 3;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `slam`: `infer` end to end (RunInfer) with the sequence depth backend and map, and in
// pose-only mode (depth.backend none), plus the cost-per-frame curves.
struct SlamBenchOptions {
  std::filesystem::path infer_config;
  std::vector<std::string> overrides;
  int frames = 150;
  int width = 320;
  int height = 256;
  int64_t seed = 5;
  int warmup = 1;
  int repeats = 3;
  std::vector<int> curve_lengths = {100, 300};
  int curve_width = 160;
  int curve_height = 128;
  std::vector<int> resolutions = {160, 128, 320, 256};
  int resolution_frames = 100;

  void Visit(OptionVisitor& v);
  void Check() const;
};

// Section `peak`: dense matrix products of the same LibTorch, the machine's measured limit.
struct PeakBenchOptions {
  std::vector<int> sizes = {1024, 2048};
  bool conv_kernels = true;
  int repeats = 5;

  void Visit(OptionVisitor& v);
  void Check() const;
};

struct BenchOptions {
  BenchCommonOptions bench;
  cyclevo::NetworkOptions model;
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
