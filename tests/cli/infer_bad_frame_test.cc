// `bodyslam infer` on a sequence with bad frames in the middle (issue 8, point 2):
// input.on_bad_frame: fail (default) stops with exit 1 naming the frame (`rgb/000009.png`); skip
// goes on, names the frame on the console, lists it in log.txt, timing.json and
// OUT/skipped_frames.txt, writes no trajectory line (nor depth PNG) for it, and pairs the next good
// frame with the previous good one (checked with the exact ground-truth oracle: the poses after
// the gap are still right).
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/file_util.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "reliability_support.h"
#include "subprocess.h"
#include "support/test_support.h"

namespace bodyslam {
namespace {
namespace fs = std::filesystem;
using testing::ProcessResult;

constexpr double kOracleScale = 10.0;  // pose.groundtruth_scale: units per metre

// infer with the exact ground-truth oracle: pose-only (depth.backend none, fast), or with the
// sequence's depth and the map.
ProcessResult Infer(const fs::path& sequence, const fs::path& out, bool with_map,
                    std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"infer",
                                   "--config",
                                   (testing::SourceDir() / "configs" / "infer.yaml").string(),
                                   "--sequence",
                                   sequence.string(),
                                   "--out",
                                   out.string(),
                                   "--set",
                                   "pose.source=groundtruth",
                                   "--set",
                                   "pose.groundtruth_scale=" + std::to_string(kOracleScale),
                                   "--set",
                                   "runtime.threads=1",
                                   "--set",
                                   "map.preview_width=0"};
  if (with_map) {
    args.insert(args.end(), {"--set", "depth.backend=sequence"});
  } else {
    args.insert(args.end(), {"--set", "depth.backend=none", "--no-map"});
  }
  args.insert(args.end(), extra.begin(), extra.end());
  fs::create_directories(out.parent_path());
  return testing::RunBodyslam(args, out.string() + ".log");
}

void Truncate(const fs::path& file) {
  const std::string bytes = ReadFileToString(file);
  std::ofstream(file, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
}

// Checks OUT of a skip run: `skipped` (frame indices) have no trajectory line, the other frames
// have one each at their ground-truth timestamp, and (pose-only oracle, exact up to its scale)
// every position is the ground truth's relative to the first good frame times the oracle's scale.
void ExpectSkipOutputs(const fs::path& seq_dir, const fs::path& out,
                       const std::vector<size_t>& skipped, bool check_positions) {
  const io::Sequence seq = io::Sequence::Open(seq_dir);
  const io::Trajectory traj = io::ReadTumTrajectory(out / "trajectory.txt");
  ASSERT_EQ(traj.size(), seq.size() - skipped.size());
  std::vector<size_t> good;
  for (size_t i = 0; i < seq.size(); ++i)
    if (std::find(skipped.begin(), skipped.end(), i) == skipped.end()) good.push_back(i);
  const geometry::Pose3 origin_inv =
      geometry::InversePose(seq.groundtruth()[good[0]].world_from_cam);
  for (size_t j = 0; j < good.size(); ++j) {
    EXPECT_NEAR(traj[j].timestamp, seq.Timestamp(good[j]), 1e-6) << "line " << j + 1;
    if (!check_positions) continue;
    const Eigen::Vector3d truth =
        (origin_inv * seq.groundtruth()[good[j]].world_from_cam).translation() * kOracleScale;
    EXPECT_LT((traj[j].world_from_cam.translation() - truth).norm(), 1e-6 * (1 + truth.norm()))
        << "frame " << good[j];
  }
  std::string expected_list;
  for (size_t i : skipped) expected_list += seq.FrameName(i) + "\n";
  ASSERT_TRUE(fs::exists(out / "skipped_frames.txt"));
  EXPECT_EQ(ReadFileToString(out / "skipped_frames.txt"), expected_list);
  const std::string timing = ReadFileToString(out / "timing.json");
  const std::string log = ReadFileToString(out / "log.txt");
  for (size_t i : skipped) {
    EXPECT_MENTIONS(timing, "\"" + seq.FrameName(i) + "\"");
    EXPECT_MENTIONS(log, seq.FrameName(i));
  }
}

TEST(InferBadFrame, TruncatedFrameFailsByDefaultNamingItAndTheKey) {
  const fs::path dir = testing::TempDir("infer_bad_fail");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "seq");
  Truncate(seq / "rgb" / "000009.png");
  for (const bool explicit_fail : {false, true}) {
    const fs::path out = dir / (explicit_fail ? "out_fail" : "out_default");
    const ProcessResult r =
        Infer(seq, out, false,
              explicit_fail ? std::vector<std::string>{"--set", "input.on_bad_frame=fail"}
                            : std::vector<std::string>{});
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_MENTIONS(r.output, "rgb/000009.png");
    EXPECT_MENTIONS(r.output, "input.on_bad_frame");  // how to go on without it
    EXPECT_FALSE(fs::exists(out / "trajectory.txt"));
    EXPECT_FALSE(fs::exists(out / "skipped_frames.txt"));
  }
}

TEST(InferBadFrame, SkipLeavesTruncatedAndOtherSizeFramesOutAndRecordsThem) {
  const fs::path dir = testing::TempDir("infer_bad_skip");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "seq");
  Truncate(seq / "rgb" / "000009.png");
  cv::imwrite((seq / "rgb" / "000005.png").string(),
              cv::Mat(60, 80, CV_8UC3, cv::Scalar(90, 60, 30)));
  // Two bad frames in a row (10 after 9): one gap of three frames.
  Truncate(seq / "rgb" / "000010.png");
  const fs::path out = dir / "out";
  const ProcessResult r = Infer(seq, out, false, {"--set", "input.on_bad_frame=skip"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_MENTIONS(r.output, "rgb/000005.png");
  EXPECT_MENTIONS(r.output, "80x60");
  EXPECT_MENTIONS(r.output, "rgb/000009.png");
  EXPECT_MENTIONS(r.output, "rgb/000010.png");
  EXPECT_MENTIONS(r.output, "skipped");
  ExpectSkipOutputs(seq, out, {5, 9, 10}, /*check_positions=*/true);
}

TEST(InferBadFrame, SkipWithTheMapAndABadFirstFrame) {
  const fs::path dir = testing::TempDir("infer_bad_map");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "seq");
  Truncate(seq / "rgb" / "000000.png");
  Truncate(seq / "rgb" / "000007.png");
  const fs::path out = dir / "out";
  const ProcessResult r = Infer(seq, out, true, {"--set", "input.on_bad_frame=skip"});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_MENTIONS(r.output, "rgb/000000.png");
  EXPECT_MENTIONS(r.output, "rgb/000007.png");
  ExpectSkipOutputs(seq, out, {0, 7}, /*check_positions=*/false);
  // Depth PNGs of the good frames only; the map was built.
  EXPECT_FALSE(fs::exists(out / "depth" / "000000.png"));
  EXPECT_FALSE(fs::exists(out / "depth" / "000007.png"));
  EXPECT_TRUE(fs::exists(out / "depth" / "000001.png"));
  EXPECT_TRUE(fs::exists(out / "depth" / "000013.png"));
  EXPECT_TRUE(fs::exists(out / "mesh.ply"));
}

TEST(InferBadFrame, EveryFrameBadIsAnErrorEvenWhenSkipping) {
  const fs::path dir = testing::TempDir("infer_bad_all");
  const fs::path seq = reliability::CopySequence(reliability::TinySequence(dir), dir / "seq");
  for (const auto& entry : fs::directory_iterator(seq / "rgb")) Truncate(entry.path());
  const ProcessResult r = Infer(seq, dir / "out", false, {"--set", "input.on_bad_frame=skip"});
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_MENTIONS(r.output, "no frame of the sequence could be read");
}

TEST(InferBadFrame, AnUnknownPolicyIsAConfigErrorNamingTheKey) {
  const fs::path dir = testing::TempDir("infer_bad_key");
  const ProcessResult r = Infer(reliability::TinySequence(dir), dir / "out", false,
                                {"--set", "input.on_bad_frame=ignore"});
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_MENTIONS(r.output, "input.on_bad_frame");
}

}  // namespace
}  // namespace bodyslam
