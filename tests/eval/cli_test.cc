// The `bodyslam eval` subcommands through CLI11, as main() runs them (cmd_eval.cc is compiled
// into this test): the JSON contract of DESIGN.md, the report files and the error types that
// main() maps to exit codes 2 (UsageError) and 1 (Error).
#include <gtest/gtest.h>

#include <CLI/CLI.hpp>
#include <cmath>
#include <nlohmann/json.hpp>
#include <vector>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/exe/commands.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/io/trajectory.h"
#include "support/test_support.h"

namespace bodyslam {
namespace {

namespace fs = std::filesystem;

// Parses and runs `bodyslam eval ...` (args without the program name).
void RunEval(std::vector<std::string> args) {
  CLI::App app{"test", "bodyslam"};
  app.require_subcommand(1, 1);
  exe::RegisterEval(app);
  std::vector<std::string> reversed(args.rbegin(), args.rend());
  app.parse(reversed);
}

io::Trajectory Path(int n, double scale, double jitter_s) {
  io::Trajectory t;
  for (int i = 0; i < n; ++i) {
    io::StampedPose p;
    p.timestamp = 0.1 * i + ((i % 2) ? jitter_s : -jitter_s);
    const double a = 0.1 * i;
    p.world_from_cam =
        geometry::MakePose(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(),
                           scale * Eigen::Vector3d(std::sin(a), 0.2 * std::cos(2 * a), a));
    t.push_back(p);
  }
  return t;
}

TEST(EvalCli, TrajJsonHasTheDesignLayoutAndPerPairErrors) {
  const fs::path dir = testing::TempDir("cli_traj");
  io::WriteTumTrajectory(dir / "gt.txt", Path(30, 1.0, 0.0));
  io::WriteTumTrajectory(dir / "est.txt", Path(30, 0.25, 0.003));  // jittered, quarter scale
  RunEval({"eval", "traj", "--gt", (dir / "gt.txt").string(), "--est", (dir / "est.txt").string(),
           "--align", "sim3", "--json", (dir / "out/eval.json").string()});
  const auto j = nlohmann::json::parse(ReadFileToString(dir / "out/eval.json"));
  EXPECT_NEAR(j["scale"].get<double>(), 4.0, 1e-9);
  EXPECT_EQ(j["pairs"], 30);
  for (const char* key : {"ate", "rte", "rre_deg", "ape_rot_deg"}) {
    for (const char* stat : {"rmse", "mean", "median", "std", "min", "max", "n"}) {
      EXPECT_TRUE(j[key].contains(stat)) << key << "." << stat;
    }
  }
  EXPECT_LT(j["ate"]["max"].get<double>(), 1e-9);
  EXPECT_EQ(j["errors"]["ate"].size(), 30u);
  EXPECT_EQ(j["errors"]["rte"].size(), 29u);
  EXPECT_TRUE(fs::exists(dir / "out/eval.json.config.yaml"));
}

TEST(EvalCli, CompareWritesTheReportFromRunFolders) {
  const fs::path dir = testing::TempDir("cli_compare");
  for (const char* run : {"a", "b"}) {
    fs::create_directories(dir / run);
    io::WriteTumTrajectory(dir / run / "groundtruth.txt", Path(40, 1.0, 0.0));
    io::Trajectory est = Path(40, 0.5, 0.0);
    for (size_t i = 0; i < est.size(); ++i) {
      est[i].world_from_cam.translation().x() += (run[0] == 'a' ? 0.02 : 0.005) * std::sin(7.0 * i);
    }
    io::WriteTumTrajectory(dir / run / "trajectory.txt", est);
  }
  RunEval({"eval", "compare", "--out", (dir / "cmp").string(), "--title", "A: title with colon",
           "first=" + (dir / "a").string(), (dir / "b").string()});
  const std::string html = ReadFileToString(dir / "cmp/report.html");
  EXPECT_NE(html.find("A: title with colon"), std::string::npos);
  EXPECT_NE(html.find("first"), std::string::npos);
  const auto s = nlohmann::json::parse(ReadFileToString(dir / "cmp/summary.json"));
  ASSERT_EQ(s["methods"].size(), 2u);
  EXPECT_EQ(s["methods"][1]["label"], "b");
  EXPECT_TRUE(fs::exists(dir / "cmp/config.yaml"));
  // Two inputs with the same implicit label are refused (exit 2).
  EXPECT_THROW(RunEval({"eval", "compare", "--out", (dir / "cmp2").string(), (dir / "a").string(),
                        (dir / "a").string()}),
               UsageError);
}

TEST(EvalCli, ErrorsMapToTheDocumentedExitCodes) {
  const fs::path dir = testing::TempDir("cli_errors");
  io::WriteTumTrajectory(dir / "gt.txt", Path(10, 1.0, 0.0));
  // Bad choice: a ConfigError (UsageError, exit 2) naming the key.
  try {
    RunEval({"eval", "traj", "--gt", (dir / "gt.txt").string(), "--est", (dir / "gt.txt").string(),
             "--align", "affine"});
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "traj.align");
  }
  // Missing required files: UsageError.
  EXPECT_THROW(RunEval({"eval", "traj", "--gt", (dir / "gt.txt").string()}), UsageError);
  // A missing input file: Error (exit 1) naming it, not a UsageError.
  try {
    RunEval({"eval", "traj", "--gt", (dir / "gt.txt").string(), "--est",
             (dir / "missing.txt").string()});
    FAIL() << "no error";
  } catch (const UsageError&) {
    FAIL() << "a missing file is not a usage error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("missing.txt"), std::string::npos) << e.what();
  }
  // --median-scale and --no-median-scale exclude each other (CLI11 parse error, exit 2).
  EXPECT_THROW(
      RunEval({"eval", "depth", "--gt", "x", "--pred", "y", "--median-scale", "--no-median-scale"}),
      CLI::ParseError);
}

}  // namespace
}  // namespace bodyslam
