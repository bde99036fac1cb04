// Bad input gets a clear error, never a crash or a silent wrong result (issue 8, point 2), at the
// command line: the exit status (2 usage/config, 1 other) and the message naming the file, the
// frame (`rgb/000009.png`), `path:line` or the key path. The readers' own unit tests (tests/io,
// tests/core, tests/training) cover the same cases in-process; here the whole command runs.
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/file_util.h"
#include "reliability_support.h"
#include "subprocess.h"
#include "support/test_support.h"

namespace bodyslam {
namespace {
namespace fs = std::filesystem;
using testing::ProcessResult;
using testing::RunBodyslam;

// `bodyslam infer` pose-only with the shipped pose checkpoint on `sequence`.
ProcessResult Infer(const fs::path& sequence, const fs::path& out,
                    std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {
      "infer",      "--config",        (testing::SourceDir() / "configs" / "infer.yaml").string(),
      "--sequence", sequence.string(), "--out",
      out.string(), "--set",           "depth.backend=none",
      "--no-map",   "--set",           "runtime.threads=1"};
  args.insert(args.end(), extra.begin(), extra.end());
  fs::create_directories(out.parent_path());
  return RunBodyslam(args, out.string() + ".log");
}

ProcessResult Train(const fs::path& config, const fs::path& out,
                    std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"train", "--config", config.string(), "--out", out.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return RunBodyslam(args, out.string() + ".log");
}

void Truncate(const fs::path& file) {
  const std::string bytes = ReadFileToString(file);
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
}

TEST(BadInput, MissingAndCorruptVideo) {
  const fs::path dir = testing::TempDir("video");
  const fs::path seq = reliability::TinySequence(dir);
  const fs::path missing = dir / "missing.mp4";
  ProcessResult r = Infer(missing, dir / "out_missing");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, missing.string());
  // Not a video at all, with its intrinsics beside it.
  const fs::path corrupt = dir / "corrupt.mp4";
  std::ofstream(corrupt, std::ios::binary) << std::string(4096, '\x17') << "not a video";
  fs::copy_file(seq / "intrinsics.yaml", dir / "corrupt.mp4.intrinsics.yaml");
  r = Infer(corrupt, dir / "out_corrupt");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, corrupt.string());
  const fs::path config = reliability::WriteTinyTrainConfig(dir, seq, 2, 2);
  r = Train(config, dir / "run_corrupt", {"--set", "data.train=[" + corrupt.string() + "]"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, corrupt.string());
  r = Train(config, dir / "run_missing", {"--set", "data.train=[" + missing.string() + "]"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_MENTIONS(r.output, missing.string());
}

TEST(BadInput, TruncatedFrameMidSequenceFailsOrIsSkippedNamingTheFrame) {
  const fs::path dir = testing::TempDir("truncated");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "bad_seq");
  Truncate(seq / "rgb" / "000009.png");
  // infer: fails naming the frame.
  ProcessResult r = Infer(seq, dir / "infer");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, "rgb/000009.png");
  // train, data.bad_frames: fail (default). 8 steps of 2 pairs visit all 13 pairs.
  const fs::path config = reliability::WriteTinyTrainConfig(dir, seq, 8, 8);
  r = Train(config, dir / "run_fail");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, "rgb/000009.png");
  // train, data.bad_frames: skip: finishes, logs the frame and records it.
  r = Train(config, dir / "run_skip", {"--set", "data.bad_frames=skip"});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_MENTIONS(r.output, "rgb/000009.png");
  ASSERT_TRUE(fs::exists(dir / "run_skip" / "skipped_frames.txt"));
  EXPECT_NE(ReadFileToString(dir / "run_skip" / "skipped_frames.txt").find("rgb/000009.png"),
            std::string::npos);
}

TEST(BadInput, FrameOfAnotherSizeIsNamed) {
  const fs::path dir = testing::TempDir("frame_size");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "bad_seq");
  cv::imwrite((seq / "rgb" / "000005.png").string(),
              cv::Mat(60, 80, CV_8UC3, cv::Scalar(90, 60, 30)));
  ProcessResult r = Infer(seq, dir / "infer");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, "rgb/000005.png");
  EXPECT_MENTIONS(r.output, "80x60");
  r = Train(reliability::WriteTinyTrainConfig(dir, seq, 8, 8), dir / "run");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, "rgb/000005.png");
}

TEST(BadInput, MissingOrInvalidIntrinsicsNameTheFileAndKey) {
  const fs::path dir = testing::TempDir("intrinsics");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "no_intr");
  fs::remove(seq / "intrinsics.yaml");
  ProcessResult r = Infer(seq, dir / "infer_missing");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, "intrinsics.yaml");
  const fs::path bad = reliability::CopySequence(reliability::TinySequence(dir), dir / "bad_intr");
  std::string text = ReadFileToString(bad / "intrinsics.yaml");
  const size_t fx = text.find("fx:");
  ASSERT_NE(fx, std::string::npos) << text;
  text = text.substr(0, fx) + "fx: -5\n" + text.substr(text.find('\n', fx) + 1);
  std::ofstream(bad / "intrinsics.yaml", std::ios::trunc) << text;
  r = Infer(bad, dir / "infer_bad");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, (bad / "intrinsics.yaml").string());
  EXPECT_MENTIONS(r.output, "fx");
}

