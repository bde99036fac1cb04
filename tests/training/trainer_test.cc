#include "bodyslam/training/trainer.h"

#include <torch/torch.h>
#include <unistd.h>

#include <fstream>
#include <sstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/video.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/training/ablation.h"
#include "support/test_support.h"
#include "support/tiny_training_data.h"

namespace bodyslam::training {
namespace {
namespace fs = std::filesystem;

// One small synthetic sequence shared by the tests of this file.
const fs::path& SyntheticSequence() { return testing::TinySyntheticSequence(14, /*seed=*/3); }

CycleVoTrainConfig TinyConfig() {
  CycleVoTrainConfig c = testing::TinyTrainConfig(SyntheticSequence());
  c.data.val = {SyntheticSequence()};
  c.train.batch_size = 2;
  c.train.steps = 6;
  c.train.pool_size = 4;
  c.train.sample_every = 3;
  c.train.checkpoint_every = 3;
  c.train.val_every = 3;
  return c;
}

std::vector<std::string> CsvRows(const fs::path& file) {
  std::istringstream in(ReadFileToString(file));
  std::vector<std::string> rows;
  std::string line;
  while (std::getline(in, line)) rows.push_back(line);
  return rows;
}

// The loss columns of a metrics.csv row (everything but the timing columns at the end).
std::string LossColumns(const std::string& row) {
  std::vector<std::string> cols;
  std::stringstream ss(row);
  std::string c;
  while (std::getline(ss, c, ',')) cols.push_back(c);
  std::string out;
  for (size_t i = 0; i + 2 < cols.size(); ++i) out += cols[i] + ",";
  return out;
}

TEST(Trainer, WritesTheRunLayout) {
  const fs::path run = testing::TempDir() / "run";
  TrainRequest request{run};
  const TrainSummary s = TrainCycleVo(TinyConfig(), request);
  EXPECT_EQ(s.final_step, 6);
  EXPECT_TRUE(fs::exists(run / "config.yaml"));
  EXPECT_TRUE(fs::exists(run / "metrics.csv"));
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "last.pt"));
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "step_0000003.pt"));
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "step_0000006.pt"));
  EXPECT_TRUE(fs::exists(run / "best.pt"));
  EXPECT_TRUE(fs::exists(run / "samples" / "step_0000003.png"));
  EXPECT_TRUE(s.has_validation);
  EXPECT_GT(s.last_validation.ate, 0);
  EXPECT_EQ(CsvRows(run / "metrics.csv").size(), 7u);  // header + 6 steps
  // The resolved config repeats the run.
  const auto again = LoadOptions<CycleVoTrainConfig>(ConfigSource::FromFile(run / "config.yaml"));
  EXPECT_EQ(again.model.encoder_widths, TinyConfig().model.encoder_widths);
}

TEST(Trainer, ResumeContinuesExactly) {
  const fs::path straight = testing::TempDir() / "straight";
  const fs::path split = testing::TempDir() / "split";
  TrainCycleVo(TinyConfig(), TrainRequest{straight});
  TrainRequest first{split};
  first.max_steps_this_run = 4;  // stops after step 4: last.pt at 4 (not a multiple of 3)
  EXPECT_EQ(TrainCycleVo(TinyConfig(), first).final_step, 4);
  TrainRequest second{split, /*resume=*/true};
  const TrainSummary s = TrainCycleVo(TinyConfig(), second);
  EXPECT_EQ(s.start_step, 4);
  EXPECT_EQ(s.final_step, 6);
  const auto a = CsvRows(straight / "metrics.csv");
  const auto b = CsvRows(split / "metrics.csv");
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 1; i < a.size(); ++i)
    EXPECT_EQ(LossColumns(a[i]), LossColumns(b[i])) << "row " << i;
  // Same final pose network: identical validation.
  const ValidationScore va =
      ValidatePoseFile(straight / "checkpoints" / "last.pt", {SyntheticSequence()});
  const ValidationScore vb =
      ValidatePoseFile(split / "checkpoints" / "last.pt", {SyntheticSequence()});
  EXPECT_DOUBLE_EQ(va.ate, vb.ate);
  EXPECT_DOUBLE_EQ(va.rre_deg, vb.rre_deg);
}

