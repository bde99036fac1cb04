// `bodyslam convert` through CLI11 as main() runs it, and `bodyslam eval depth --preset
// hamlyn|scared` directly on converted data (cmd_convert.cc and cmd_eval.cc are compiled in).
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/exe/commands.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "support/test_support.h"
#include "test_data.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;

void RunCli(std::vector<std::string> args) {
  CLI::App app{"test", "bodyslam"};
  app.require_subcommand(1, 1);
  exe::RegisterConvert(app);
  exe::RegisterEval(app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  app.parse(reversed);
}

// A Hamlyn tracking folder whose depth spans 20-319 mm (so the 1-300 mm range matters).
fs::path MakeHamlyn(const fs::path& dir) {
  fs::create_directories(dir / "color");
  fs::create_directories(dir / "depth");
  for (int i = 0; i < 3; ++i) {
    cv::imwrite((dir / "color" / Str("000000000", i, ".png")).string(),
                testing::Pattern(20, 15, i));
    cv::Mat d(15, 20, CV_16UC1);
    for (int v = 0; v < 15; ++v)
      for (int u = 0; u < 20; ++u)
        d.at<uint16_t>(v, u) = static_cast<uint16_t>(20 + u * 15 + v + i);
    cv::imwrite((dir / "depth" / Str("000000000", i, ".png")).string(), d);
  }
  testing::WriteText(dir / "intrinsics.txt", "20 0 9.5\n0 20 7\n0 0 1\n");
  return dir;
}

TEST(ConvertCli, ConvertsWithAutoDetectionAndEvalDepthPresetsWork) {
  const fs::path root = testing::TempDir("cli");
  const fs::path src = MakeHamlyn(root / "rectified05");
  const fs::path seq = root / "seq";
  RunCli({"convert", "--in", src.string(), "--out", seq.string()});
  ASSERT_TRUE(fs::is_regular_file(seq / "config.yaml"));
  ASSERT_TRUE(fs::is_regular_file(seq / "source.yaml"));
  const io::Sequence s = io::Sequence::Open(seq);
  ASSERT_EQ(s.size(), 3u);

  // Predictions at twice the true depth (as float .tiff, metres): with the preset's per-image
  // median scaling every error vanishes; without it abs_rel = 1.
  const fs::path pred = root / "pred";
  fs::create_directories(pred);
  for (size_t i = 0; i < s.size(); ++i) {
    cv::Mat p = s.Depth(i) * 2.0;
    cv::imwrite((pred / Str("00000", i, ".tiff")).string(), p);
  }
  for (const char* preset : {"hamlyn", "scared"}) {
    const fs::path json = root / Str(preset, ".json");
    RunCli({"eval", "depth", "--gt", seq.string(), "--pred", pred.string(), "--preset", preset,
            "--json", json.string()});
    const auto j = nlohmann::json::parse(ReadFileToString(json));
    EXPECT_EQ(j["n_images"], 3) << preset;
    EXPECT_LT(j["abs_rel"].get<double>(), 1e-6) << preset;
    EXPECT_NEAR(j["a1"].get<double>(), 1.0, 1e-12) << preset;
  }
  // Without median scaling: monodepth2's errors with predictions clamped to the preset's
  // 1-300 mm, computed here from the converted ground truth.
  double abs_rel = 0;
  for (size_t i = 0; i < s.size(); ++i) {
    const cv::Mat g = s.Depth(i);
    double sum = 0;
    int n = 0;
    for (int v = 0; v < g.rows; ++v) {
      for (int u = 0; u < g.cols; ++u) {
        const double gt = g.at<float>(v, u);
        if (!(gt > 1e-3 && gt < 0.3)) continue;
        const double p = std::min(2.0 * static_cast<float>(gt), 0.3);
        sum += std::abs(gt - p) / gt;
        ++n;
      }
    }
    abs_rel += sum / n / s.size();
  }
  ASSERT_GT(abs_rel, 0.5);
  const fs::path raw = root / "raw.json";
  RunCli({"eval", "depth", "--gt", seq.string(), "--pred", pred.string(), "--preset", "hamlyn",
          "--no-median-scale", "--json", raw.string()});
  EXPECT_NEAR(nlohmann::json::parse(ReadFileToString(raw))["abs_rel"].get<double>(), abs_rel, 1e-5);
}

TEST(ConvertCli, EvalTrajOnConvertedGroundTruth) {
  // A C3VD folder converted with intrinsics given as a --set list; eval traj of the converted
  // ground truth against a scaled, shifted copy (Sim(3) alignment recovers it exactly).
  const fs::path root = testing::TempDir("cli_traj");
  const fs::path src = root / "trans_t1_a";
  fs::create_directories(src);
  const auto motion = testing::Motion(6);
  std::string poses;
  for (int i = 0; i < 6; ++i) {
    cv::imwrite((src / Str(i, "_color.png")).string(), testing::Pattern(16, 12, i));
    Eigen::Matrix4d T = motion[i].matrix();
    T.topRightCorner<3, 1>() *= 1000.0;  // mm
    std::string line;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        line += (line.empty() ? "" : ",") + Str(std::setprecision(17), T(r, c));
    poses += line + "\n";
  }
  testing::WriteText(src / "pose.txt", poses);
  const fs::path seq = root / "seq";
  RunCli({"convert", "--from", "c3vd", "--in", src.string(), "--out", seq.string(), "--set",
          "c3vd.pinhole=[12, 12, 7.5, 5.5]"});
  io::Trajectory est = io::ReadTumTrajectory(seq / "groundtruth.txt");
  ASSERT_EQ(est.size(), 6u);
  for (auto& p : est)
    p.world_from_cam.translation() =
        0.5 * p.world_from_cam.translation() + Eigen::Vector3d(1, 2, 3);
  io::WriteTumTrajectory(root / "est.txt", est);
  const fs::path json = root / "traj.json";
  RunCli({"eval", "traj", "--gt", (seq / "groundtruth.txt").string(), "--est",
          (root / "est.txt").string(), "--align", "sim3", "--json", json.string()});
  const auto j = nlohmann::json::parse(ReadFileToString(json));
  EXPECT_EQ(j["pairs"], 6);
  EXPECT_NEAR(j["scale"].get<double>(), 2.0, 1e-9);
  EXPECT_LT(j["ate"]["rmse"].get<double>(), 1e-9);
  // The converted poses are the written ones, in metres.
  const io::Trajectory gt = io::ReadTumTrajectory(seq / "groundtruth.txt");
  EXPECT_LT((gt[5].world_from_cam.translation() - motion[5].translation()).norm(), 1e-9);
}

TEST(ConvertCli, UsageErrors) {
  const fs::path root = testing::TempDir("cli_bad");
  EXPECT_THROW(
      RunCli({"convert", "--from", "kitti", "--in", root.string(), "--out", (root / "o").string()}),
      UsageError);
  EXPECT_THROW(RunCli({"convert", "--in", root.string(), "--out", (root / "o").string()}),
               UsageError);
  EXPECT_THROW(RunCli({"convert", "--from", "hamlyn", "--in", root.string()}), UsageError);
  EXPECT_THROW(RunCli({"convert", "--from", "c3vd", "--in", root.string(), "--out",
                       (root / "o").string(), "--set", "stride=0"}),
               ConfigError);
}

}  // namespace
}  // namespace bodyslam
