// Comparison of several methods (or ablation settings): per-metric summary table (median, IQR,
// mean +- SD), pairwise tests (Student, Welch, Shapiro-Wilk, Levene), and a self-contained
// `report.html` with inline SVG box plots, trajectory plots (top and side views, estimate vs
// ground truth) and ATE over time. `bodyslam eval compare` and `bodyslam ablate` both call
// WriteComparisonReport with a list of MethodSamples.
#pragma once

#include <Eigen/Core>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "bodyslam/eval/statistics.h"
#include "bodyslam/eval/trajectory_metrics.h"

namespace bodyslam::eval {

// One trajectory of a method for the plots: associated ground truth and aligned estimate.
struct TrackSamples {
  std::string name;  // e.g. the sequence or run folder
  std::vector<double> timestamps;
  std::vector<Eigen::Vector3d> gt_xyz, est_xyz;
  std::vector<double> ate;  // per pose (same length as timestamps), may be empty
};

// The samples of one method. Metric keys in use: trajectory "ate", "rte", "rre_deg",
// "ape_rot_deg"; depth "abs_rel", "sq_rel", "rmse", "rmse_log", "a1", "a2", "a3". Any other key is
// reported too (labelled by its key). Samples are per frame / pair / image, or per run.
struct MethodSamples {
  std::string label;
  std::map<std::string, std::vector<double>> metrics;
  std::vector<TrackSamples> tracks;  // optional
  std::vector<std::string> sources;  // the inputs it came from (shown in the report)
};

struct MetricSummary {
  std::string metric, method;
  size_t n = 0;
  double median = 0, q1 = 0, q3 = 0, mean = 0, sd = 0;  // sd: sample standard deviation (n - 1)
};

struct ComparisonSummary {
  std::vector<std::string> metrics;                         // in report order
  std::vector<MetricSummary> rows;                          // metric-major, methods in input order
  std::map<std::string, std::vector<PairwiseTests>> tests;  // metric -> all method pairs
};

ComparisonSummary Summarize(const std::vector<MethodSamples>& methods);

struct ReportOptions {
  std::string title = "BodySLAM evaluation report";
  double alpha = 0.05;  // significance level used to highlight p-values
};

// Writes OUT/report.html, OUT/summary.json (the summary and the tests) and OUT/summary.md (the
// table), atomically; creates OUT. Throws Error when `methods` is empty or a label repeats.
ComparisonSummary WriteComparisonReport(const std::filesystem::path& out_dir,
                                        const std::vector<MethodSamples>& methods,
                                        const ReportOptions& options = {});

// frames: per pose / pair / image errors from the JSON's "errors" / "per_image" (falls back to
// runs when a JSON has none); runs: one sample per input (its rmse, or depth mean).
enum class SampleUnit { kFrames, kRuns };
inline constexpr EnumName<SampleUnit> kSampleUnitNames[] = {{"frames", SampleUnit::kFrames},
                                                            {"runs", SampleUnit::kRuns}};

// How LoadMethodSamples turns an input into samples.
struct CompareInputOptions {
  SampleUnit samples = SampleUnit::kFrames;
  std::filesystem::path gt;            // ground truth for run folders that carry none
  Alignment align = Alignment::kSim3;  // for run folders evaluated on the fly
  double max_diff = 0.01;
};

// Reads one input: an `eval traj --json` or `eval depth --json` file, or a run folder holding
// trajectory.txt (TUM) and either eval.json, or a ground truth (groundtruth.txt / gt.txt in the
// folder, else options.gt), which is then evaluated with evo's APE/RPE. Adds to `into` (so
// several inputs may share one label). Throws Error naming the input when it is none of these.
void AddCompareInput(const std::filesystem::path& input, const CompareInputOptions& options,
                     MethodSamples* into);

}  // namespace bodyslam::eval