TEST(Trainer, ResumeWithoutCheckpointStartsFreshAndRefusesToOverwrite) {
  const fs::path run = testing::TempDir() / "run";
  CycleVoTrainConfig c = TinyConfig();
  c.train.steps = 2;
  TrainRequest resume{run, /*resume=*/true};
  EXPECT_EQ(TrainCycleVo(c, resume).start_step, 0);
  EXPECT_THROW(TrainCycleVo(c, TrainRequest{run}), UsageError);  // last.pt exists, no --resume
}

TEST(Trainer, StopFlagWritesACheckpoint) {
  const fs::path run = testing::TempDir() / "run";
  std::atomic<bool> stop{true};
  TrainRequest request{run};
  request.stop_flag = &stop;
  const TrainSummary s = TrainCycleVo(TinyConfig(), request);
  EXPECT_TRUE(s.interrupted);
  EXPECT_TRUE(fs::exists(run / "checkpoints" / "last.pt"));
}

TEST(Trainer, TrainsFromAVideoFile) {
  const fs::path dir = testing::TempDir();
  io::Sequence seq = io::Sequence::Open(SyntheticSequence());
  {
    io::VideoWriter writer(dir / "clip.mp4", 30, cv::Size(64, 48));
    for (size_t i = 0; i < seq.size(); ++i) writer.Write(seq.Rgb(i));
    writer.Close();
  }
  io::WriteIntrinsics(dir / "clip.mp4.intrinsics.yaml", seq.intrinsics());
  CycleVoTrainConfig c = TinyConfig();
  c.data.train = {dir / "clip.mp4", SyntheticSequence()};
  c.train.steps = 2;
  const TrainSummary s = TrainCycleVo(c, TrainRequest{dir / "run"});
  EXPECT_EQ(s.final_step, 2);
}

TEST(Trainer, OneStepsLowerTheLossOnAFixedBatch) {
  // Several Adam steps on the same pair lower the image-cycle loss (the trainer's own update).
  const fs::path run = testing::TempDir() / "run";
  CycleVoTrainConfig c = TinyConfig();
  c.data.train = {SyntheticSequence()};
  c.data.val.clear();
  c.train.steps = 30;
  c.train.batch_size = 13;  // all 13 pairs: every step sees the same batch (shuffled)
  c.train.lr = 1e-3;
  c.train.val_every = 0;
  TrainCycleVo(c, TrainRequest{run});
  const auto rows = CsvRows(run / "metrics.csv");
  auto cycle = [&](size_t row) {
    std::stringstream ss(rows[row]);
    std::string col;
    for (int i = 0; i <= 6; ++i) std::getline(ss, col, ',');
    return std::stod(col);
  };
  EXPECT_LT(cycle(rows.size() - 1), 0.8 * cycle(1)) << rows[1] << "\n" << rows.back();
}

TEST(Export, PoseFileMatchesTheCheckpointAndRejectsForeignFiles) {
  const fs::path dir = testing::TempDir();
  CycleVoTrainConfig c = TinyConfig();
  c.train.steps = 2;
  TrainCycleVo(c, TrainRequest{dir / "run"});
  models::ExportPoseNetwork(dir / "run" / "best.pt", dir / "pose.pt", false);
  const ValidationScore from_ckpt =
      ValidatePoseFile(dir / "run" / "best.pt", {SyntheticSequence()});
  const ValidationScore from_export = ValidatePoseFile(dir / "pose.pt", {SyntheticSequence()});
  EXPECT_DOUBLE_EQ(from_ckpt.ate, from_export.ate);
  // A file that is not a checkpoint.
  WriteFileAtomic(dir / "junk.pt", "not a checkpoint");
  try {
    models::PoseEstimator::Load(dir / "junk.pt");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.pt"), std::string::npos) << e.what();
  }
}

