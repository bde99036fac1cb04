// The `ddp` stage: the rate read from metrics.csv, and a tiny real run of `bodyslam launch`.
#include <gtest/gtest.h>

#include <sstream>

#include "bodyslam/bench/bench.h"
#include "bodyslam/bench/process.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "support/test_support.h"

namespace bodyslam::bench {
namespace {
namespace fs = std::filesystem;

const char* kHeader =
    "step,epoch,lr,loss_G,adv_ab,adv_ba,cycle_img,cycle_pose,pose_rot,pose_trans,identity,"
    "loss_D_A,loss_D_B,pairs_per_s,seconds\n";

std::string Row(int step, double seconds) {
  return Str(step, ",0,0.0002,1,1,1,1,1,1,1,1,1,1,9,", seconds, "\n");
}

TEST(DdpRate, CountsOnlyTheStepsAfterTheWarmup) {
  const fs::path file = testing::TempDir("ddp_rate") / "metrics.csv";
  // Step 1 took 5 s (start-up), step 2 1.5 s, then 0.5, 0.25 and 1.0 s.
  WriteFileAtomic(file, std::string(kHeader) + Row(1, 5) + Row(2, 6.5) + Row(3, 7) + Row(4, 7.25) +
                            Row(5, 8.25));
  const TrainRate rate = TrainRateAfterWarmup(file, 2);
  EXPECT_EQ(rate.first_step, 3);
  EXPECT_EQ(rate.last_step, 5);
  ASSERT_EQ(rate.step_seconds.size(), 3u);
  EXPECT_DOUBLE_EQ(rate.step_seconds[0], 0.5);
  EXPECT_DOUBLE_EQ(rate.step_seconds[1], 0.25);
  EXPECT_DOUBLE_EQ(rate.step_seconds[2], 1.0);
  EXPECT_DOUBLE_EQ(rate.seconds, 1.75);
  const TrainRate one = TrainRateAfterWarmup(file, 1);
  EXPECT_EQ(one.step_seconds.size(), 4u);
  EXPECT_DOUBLE_EQ(one.seconds, 3.25);
  // Nothing after the warm-up, or a gap (log_every > 1), is an error naming the file.
  EXPECT_THROW(TrainRateAfterWarmup(file, 5), Error);
  WriteFileAtomic(file, std::string(kHeader) + Row(1, 5) + Row(3, 7));
  try {
    TrainRateAfterWarmup(file, 1);
    ADD_FAILURE() << "a gap was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(file.string() + ":3"), std::string::npos) << e.what();
  }
}

TEST(RunChild, CountsTheChildsCpuTimeWithItsWaitedForChildren) {
  // A shell that waits for a busy grandchild: its CPU time is the grandchild's.
  const ChildResult r =
      RunChild({"/bin/sh", "-c", "/bin/sh -c 'i=0; while [ $i -lt 300000 ]; do i=$((i+1)); done'"});
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_GT(r.cpu_seconds, 0.05);
  EXPECT_LT(r.cpu_seconds, 1.5 * r.seconds + 0.05);  // one busy process: at most one core
  EXPECT_LT(RunChild({"/bin/sh", "-c", "sleep 0.3"}).cpu_seconds, 0.1);
}

double LastColumn(const std::string& row, int from_end) {
  std::vector<std::string> cols;
  std::stringstream ss(row);
  for (std::string c; std::getline(ss, c, ',');) cols.push_back(c);
  return std::stod(cols.at(cols.size() - 1 - from_end));
}

TEST(DdpStage, TinyRunReportsRatesOfOneAndTwoRanks) {
  const fs::path dir = testing::TempDir("bench_ddp");
  BenchRequest request;
  request.stage = "ddp";
  BenchOptions& o = request.options;
  o.model.encoder_widths = {4, 8, 16};
  o.model.residual_blocks = 1;
  o.model.pose_conv_width = 16;
  o.model.pose_hidden = 8;
  o.model.discriminator.base_width = 4;
  o.model.discriminator.n_layers = 2;
  o.ddp.executable = fs::path(BODYSLAM_BINARY_DIR) / "bodyslam";
  o.ddp.crop = 32;
  o.ddp.batch_size = 2;
  o.ddp.pool_size = 2;
  o.ddp.warmup = 1;
  o.ddp.steps = 2;
  o.ddp.frames = 10;
  o.ddp.width = 48;
  o.ddp.height = 40;
  o.ddp.timeout_s = 60;
  o.runtime.threads = 1;
  o.bench.work_dir = dir / "work";
  request.json_out = dir / "bench.json";
  RunBench(request);
  const Json report = Json::parse(ReadFileToString(request.json_out));
  const Json& ddp = report.at("stages").at("ddp");
  EXPECT_EQ(ddp.at("config").at("crop").get<int>(), 32);
  EXPECT_EQ(ddp.at("config").at("model").at("encoder_widths"), Json({4, 8, 16}));
  const Json& runs = ddp.at("runs");
  ASSERT_EQ(runs.size(), 3u) << runs.dump(2);
  const struct {
    const char* name;
    int ranks, threads, global_batch;
  } expected[] = {{"ranks_1_threads_1", 1, 1, 2},
                  {"ranks_2_threads_1", 2, 1, 4},
                  {"ranks_1_threads_2", 1, 2, 4}};
  for (const auto& e : expected) {
    const Json& run = runs.at(e.name);
    EXPECT_EQ(run.at("ranks").get<int>(), e.ranks) << e.name;
    EXPECT_EQ(run.at("threads_per_rank").get<int>(), e.threads) << e.name;
    EXPECT_EQ(run.at("global_batch").get<int>(), e.global_batch) << e.name;
    EXPECT_EQ(run.at("cores_requested").get<int>(), e.ranks * e.threads) << e.name;
    EXPECT_GT(run.at("cores_used").at("median").get<double>(), 0.0) << e.name;
    EXPECT_EQ(run.at("pairs_per_s").at("n").get<int>(), 2) << e.name;  // 2 timed steps
    // Each timed step's rate is the global batch over its time.
    const Json& steps = run.at("step_s").at("samples");
    const Json& rates = run.at("pairs_per_s").at("samples");
    ASSERT_EQ(steps.size(), 2u) << e.name;
    for (size_t i = 0; i < steps.size(); ++i) {
      EXPECT_GT(steps[i].get<double>(), 0.0) << e.name;
      EXPECT_DOUBLE_EQ(rates[i].get<double>(), e.global_batch / steps[i].get<double>()) << e.name;
    }
  }
  const auto median = [&](const char* name) {
    return runs.at(name).at("pairs_per_s").at("median").get<double>();
  };
  EXPECT_DOUBLE_EQ(ddp.at("scaling_efficiency").get<double>(),
                   median("ranks_2_threads_1") / (2 * median("ranks_1_threads_1")));
  EXPECT_DOUBLE_EQ(ddp.at("ranks_over_threads").get<double>(),
                   median("ranks_2_threads_1") / median("ranks_1_threads_2"));
  EXPECT_DOUBLE_EQ(report.at("summary").at("ddp.scaling_efficiency").get<double>(),
                   ddp.at("scaling_efficiency").get<double>());
  EXPECT_FALSE(ddp.contains("speedup"));  // no peer: nothing here is ours vs a peer

  // The trainer itself counted 2 ranks x 2 pairs per step in the 2-rank run: its cumulative
  // pairs_per_s column is step x 4 / seconds.
  const std::string csv =
      ReadFileToString(dir / "work" / "ddp" / "round0_ranks_2_threads_1" / "metrics.csv");
  std::istringstream in(csv);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  EXPECT_EQ(std::stoi(last), 3) << csv;
  EXPECT_NEAR(LastColumn(last, 1), 3 * 4 / LastColumn(last, 0), 1e-3 * LastColumn(last, 1)) << csv;
}

}  // namespace
}  // namespace bodyslam::bench
