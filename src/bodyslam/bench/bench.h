// `bodyslam bench [peak|train|pose|depth|tsdf|slam|ddp|all] --json OUT`: times each stage of the
// project next to its peer (bench/*.py) in one run and writes one JSON report (schema in
// bench/README.md). Torch-free header.
//
//   BenchRequest request;
//   request.stage = "all";
//   request.options = LoadOptions<BenchOptions>(source);
//   request.json_out = "runs/bench/bench.json";
//   Json report = RunBench(request);
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/bench/bench_options.h"
#include "bodyslam/bench/stages.h"

namespace bodyslam::bench {

struct BenchRequest {
  std::string stage = "all";  // one of kStages, or "all"
  BenchOptions options;
  std::filesystem::path json_out;  // empty = no file (the summary is still printed)
  // The command-line config arguments (--config F, --set k=v, ...), passed on to the child
  // process of each stage when `all` isolates stages.
  std::vector<std::string> config_args;
  // A peak measured by a parent process (0 = measure it here when a network stage needs it).
  double peak_gflops = 0;
  // The command line, recorded in the report.
  std::string command;
};

// Runs the stage(s), writes json_out atomically (and config.yaml beside it), returns the report.
// A stage that fails inside `all` is recorded as {"error": ...} and the others still run;
// RunBench then throws Error after writing the report. UsageError for an unknown stage.
Json RunBench(const BenchRequest& request);

// Applies runtime.threads to LibTorch and OpenCV (torch TU).
void ApplyBenchRuntime(const RuntimeOptions& runtime);

// Every "speedup", "peak_fraction" and "scaling_efficiency" in a report's stages, by dotted path
// ("pose.batch_1.speedup"), for the summary table.
Json CollectSummary(const Json& stages);

// A plain-text table of the summary.
std::string SummaryTable(const Json& report);

}  // namespace bodyslam::bench