TEST(Export, ACheckpointWithTheDepthHeadLoadsAndExportsWithoutIt) {
  const fs::path dir = testing::TempDir();
  CycleVoTrainConfig c = TinyConfig();
  c.train.steps = 2;
  c.model.translate = cyclevo::Translate::kDepth;
  c.data.depth = DataDepth::kSequence;
  c.loss.photometric_weight = 1;
  c.model.depth_head = true;
  c.loss.depth_weight = 1;
  TrainCycleVo(c, TrainRequest{dir / "run"});
  models::ExportPoseNetwork(dir / "run" / "best.pt", dir / "pose.pt", false);
  const ValidationScore from_ckpt =
      ValidatePoseFile(dir / "run" / "best.pt", {SyntheticSequence()});
  const ValidationScore from_export = ValidatePoseFile(dir / "pose.pt", {SyntheticSequence()});
  EXPECT_DOUBLE_EQ(from_ckpt.ate, from_export.ate);
  // The head and its loss come together.
  c.loss.depth_weight = 0;
  EXPECT_THROW(c.Check(), ConfigError);
  c.model.depth_head = false;
  c.loss.depth_weight = 1;
  EXPECT_THROW(c.Check(), ConfigError);
}

TEST(Export, CheckpointOfAnotherArchitectureListsMismatches) {
  const fs::path dir = testing::TempDir();
  CycleVoTrainConfig c = TinyConfig();
  c.train.steps = 1;
  TrainCycleVo(c, TrainRequest{dir / "a"});
  CycleVoTrainConfig other = c;
  other.model.pose_hidden = 12;
  TrainRequest resume{dir / "a", /*resume=*/true};
  try {
    TrainCycleVo(other, resume);
    FAIL();
  } catch (const Error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("last.pt"), std::string::npos) << what;
    EXPECT_NE(what.find("mismatch G_AB.pose_tail.hidden.weight"), std::string::npos) << what;
  }
}

TEST(Ablate, ParsesSweeps) {
  const auto [key, values] = ParseSweep("data.train=[a,b],[c],d");
  EXPECT_EQ(key, "data.train");
  EXPECT_EQ(values, (std::vector<std::string>{"[a,b]", "[c]", "d"}));
  EXPECT_THROW(ParseSweep("loss.lambda2"), UsageError);
  EXPECT_THROW(ParseSweep("loss.lambda2=0,,1"), UsageError);
}

TEST(Ablate, TinySweepWritesAReportWithBothSettingsAndTests) {
  const fs::path dir = testing::TempDir();
  CycleVoTrainConfig c = TinyConfig();
  c.train.steps = 2;
  c.train.sample_every = 0;
  WriteFileAtomic(dir / "tiny.yaml", ToYaml(c));
  AblationRequest request;
  request.config = dir / "tiny.yaml";
  request.sweeps = {"loss.lambda2=0,1"};
  request.seeds = 2;
  request.out = dir / "abl";
  const AblationSummary s = RunAblation(request);
  ASSERT_EQ(s.settings.size(), 2u);
  EXPECT_EQ(s.runs.size(), 4u);
  EXPECT_TRUE(fs::exists(dir / "abl" / "loss.lambda2=0" / "seed_1" / "best.pt"));
  const std::string html = ReadFileToString(s.report);
  EXPECT_NE(html.find("loss.lambda2=0"), std::string::npos);
  EXPECT_NE(html.find("loss.lambda2=1"), std::string::npos);
  const std::string json = ReadFileToString(dir / "abl" / "summary.json");
  EXPECT_NE(json.find("p"), std::string::npos);
  EXPECT_NE(json.find("welch"), std::string::npos) << json.substr(0, 2000);
  // A second call reuses the finished runs.
  const auto before = fs::last_write_time(dir / "abl" / "loss.lambda2=1" / "seed_0" / "best.pt");
  RunAblation(request);
  EXPECT_EQ(before, fs::last_write_time(dir / "abl" / "loss.lambda2=1" / "seed_0" / "best.pt"));
  // Scored on a test set: one sample per run and sequence (the default), named in the report;
  // a test sequence the runs trained or were selected on is refused.
  const fs::path test = testing::TinySyntheticSequence(14, /*seed=*/4);
  request.test = {test};
  request.out = dir / "abl_test";
  RunAblation(request);
  EXPECT_NE(ReadFileToString(dir / "abl_test" / "report.html").find("1 test sequence"),
            std::string::npos);
  const std::string scored = ReadFileToString(dir / "abl_test" / "summary.json");
  EXPECT_NE(scored.find(test.filename().string()), std::string::npos) << scored.substr(0, 2000);
  request.test = {SyntheticSequence()};
  EXPECT_THROW(RunAblation(request), UsageError);
}

}  // namespace
}  // namespace bodyslam::training
