// `bodyslam infer` on a user's own video (issue 18): configs/infer_video.yaml on an mp4 with no
// depth folder, depth from ZoeDepth (the tiny ZoeD_N checkpoint of ../shared/fixtures/zoe, random
// weights: the loop must run through, not be accurate); without weights, exit 2 and a message that
// says where they come from; and scripts/get_weights.sh against a local mirror.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/io/trajectory.h"
#include "subprocess.h"
#include "support/test_support.h"

namespace bodyslam {
namespace {
namespace fs = std::filesystem;
using testing::ProcessResult;

constexpr int kFrames = 10;

// A synthetic sequence rendered as a video: DIR/colon.mp4 + DIR/colon.intrinsics.yaml, nothing
// else (no depth/, no groundtruth.txt): what a user has.
fs::path MakeVideo(const fs::path& dir) {
  const fs::path render = dir / "render";
  const ProcessResult synth = testing::RunBodyslam(
      {"synth", "--out", render.string(), "--frames", std::to_string(kFrames), "--seed", "11",
       "--width", "160", "--height", "128", "--set", "sim.fx=90", "--set", "sim.fy=90", "--video"},
      dir / "synth.log");
  EXPECT_EQ(synth.exit_code, 0) << synth.output;
  const fs::path video_dir = dir / "video";
  fs::create_directories(video_dir);
  fs::copy_file(render / "rgb.mp4", video_dir / "colon.mp4");
  fs::copy_file(render / "intrinsics.yaml", video_dir / "colon.intrinsics.yaml");
  return video_dir / "colon.mp4";
}

std::vector<std::string> InferVideoArgs(const fs::path& video, const fs::path& out) {
  return {"infer",
          "--config",
          (testing::SourceDir() / "configs" / "infer_video.yaml").string(),
          "--sequence",
          video.string(),
          "--out",
          out.string(),
          "--set",
          "runtime.threads=1"};
}

TEST(InferVideo, ZoeDepthOnAnMp4WithNoDepthFolder) {
  BODYSLAM_REQUIRE_SHARED(shared);
  const fs::path tiny = shared / "fixtures" / "zoe" / "tiny_ZoeD_N";
  if (!fs::exists(tiny / "tiny_ZoeD_N.pt")) GTEST_SKIP() << tiny << " is absent: skipping";
  const fs::path dir = testing::TempDir("infer_video");
  const fs::path video = MakeVideo(dir);
  ASSERT_FALSE(fs::exists(video.parent_path() / "depth"));
  const fs::path out = dir / "out";
  std::vector<std::string> args = InferVideoArgs(video, out);
  args.insert(args.end(), {"--depth-weights", (tiny / "tiny_ZoeD_N.pt").string(), "--set",
                           "depth.zoe.config=" + (tiny / "config.json").string()});
  const ProcessResult r = testing::RunBodyslam(args, dir / "infer.log");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_MENTIONS(ReadFileToString(out / "log.txt"), "depth: zoe ZoeD_N");

  // A pose for every frame, at the video's timestamps (i / fps).
  const io::Trajectory traj = io::ReadTumTrajectory(out / "trajectory.txt");
  ASSERT_EQ(traj.size(), static_cast<size_t>(kFrames));
  for (size_t i = 0; i < traj.size(); ++i) EXPECT_NEAR(traj[i].timestamp, i / 30.0, 1e-6);
  // Every frame's depth feeds the scale measurement, so every frame has a depth map.
  for (int i = 0; i < kFrames; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "%06d.png", i);
    EXPECT_TRUE(fs::exists(out / "depth" / name)) << name;
  }
  EXPECT_TRUE(fs::exists(out / "mesh.ply"));

  // The lengths came from the first depth map (scene_lengths: first_depth), and config.yaml says
  // which were used.
  const nlohmann::json timing = nlohmann::json::parse(ReadFileToString(out / "timing.json"));
  const nlohmann::json& lengths = timing.at("scene_lengths");
  EXPECT_EQ(lengths.at("mode"), "first_depth");
  const double median = lengths.at("first_depth_median_m").get<double>();
  ASSERT_GT(median, 0);
  EXPECT_NEAR(lengths.at("voxel_size_m").get<double>(), median / 30, 1e-9 * median);
  EXPECT_NEAR(lengths.at("max_depth_m").get<double>(),
              3 * lengths.at("first_depth_p99_m").get<double>(), 1e-9);
  EXPECT_MENTIONS(ReadFileToString(out / "config.yaml"),
                  Str("voxel_size: ", lengths.at("voxel_size_m").get<double>()).substr(0, 16));

