#include "bodyslam/bench/bench_options.h"

#include <algorithm>

#include "bodyslam/core/error.h"
#include "bodyslam/core/precision.h"

namespace bodyslam::bench {

void BenchCommonOptions::Visit(OptionVisitor& v) {
  v.Field("peers", peers, "Run the peer scripts (bench/*.py: Python, Open3D) in the same run.");
  v.Field("python", python, "Interpreter of the peers (Debian's has python3-torch/open3d).");
  v.Field("peer_dir", peer_dir,
          "Folder of the peer scripts (cyclevo_peer.py, tsdf_peer.py, zoe_peer.py).\n"
          "Empty = bench/ of the current directory, else bench/ beside the executable's parent\n"
          "folder (the repository).");
  v.Field("work_dir", work_dir,
          "Scratch folder for rendered frames, meshes and peer outputs.\n"
          "Empty = a fresh temporary folder, removed at the end unless keep_work.");
  v.Field("keep_work", keep_work, "Keep the scratch folder (frames, meshes, peer outputs).");
  v.Field("isolate_stages", isolate_stages,
          "bench all: each stage in its own child process (per-stage peak RSS).\n"
          "Its peak RSS (ru_maxrss) is then its own; no stage inherits another's allocations.");
}
void BenchCommonOptions::Check() const {}

void TrainBenchOptions::Visit(OptionVisitor& v) {
  v.Field(
      "config", config,
      "A training config whose step to time instead (e.g. configs/cyclevo_vs.yaml).\n"
      "Its model, loss, data.crop, train.batch_size and Adam settings replace crop, batch_size\n"
      "and the paper's defaults; its data is not read (frames and depth are random).\n"
      "Empty = the paper's step at crop and batch_size.");
  v.Field("crop", crop, "Crop side (paper: 128).");
  v.Field("batch_size", batch_size, "Pairs per step (paper: 4).");
  v.Field("pool_size", pool_size, "Image pool of the discriminators (CycleGAN).");
  v.Field("warmup", warmup, "Untimed steps first.");
  v.Field("repeats", repeats, "Timed steps.");
  v.Enum("conv3x3", conv3x3, cyclevo::kConv3x3KernelNames,
         "Our 3x3 stride-1 convolutions (train.conv3x3): winograd or direct (as the peer).");
  v.Field("fast_layers", fast_layers,
          "Our CPU fast paths (train.fast_layers); false = LibTorch's layers, as the peer's.");
}
void TrainBenchOptions::Check() const {
  CheckOption(crop >= 16 && crop % 16 == 0, "crop", "must be a positive multiple of 16");
  CHECK_OPTION_GE(batch_size, 1);
  CHECK_OPTION_GE(pool_size, 0);
  CHECK_OPTION_GE(warmup, 0);
  CHECK_OPTION_GE(repeats, 1);
}

void PoseBenchOptions::Visit(OptionVisitor& v) {
  v.Field("checkpoint", checkpoint,
          "Pose file to time (empty = random network of `model`, paper size).\n"
          "The random network is exported to the work folder; the peer mirrors it exactly.");
  v.Field("crop", crop, "Crop of the random network (a checkpoint has its own).");
  v.Field("batches", batches, "Pairs per call, one measurement each (infer's pose.batch is 8).");
  v.Field("iters", iters, "Calls per timed sample.");
  v.Field("warmup", warmup, "Untimed calls first.");
  v.Field("repeats", repeats, "Timed samples.");
}
void PoseBenchOptions::Check() const {
  CheckOption(crop >= 16 && crop % 16 == 0, "crop", "must be a positive multiple of 16");
  CheckOption(!batches.empty(), "batches", "needs at least one batch size");
  CheckOption(std::all_of(batches.begin(), batches.end(), [](int b) { return b >= 1; }), "batches",
              "every batch size must be >= 1");
  CHECK_OPTION_GE(iters, 1);
  CHECK_OPTION_GE(warmup, 0);
  CHECK_OPTION_GE(repeats, 1);
}

void DepthBenchOptions::Visit(OptionVisitor& v) {
  v.Enum("variant", variant, zoe::kVariantNames, "ZoeDepth variant (ZoeD_N, ZoeD_K, ZoeD_NK).");
  v.Field("height", height, "Input height.");
  v.Field("width", width, "Input width.");
  v.Field("warmup", warmup, "Untimed forwards first.");
  v.Field("repeats", repeats, "Timed forwards.");
  v.Field("precisions", precisions,
          "Our rows by kernel precision: fp32 (the `ours` row) and/or bf16.\n"
          "One row per precision (ZoeDepthImpl::SetPrecision). bf16 runs only on AVX512-BF16\n"
          "CPUs and is reported as skipped elsewhere.");
}
void DepthBenchOptions::Check() const {
  CheckOption(!precisions.empty(), "precisions", "must name at least one of fp32, bf16");
  for (const auto& p : precisions)
    CheckOption(std::any_of(std::begin(kPrecisionNames), std::end(kPrecisionNames),
                            [&](const auto& n) { return p == n.name; }),
                "precisions", Str("unknown precision '", p, "' (fp32 or bf16)"));
  CheckOption(height >= 32 && width >= 32, "height", "height and width must be >= 32");
  CHECK_OPTION_GE(warmup, 0);
  CHECK_OPTION_GE(repeats, 1);
}

void TsdfBenchOptions::Visit(OptionVisitor& v) {
  v.Field("frames", frames, "Rendered frames integrated.");
  v.Field("width", width, "Frame width.");
  v.Field("height", height, "Frame height.");
  v.Field("seed", seed, "Scene seed of the rendered sequence.");
  v.Field("voxel_size", voxel_size, "Voxel size in metres (both; infer's map.voxel_size).");
  v.Field("truncation_voxels", truncation_voxels,
          "Truncation distance in voxels (both; Open3D's sdf_trunc).");
  v.Field("max_depth", max_depth,
          "Depths beyond this are ignored (both: Open3D's depth_trunc, our max_depth).");
  v.Field("incidence_weighting", incidence_weighting,
          "Ours with cos(incidence) weights (infer's default).\n"
          "false = Open3D's uniform weights, so the two meshes are comparable (the default here).");
  v.Field("block_size", block_size, "Ours: voxels per block edge.");
  v.Field("o3d_block_resolution", o3d_block_resolution,
          "Open3D: volume_unit_resolution (the default is Open3D's).");
  v.Field("color", color, "Fuse colour (both).");
  v.Field("warmup", warmup, "Untimed integrations of the sequence first.");
  v.Field("repeats", repeats, "Timed integrations of the sequence (a fresh volume each).");
}
void TsdfBenchOptions::Check() const {
  CHECK_OPTION_GE(frames, 1);
  CheckOption(width >= 16 && height >= 16, "width", "width and height must be >= 16");
  CHECK_OPTION_GT(voxel_size, 0);
  CHECK_OPTION_GE(truncation_voxels, 1);
  CHECK_OPTION_GT(max_depth, 0);
  CHECK_OPTION_GE(o3d_block_resolution, 2);
  CHECK_OPTION_GE(warmup, 0);
  CHECK_OPTION_GE(repeats, 1);
}

void SlamBenchOptions::Visit(OptionVisitor& v) {
  v.Field("infer_config", infer_config,
          "Infer config (empty = configs/infer.yaml).\n"
          "Empty looks in the current directory, else beside the executable's parent folder.\n"
          "Its pose.checkpoint is used (the shipped cyclevo_synth.pt).");
  v.Field("overrides", overrides,
          "Extra key=value overrides of the infer config (e.g. [scale.method=rgbd]).");
  v.Field("frames", frames, "Frames of the end-to-end runs.");
  v.Field("width", width, "Frame width of the end-to-end runs.");
  v.Field("height", height, "Frame height of the end-to-end runs.");
  v.Field("seed", seed, "Scene seed of the rendered sequences.");
  v.Field("warmup", warmup, "Untimed runs first (per mode).");
  v.Field("repeats", repeats, "Timed runs (per mode).");
  v.Field("curve_lengths", curve_lengths,
          "Sequence lengths of the cost-per-frame curve (full mode).\n"
          "One sequence is rendered at the longest length; the shorter ones are its prefixes.");
  v.Field("curve_width", curve_width, "Frame width of the length curve.");
  v.Field("curve_height", curve_height, "Frame height of the length curve.");
  v.Field("resolutions", resolutions,
          "Cost-per-frame curve by resolution (full mode): width, height pairs, flattened:\n"
          "[w0, h0, w1, h1, ...]. fx scales with the width.");
  v.Field("resolution_frames", resolution_frames, "Frames per resolution point.");
}
void SlamBenchOptions::Check() const {
  CHECK_OPTION_GE(frames, 2);
  CheckOption(width >= 64 && height >= 64, "width", "width and height must be >= 64");
  CHECK_OPTION_GE(warmup, 0);
  CHECK_OPTION_GE(repeats, 1);
  CheckOption(std::all_of(curve_lengths.begin(), curve_lengths.end(), [](int n) { return n >= 2; }),
              "curve_lengths", "every length must be >= 2");
  CheckOption(resolutions.size() % 2 == 0, "resolutions", "must list width, height pairs");
  CheckOption(std::all_of(resolutions.begin(), resolutions.end(), [](int n) { return n >= 64; }),
              "resolutions", "every width and height must be >= 64");
  CHECK_OPTION_GE(resolution_frames, 2);
}

void PeakBenchOptions::Visit(OptionVisitor& v) {
  v.Field("sizes", sizes, "Square sgemm sizes (torch::mm, OpenBLAS).");
  v.Field("conv_kernels", conv_kernels,
          "Also time oneDNN convolutions: a 1x1 as the same GEMM and the 3x3 256-channel 32x32\n"
          "one.");
  v.Field("repeats", repeats, "Timed products per size.");
}
void PeakBenchOptions::Check() const {
  CheckOption(!sizes.empty(), "sizes", "needs at least one size");
  CheckOption(std::all_of(sizes.begin(), sizes.end(), [](int n) { return n >= 16; }), "sizes",
              "every size must be >= 16");
  CHECK_OPTION_GE(repeats, 1);
}

void DdpBenchOptions::Visit(OptionVisitor& v) {
  v.Field("executable", executable,
          "bodyslam executable to launch (empty = this one; tests name the built one).");
  v.Field("ranks", ranks,
          "Ranks of the data-parallel run (compared with 1 rank); the default suits 2 cores.");
  v.Field("crop", crop, "data.crop of the runs (paper: 128).");
  v.Field("batch_size", batch_size, "Pairs per step per rank (train.batch_size).");
  v.Field("pool_size", pool_size, "Image pool of the discriminators (per rank).");
  v.Field("warmup", warmup, "Steps excluded from the rate (start-up, first allocations).");
  v.Field("steps", steps, "Timed steps after the warm-up.");
  v.Field("repeats", repeats, "Rounds; each round runs the three configurations in turn.");
  v.Field("frames", frames, "Rendered training frames (pairs = frames - 1).");
  v.Field("width", width, "Rendered frame width (>= crop).");
  v.Field("height", height, "Rendered frame height (>= crop).");
  v.Field("seed", seed, "Scene seed of the rendered sequence.");
  v.Field("timeout_s", timeout_s, "train.distributed.timeout_s of the runs.");
}
void DdpBenchOptions::Check() const {
  CHECK_OPTION_GE(ranks, 2);
  CheckOption(crop >= 16 && crop % 16 == 0, "crop", "must be a positive multiple of 16");
  CHECK_OPTION_GE(batch_size, 1);
  CHECK_OPTION_GE(pool_size, 0);
  CheckOption(warmup >= 1, "warmup", "must be >= 1 (the first step's time includes start-up)");
  CHECK_OPTION_GE(steps, 1);
  CHECK_OPTION_GE(repeats, 1);
  CheckOption(width >= crop && height >= crop, "width", "width and height must be >= crop");
  CheckOption(frames >= 2 * ranks * batch_size + 1, "frames",
              "needs at least 2 x ranks x batch_size + 1 frames (one global batch of pairs)");
  CHECK_OPTION_GT(timeout_s, 0);
}

void BenchOptions::Visit(OptionVisitor& v) {
  v.Section("bench", bench, "Shared settings of every stage.");
  v.Section("model", model, "CycleVO architecture of the train and pose stages (paper).");
  v.Section("train", train, "CycleVO training step vs bench/cyclevo_peer.py.");
  v.Section("pose", pose, "Pose inference vs bench/cyclevo_peer.py.");
  v.Section("depth", depth, "ZoeDepth forward vs bench/zoe_peer.py.");
  v.Section("tsdf", tsdf, "TSDF integration + marching cubes vs Open3D (bench/tsdf_peer.py).");
  v.Section("slam", slam, "infer end to end and its cost-per-frame curves.");
  v.Section("peak", peak, "Dense matrix products: the measured limit.");
  v.Section("ddp", ddp, "Data-parallel training pairs/s, 1 vs N ranks (bodyslam launch).");
  v.Section("runtime", runtime, "Threads (ours and the peers') and logging.");
}

void BenchOptions::Check() const {
  CheckSection("bench", bench);
  cyclevo::NetworkOptions checked = model;
  checked.crop = train.crop;
  CheckSection("model", checked);
  CheckSection("train", train);
  CheckSection("pose", pose);
  CheckSection("depth", depth);
  CheckSection("tsdf", tsdf);
  CheckSection("slam", slam);
  CheckSection("peak", peak);
  CheckSection("ddp", ddp);
  CheckSection("runtime", runtime);
}

std::vector<std::string> LongRunOverrides() {
  return {"slam.curve_lengths=[500,1000,2000,5000]",
          "slam.resolutions=[160,128,320,256,640,512]",
          "train.repeats=5",
          "pose.repeats=10",
          "depth.repeats=3",
          "tsdf.repeats=5",
          "tsdf.frames=100"};
}

}  // namespace bodyslam::bench