TEST(BadInput, MalformedTrajectoryLinesAndNonUnitQuaternionsNamePathAndLine) {
  const fs::path dir = testing::TempDir("trajectory");
  const fs::path good = dir / "good.txt";
  std::ofstream(good) << "0 0 0 0 0 0 0 1\n0.1 0.1 0 0 0 0 0 1\n0.2 0.2 0 0 0 0 0 1\n";
  const fs::path malformed = dir / "malformed.txt";
  std::ofstream(malformed) << "# t tx ty tz qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 0.1 zero 0 0 0 0 1\n";
  ProcessResult r = RunBodyslam(
      {"eval", "traj", "--gt", good.string(), "--est", malformed.string()}, dir / "malformed.log");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, malformed.string() + ":3");
  const fs::path nonunit = dir / "nonunit.txt";
  std::ofstream(nonunit) << "0 0 0 0 0 0 0 1\n0.1 0.1 0 0 0 0 0 2\n0.2 0.2 0 0 0 0 0 1\n";
  r = RunBodyslam({"eval", "traj", "--gt", nonunit.string(), "--est", good.string()},
                  dir / "nonunit.log");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, nonunit.string() + ":2");
  EXPECT_MENTIONS(r.output, "non-unit quaternion");
  const fs::path kitti = dir / "kitti.txt";
  std::ofstream(kitti) << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1\n";
  r = RunBodyslam(
      {"eval", "traj", "--gt", kitti.string(), "--est", kitti.string(), "--format", "kitti"},
      dir / "kitti.log");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, kitti.string() + ":2");
  // A sequence's groundtruth.txt with a bad line: infer names it with its line.
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "bad_gt");
  std::string gt = ReadFileToString(seq / "groundtruth.txt");
  size_t pos = 0;
  for (int line = 0; line < 4; ++line) pos = gt.find('\n', pos) + 1;  // start of line 5
  gt.insert(pos, "oops ");
  std::ofstream(seq / "groundtruth.txt", std::ios::trunc) << gt;
  r = Infer(seq, dir / "infer");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, (seq / "groundtruth.txt").string() + ":5");
}

TEST(BadInput, YamlSyntaxErrorNamesFileAndLineWithExit2) {
  const fs::path dir = testing::TempDir("yaml");
  const fs::path config = dir / "broken.yaml";
  std::ofstream(config) << "data:\n  crop: 32\ntrain:\n  steps: [1, 2\n  seed: 0\n";
  const ProcessResult r = Train(config, dir / "run");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_MENTIONS(r.output, config.string() + ":");
  EXPECT_MENTIONS(r.output, "YAML syntax error");
  EXPECT_FALSE(fs::exists(dir / "run" / "checkpoints"));
}

TEST(BadInput, CheckpointOfAnotherModelListsTheMismatchedKeys) {
  const fs::path dir = testing::TempDir("other_model");
  const fs::path config =
      reliability::WriteTinyTrainConfig(dir, reliability::TinySequence(dir), 1, 1);
  ASSERT_EQ(Train(config, dir / "run").exit_code, 0);
  // Resuming with wider networks: every mismatched tensor is listed with both shapes.
  ProcessResult r =
      Train(config, dir / "run",
            {"--resume", "--set", "train.steps=2", "--set", "model.encoder_widths=[8,8,16]"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, (dir / "run" / "checkpoints" / "last.pt").string());
  EXPECT_MENTIONS(r.output, "does not fit the model");
  EXPECT_MENTIONS(r.output, "mismatch G_AB.");
  EXPECT_MENTIONS(r.output, "model expects [8");
  // A PyTorch state dict of some other network given as the pose checkpoint of infer.
  const fs::path foreign = testing::SourceDir() / "fuzz" / "corpus" / "checkpoint" / "linear.pt";
  r = Infer(reliability::TinySequence(dir), dir / "infer",
            {"--set", "pose.checkpoint=" + foreign.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_MENTIONS(r.output, foreign.string());
}

TEST(BadInput, OutOfRangeConfigValuesNameTheKeyWithExit2) {
  const fs::path dir = testing::TempDir("range");
  const fs::path seq = reliability::TinySequence(dir);
  const fs::path config = reliability::WriteTinyTrainConfig(dir, seq, 2, 2);
  ProcessResult r = Train(config, dir / "run_lambda", {"--set", "loss.lambda2=-1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_MENTIONS(r.output, "loss.lambda2");
  EXPECT_MENTIONS(r.output, "--set loss.lambda2=-1");
  // Crop larger than the 64x48 frames: names data.crop and the sequence.
  r = Train(config, dir / "run_crop", {"--set", "data.crop=128"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_MENTIONS(r.output, "data.crop");
  EXPECT_MENTIONS(r.output, seq.string());
  r = Infer(seq, dir / "infer", {"--set", "map.voxel_size=-0.001"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_MENTIONS(r.output, "map.voxel_size");
}

}  // namespace
}  // namespace bodyslam