  // The run report, with every section and the depth samples.
  const std::string report = ReadFileToString(out / "report.html");
  for (const char* id : {"summary", "accuracy", "trajectory", "depth", "mesh", "viewer", "timing"})
    EXPECT_MENTIONS(report, Str("<section id=\"", id, "\">"));
  EXPECT_MENTIONS(report, "no ground truth");
  EXPECT_MENTIONS(report, "<figure><img");
  EXPECT_MENTIONS(report, "THREE.OrbitControls");
}

TEST(InferVideo, WithoutWeightsExitsTwoSayingWhereTheyComeFrom) {
  const fs::path dir = testing::TempDir("infer_video_noweights");
  // No video is needed: the depth backend is checked before the first frame is read.
  const fs::path video = dir / "colon.mp4";
  {
    std::ofstream(video) << "not read";
    std::ofstream(dir / "colon.intrinsics.yaml")
        << "width: 160\nheight: 128\nfx: 90\nfy: 90\ncx: 79.5\ncy: 63.5\nfps: 30\n";
  }
  for (const std::string& weights :
       {std::string("''"), (dir / "missing" / "ZoeD_M12_N.pt").string()}) {
    std::vector<std::string> args = InferVideoArgs(video, dir / "out");
    args.insert(args.end(), {"--set", "depth.weights=" + weights});
    const ProcessResult r = testing::RunBodyslam(args, dir / "infer.log");
    EXPECT_EQ(r.exit_code, 2) << r.output;
    EXPECT_MENTIONS(r.output, "depth.weights");
    EXPECT_MENTIONS(r.output, "scripts/get_weights.sh");
    EXPECT_MENTIONS(r.output, "ZoeD_M12_N.pt");
    if (weights != "''") EXPECT_MENTIONS(r.output, weights);
  }
}

// scripts/get_weights.sh with a file:// mirror, its own checksum list and destination.
struct WeightsRun {
  int exit_code = -1;
  std::string output;
};
WeightsRun GetWeights(const fs::path& mirror, const fs::path& sums, const fs::path& dest) {
  const fs::path log = dest.parent_path() / "get_weights.log";
  const std::string command =
      Str("BODYSLAM_WEIGHTS_URL='file://", mirror.string(), "' BODYSLAM_WEIGHTS_SHA256='",
          sums.string(), "' BODYSLAM_WEIGHTS_DIR='", dest.string(), "' bash '",
          (testing::SourceDir() / "scripts" / "get_weights.sh").string(), "' N > '", log.string(),
          "' 2>&1");
  const int status = std::system(command.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, ReadFileToString(log)};
}

std::vector<std::string> Listing(const fs::path& dir) {
  std::vector<std::string> names;
  if (fs::exists(dir))
    for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

constexpr const char* kContent = "bodyslam get_weights test\n";
// sha256sum of kContent.
constexpr const char* kSha256 = "30f03002553e414add91a484212e4df120b2a0b265033ee5a583071d8d02b1a6";

TEST(GetWeights, KeepsAFileWhoseChecksumMatches) {
  if (std::system("command -v curl > /dev/null 2>&1 || command -v wget > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "neither curl nor wget is installed";
  const fs::path dir = testing::TempDir("get_weights_ok");
  fs::create_directories(dir / "mirror");
  std::ofstream(dir / "mirror" / "ZoeD_M12_N.pt") << kContent;
  std::ofstream(dir / "sums") << "# comment\n" << kSha256 << "  ZoeD_M12_N.pt\n";
  const WeightsRun r = GetWeights(dir / "mirror", dir / "sums", dir / "dest");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(ReadFileToString(dir / "dest" / "ZoeD_M12_N.pt"), kContent);
  EXPECT_EQ(Listing(dir / "dest"), std::vector<std::string>{"ZoeD_M12_N.pt"});
  EXPECT_MENTIONS(r.output, "checked");
  // Run again with the mirror gone: the file that is there and matches is not fetched again.
  fs::remove_all(dir / "mirror");
  const WeightsRun again = GetWeights(dir / "mirror", dir / "sums", dir / "dest");
  EXPECT_EQ(again.exit_code, 0) << again.output;
  EXPECT_MENTIONS(again.output, "already here");
}

TEST(GetWeights, RefusesAWrongChecksumAndLeavesNothing) {
  if (std::system("command -v curl > /dev/null 2>&1 || command -v wget > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "neither curl nor wget is installed";
  const fs::path dir = testing::TempDir("get_weights_bad");
  fs::create_directories(dir / "mirror");
  std::ofstream(dir / "mirror" / "ZoeD_M12_N.pt") << "a different file\n";
  std::ofstream(dir / "sums") << kSha256 << "  ZoeD_M12_N.pt\n";
  const WeightsRun r = GetWeights(dir / "mirror", dir / "sums", dir / "dest");
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_MENTIONS(r.output, "is not the listed");
  EXPECT_EQ(Listing(dir / "dest"), std::vector<std::string>{}) << "a partial file was left";
  // A missing file on the mirror: exit 1, nothing written either.
  fs::remove(dir / "mirror" / "ZoeD_M12_N.pt");
  const WeightsRun missing = GetWeights(dir / "mirror", dir / "sums", dir / "dest");
  EXPECT_EQ(missing.exit_code, 1) << missing.output;
  EXPECT_EQ(Listing(dir / "dest"), std::vector<std::string>{});
}

TEST(GetWeights, RecordsTheChecksumOfAnUnlistedFile) {
  if (std::system("command -v curl > /dev/null 2>&1 || command -v wget > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "neither curl nor wget is installed";
  const fs::path dir = testing::TempDir("get_weights_unlisted");
  fs::create_directories(dir / "mirror");
  std::ofstream(dir / "mirror" / "ZoeD_M12_N.pt") << kContent;
  std::ofstream(dir / "sums") << "# no line for ZoeD_M12_N.pt\n";
  const WeightsRun r = GetWeights(dir / "mirror", dir / "sums", dir / "dest");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_MENTIONS(r.output, "WARNING");
  EXPECT_EQ(ReadFileToString(dir / "dest" / "ZoeD_M12_N.pt.sha256"),
            Str(kSha256, "  ZoeD_M12_N.pt\n"));
}

}  // namespace
}  // namespace bodyslam
