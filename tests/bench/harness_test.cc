#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "bodyslam/bench/bench.h"
#include "bodyslam/bench/process.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam::bench {
namespace {
namespace fs = std::filesystem;

TEST(PeakRss, ResetAttributesAnAllocationToItsMeasurement) {
  const PeakRssScope scope;
  ASSERT_STREQ(scope.method(), "vmhwm_reset");
  constexpr size_t kBytes = 200u << 20;
  {
    std::vector<char> block(kBytes);
    std::memset(block.data(), 1, block.size());  // touch every page
    ASSERT_EQ(block[kBytes / 2], 1);
  }
  // The block is freed again, but the peak since the reset saw it.
  EXPECT_GT(scope.PeakMb() - scope.rss_before_mb(), 150.0);
  const PeakRssScope after;  // a new measurement starts from the current RSS
  EXPECT_LT(after.PeakMb() - after.rss_before_mb(), 50.0);
}

TEST(RunChild, ReturnsStatusOutputAndEnvironment) {
  const ChildResult r =
      RunChild({"/bin/sh", "-c", "echo \"value=$BENCH_TEST_VAR\"; exit 3"}, {"BENCH_TEST_VAR=42"});
  EXPECT_EQ(r.exit_code, 3);
  EXPECT_EQ(r.output, "value=42\n");
  EXPECT_GT(r.max_rss_mb, 0.0);
  EXPECT_EQ(RunChild({"/nonexistent/program"}).exit_code, 127);
}

TEST(Summary, CollectsSpeedupsAndPeakFractionsByPath) {
  const Json stages = Json::parse(R"({
    "train": {"speedup": 1.5, "peak_fraction": 0.2, "ours": {"peak_fraction": 0.2}},
    "pose": {"batch_1": {"speedup": 2.0, "peer": {"speedup": 9}}, "flops": 3},
    "tsdf": {"integrate": {"speedup": 4.0}, "mesh": {}}})");
  const Json summary = CollectSummary(stages);
  EXPECT_EQ(summary.size(), 4u);
  EXPECT_DOUBLE_EQ(summary.at("train.speedup").get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(summary.at("train.peak_fraction").get<double>(), 0.2);
  EXPECT_DOUBLE_EQ(summary.at("pose.batch_1.speedup").get<double>(), 2.0);
  EXPECT_DOUBLE_EQ(summary.at("tsdf.integrate.speedup").get<double>(), 4.0);
}

bool HavePython() {
  return fs::exists("/usr/bin/python3") &&
         RunChild({"/usr/bin/python3", "-c", "import torch, open3d"}).exit_code == 0;
}

// A tiny CycleVO so a step takes milliseconds.
BenchOptions TinyOptions(const fs::path& work) {
  BenchOptions o;
  o.model.encoder_widths = {8, 16, 32};
  o.model.residual_blocks = 2;
  o.model.pose_conv_width = 32;
  o.model.pose_hidden = 32;
  o.model.discriminator.base_width = 8;
  o.model.discriminator.n_layers = 2;
  o.train.crop = 32;
  o.train.batch_size = 2;
  o.train.warmup = 1;
  o.train.repeats = 2;
  o.pose.crop = 32;
  o.pose.batches = {1, 3};
  o.pose.iters = 2;
  o.pose.warmup = 1;
  o.pose.repeats = 2;
  o.peak.sizes = {64};
  o.peak.conv_kernels = false;
  o.peak.repeats = 2;
  o.runtime.threads = 1;
  o.bench.peer_dir = testing::SourceDir() / "bench";
  o.bench.work_dir = work;
  o.bench.peers = HavePython();
  return o;
}

TEST(Harness, TinyTrainRunWritesTheReportSchema) {
  const fs::path dir = testing::TempDir("bench_train");
  BenchRequest request;
  request.stage = "train";
  request.options = TinyOptions(dir / "work");
  request.json_out = dir / "bench.json";
  RunBench(request);
  const Json report = Json::parse(ReadFileToString(request.json_out));
  EXPECT_EQ(report.at("schema"), "bodyslam.bench/1");
  EXPECT_TRUE(fs::exists(dir / "config.yaml"));
  EXPECT_GT(report.at("peak_gflops").get<double>(), 0.0);  // measured first for peak_fraction
  const Json& train = report.at("stages").at("train");
  const Json& ours = train.at("ours");
  EXPECT_GT(ours.at("step_s").at("median").get<double>(), 0.0);
  EXPECT_EQ(ours.at("step_s").at("n").get<int>(), 2);
  EXPECT_LE(ours.at("step_s").at("min").get<double>(),
            ours.at("step_s").at("median").get<double>());
  EXPECT_GT(ours.at("flops_per_step").get<double>(), 0.0);
  EXPECT_TRUE(ours.at("peak_fraction").is_number());
  EXPECT_GT(ours.at("peak_rss_mb").get<double>(), 0.0);
  EXPECT_GT(ours.at("params").at("generator").get<int64_t>(), 0);
  if (!request.options.bench.peers) GTEST_SKIP() << "/usr/bin/python3 has no torch/open3d";
  // The peer mirrors the architecture: the same parameter counts, side by side.
  EXPECT_TRUE(train.at("params_equal").get<bool>()) << train.dump(2);
  EXPECT_GT(train.at("speedup").get<double>(), 0.0);
  EXPECT_GT(train.at("peer").at("step_s").at("median").get<double>(), 0.0);
  EXPECT_DOUBLE_EQ(report.at("summary").at("train.speedup").get<double>(),
                   train.at("speedup").get<double>());
}

// train.config: the step of a training config (here the view-synthesis preset at test size):
// its crop, batch and objective, with random depth, and the peer running the same objective.
TEST(Harness, TrainConfigTimesThatConfigsStep) {
  const fs::path dir = testing::TempDir("bench_train_vs");
  BenchRequest request;
  request.stage = "train";
  request.options = TinyOptions(dir / "work");
  request.options.train.config = (testing::SourceDir() / "configs/cyclevo_vs_tiny.yaml").string();
  request.peak_gflops = 1.0;
  request.json_out = dir / "bench.json";
  const Json report = RunBench(request);
  const Json& train = report.at("stages").at("train");
  EXPECT_EQ(train.at("objective"), "cyclevo_vs_tiny.yaml");
  EXPECT_EQ(train.at("crop").get<int>(), 48);       // data.crop of the config
  EXPECT_EQ(train.at("batch_size").get<int>(), 4);  // train.batch_size of the config
  EXPECT_MENTIONS(train.at("what").get<std::string>(), "translate depth");
  EXPECT_GT(train.at("ours").at("step_s").at("median").get<double>(), 0.0);
  if (!request.options.bench.peers) GTEST_SKIP() << "/usr/bin/python3 has no torch/open3d";
  EXPECT_TRUE(train.at("params_equal").get<bool>()) << train.dump(2);
  EXPECT_GT(train.at("speedup").get<double>(), 0.0);
}

TEST(Harness, TinyPoseRunHasOneEntryPerBatch) {
  const fs::path dir = testing::TempDir("bench_pose");
  BenchRequest request;
  request.stage = "pose";
  request.options = TinyOptions(dir / "work");
  request.peak_gflops = 1.0;  // as a parent would pass it: no peak measured here
  request.json_out = dir / "bench.json";
  const Json report = RunBench(request);
  EXPECT_FALSE(report.at("stages").contains("peak"));
  const Json& pose = report.at("stages").at("pose");
  for (const char* key : {"batch_1", "batch_3"}) {
    const Json& entry = pose.at(key);
    const double ms = entry.at("ours").at("ms_per_frame").at("median").get<double>();
    EXPECT_GT(ms, 0.0);
    // peak_fraction = GFLOP/s over the given peak of 1 GFLOP/s.
    EXPECT_NEAR(entry.at("peak_fraction").get<double>(),
                pose.at("flops_per_pair").get<double>() / (ms / 1000.0) / 1e9, 1e-9);
    if (request.options.bench.peers) EXPECT_GT(entry.at("speedup").get<double>(), 0.0);
  }
  if (request.options.bench.peers) {
    EXPECT_TRUE(pose.at("params_equal").get<bool>()) << pose.dump(2);
  } else {
    EXPECT_TRUE(pose.at("batch_1").at("peer").contains("absent"));
    EXPECT_FALSE(pose.at("batch_1").contains("speedup"));  // no side-by-side, no speedup
  }
}

TEST(Harness, TinyTsdfRunAgreesWithOpen3d) {
  if (!HavePython()) GTEST_SKIP() << "/usr/bin/python3 has no torch/open3d";
  const fs::path dir = testing::TempDir("bench_tsdf");
  BenchRequest request;
  request.stage = "tsdf";
  request.options = TinyOptions(dir / "work");
  request.options.tsdf.frames = 4;
  request.options.tsdf.width = 128;
  request.options.tsdf.height = 96;
  request.options.tsdf.voxel_size = 0.002;
  request.options.tsdf.warmup = 0;
  request.options.tsdf.repeats = 1;
  const Json report = RunBench(request);
  const Json& tsdf = report.at("stages").at("tsdf");
  EXPECT_GT(tsdf.at("integrate").at("speedup").get<double>(), 0.0);
  EXPECT_GT(tsdf.at("mesh").at("speedup").get<double>(), 0.0);
  EXPECT_GT(tsdf.at("ours").at("mesh_triangles").get<int64_t>(), 100);
  // Same frames, poses, voxel size and truncation: the two surfaces agree within a voxel.
  const Json& d = tsdf.at("mesh_distance_voxels");
  EXPECT_LT(d.at("ours_to_open3d").at("median").get<double>(), 1.0) << d.dump(2);
  EXPECT_LT(d.at("open3d_to_ours").at("median").get<double>(), 1.0) << d.dump(2);
}

}  // namespace
}  // namespace bodyslam::bench
