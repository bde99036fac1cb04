// The comparison report from two synthetic runs: inputs (run folders and eval JSON), summary,
// tests and the HTML with its SVG plots.
#include "bodyslam/eval/report.h"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <random>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/eval/results_json.h"
#include "bodyslam/eval/svg_plot.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/geometry/pose.h"
#include "support/test_support.h"

namespace bodyslam::eval {
namespace {

namespace fs = std::filesystem;

io::Trajectory GroundTruth(int n) {
  io::Trajectory traj;
  for (int i = 0; i < n; ++i) {
    const double a = 0.05 * i;
    io::StampedPose p;
    p.timestamp = 0.1 * i;
    p.world_from_cam = geometry::MakePose(
        Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(),
        Eigen::Vector3d(0.05 * std::sin(a), 0.01 * std::sin(3 * a), 0.05 * (1 - std::cos(a))));
    traj.push_back(p);
  }
  return traj;
}

// The ground truth with Gaussian position noise of `sigma` metres (and a scale of 0.5).
io::Trajectory Noisy(const io::Trajectory& gt, double sigma, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma);
  io::Trajectory est = gt;
  for (auto& p : est) {
    p.world_from_cam.translation() = 0.5 * (p.world_from_cam.translation() +
                                            Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  return est;
}

fs::path MakeRun(const fs::path& dir, const io::Trajectory& gt, const io::Trajectory& est) {
  fs::create_directories(dir);
  io::WriteTumTrajectory(dir / "trajectory.txt", est);
  io::WriteTumTrajectory(dir / "groundtruth.txt", gt);
  return dir;
}

TEST(BoxStats, QuartilesWhiskersOutliersLikeMatplotlib) {
  const BoxStats b = ComputeBoxStats({1, 2, 3, 4, 5, 6, 7, 8, 9, 100});
  EXPECT_DOUBLE_EQ(b.q1, 3.25);  // numpy.percentile(x, 25)
  EXPECT_DOUBLE_EQ(b.median, 5.5);
  EXPECT_DOUBLE_EQ(b.q3, 7.75);
  EXPECT_DOUBLE_EQ(b.whisker_low, 1);   // >= q1 - 1.5 IQR = -3.5
  EXPECT_DOUBLE_EQ(b.whisker_high, 9);  // <= q3 + 1.5 IQR = 14.5
  ASSERT_EQ(b.outliers.size(), 1u);
  EXPECT_DOUBLE_EQ(b.outliers[0], 100);
}

TEST(ComparisonReport, TwoSyntheticRunsGiveTablesTestsAndPlots) {
  const fs::path dir = testing::TempDir("report");
  const io::Trajectory gt = GroundTruth(120);
  std::vector<MethodSamples> methods(2);
  methods[0].label = "lambda2=0";
  methods[1].label = "lambda2=1";
  CompareInputOptions in;
  AddCompareInput(MakeRun(dir / "run_a", gt, Noisy(gt, 0.004, 1)), in, &methods[0]);
  AddCompareInput(MakeRun(dir / "run_b", gt, Noisy(gt, 0.001, 2)), in, &methods[1]);
  ASSERT_EQ(methods[0].metrics["ate"].size(), 120u);
  ASSERT_EQ(methods[0].metrics["rte"].size(), 119u);
  ASSERT_EQ(methods[0].tracks.size(), 1u);

  const fs::path out = dir / "compare";
  const ComparisonSummary s = WriteComparisonReport(out, methods, {});
  ASSERT_TRUE(fs::exists(out / "report.html"));
  ASSERT_TRUE(fs::exists(out / "summary.json"));
  ASSERT_TRUE(fs::exists(out / "summary.md"));
  // Noise 4 mm vs 1 mm: ATE of A is clearly larger, Welch's test says so.
  const auto& ate_tests = s.tests.at("ate");
  ASSERT_EQ(ate_tests.size(), 1u);
  EXPECT_GT(ate_tests[0].welch.t, 5);
  EXPECT_LT(ate_tests[0].welch.p, 1e-6);
  double median_a = 0, median_b = 0;
  for (const auto& r : s.rows) {
    if (r.metric == "ate" && r.method == "lambda2=0") median_a = r.median;
    if (r.metric == "ate" && r.method == "lambda2=1") median_b = r.median;
  }
  EXPECT_GT(median_a, 2 * median_b);

  const std::string html = ReadFileToString(out / "report.html");
  for (const char* needle :
       {"<svg", "ATE (m)", "RTE (m)", "RRE (deg)", "lambda2=0", "lambda2=1", "(top)", "(side)",
        "ATE over time", "Pairwise tests", "ground truth"}) {
    EXPECT_NE(html.find(needle), std::string::npos) << needle;
  }
  // Box plots (3 + APE rotation), 2 x 2 trajectory views, 1 ATE-over-time plot.
  size_t svgs = 0;
  for (size_t pos = html.find("<svg"); pos != std::string::npos; pos = html.find("<svg", pos + 1)) {
    ++svgs;
  }
  EXPECT_EQ(svgs, 4u + 4u + 1u);
  const auto summary = nlohmann::json::parse(ReadFileToString(out / "summary.json"));
  EXPECT_EQ(summary["methods"].size(), 2u);
  EXPECT_EQ(summary["tests"]["ate"][0]["a"], "lambda2=0");
  // The samples behind the statistics, as given.
  ASSERT_EQ(summary["methods"][1]["samples"]["ate"].size(), 120u);
  EXPECT_DOUBLE_EQ(summary["methods"][1]["samples"]["ate"][7].get<double>(),
                   methods[1].metrics["ate"][7]);
  EXPECT_EQ(summary["methods"][0]["samples"]["rte"].size(), 119u);
}

TEST(ComparisonReport, EvalJsonInputsPerFrameAndPerRun) {
  const fs::path dir = testing::TempDir("report_json");
  const io::Trajectory gt = GroundTruth(50);
  TrajectoryEvalOptions o;
  const TrajectoryEvalResult r = EvaluateTrajectory(gt, Noisy(gt, 0.002, 3), o);
  WriteFileAtomic(dir / "eval.json", TrajectoryResultJson(r));
  // The fixed layout of DESIGN.md is there.
  const auto j = nlohmann::json::parse(ReadFileToString(dir / "eval.json"));
  for (const char* key : {"scale", "pairs", "ate", "rte", "rre_deg", "ape_rot_deg"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  for (const char* key : {"rmse", "mean", "median", "std", "min", "max", "n"}) {
    EXPECT_TRUE(j["ate"].contains(key)) << key;
  }
  EXPECT_DOUBLE_EQ(j["ate"]["rmse"].get<double>(), r.ate_stats.rmse);

  MethodSamples frames, runs;
  AddCompareInput(dir / "eval.json", {}, &frames);
  EXPECT_EQ(frames.metrics["ate"], r.ate);
  EXPECT_EQ(frames.metrics["rre_deg"], r.rre_deg);
  ASSERT_EQ(frames.tracks.size(), 1u);
  EXPECT_EQ(frames.tracks[0].gt_xyz.size(), 50u);
  CompareInputOptions per_run;
  per_run.samples = SampleUnit::kRuns;
  AddCompareInput(dir / "eval.json", per_run, &runs);
  AddCompareInput(dir / "eval.json", per_run, &runs);
  ASSERT_EQ(runs.metrics["ate"].size(), 2u);
  EXPECT_DOUBLE_EQ(runs.metrics["ate"][0], r.ate_stats.rmse);

  EXPECT_THROW(AddCompareInput(dir / "missing", {}, &runs), Error);
  fs::create_directories(dir / "empty_run");
  EXPECT_THROW(AddCompareInput(dir / "empty_run", {}, &runs), Error);
  // Equal labels are refused by the report.
  frames.label = runs.label = "same";
  EXPECT_THROW(WriteComparisonReport(dir / "out", {frames, runs}, {}), Error);
}

}  // namespace
}  // namespace bodyslam::eval
