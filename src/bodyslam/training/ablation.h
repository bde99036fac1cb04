// `bodyslam ablate`: trains every setting of a parameter sweep for several seeds, scores each run's
// best.pt on the --test sequences (data.val when none are given) and writes the comparison report
// (box plots of ATE / RTE / RRE per setting, pairwise t-tests) — the paper's Fig. 5 for any
// parameter. Torch-free header.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/eval/report.h"

namespace bodyslam::training {

struct AblationRequest {
  std::filesystem::path config;     // base config file (may be empty)
  std::vector<std::string> sets;    // base overrides (`--set`)
  std::vector<std::string> sweeps;  // "key=v1,v2[,...]": every combination is one setting
  int seeds = 3;                    // runs per setting: train.seed = base seed + 0 .. seeds-1
  std::filesystem::path out;        // OUT/<setting>/seed_<i>/ per run, OUT/report.html
  // Samples of the statistics: `frames` (per-pose / per-pair errors pooled over seeds and
  // sequences) or `runs` (one rmse per run and validation sequence; seeds are the independent
  // units, the statistically cleaner choice when there are enough of them).
  eval::SampleUnit samples = eval::SampleUnit::kRuns;
  // Sequences the runs are scored on, used neither for training nor for choosing best.pt (the
  // data.val sequences do that). Empty: data.val, with a warning that the score is biased.
  std::vector<std::filesystem::path> test;
};

struct AblationSummary {
  std::vector<std::string> settings;  // labels, e.g. "loss.lambda2=0"
  std::vector<std::filesystem::path> runs;
  std::filesystem::path report;
};

// Finished runs (OUT/<setting>/seed_<i>/best.pt with a complete metrics.csv) are reused, so an
// interrupted sweep continues where it stopped; unfinished runs resume from their last.pt.
AblationSummary RunAblation(const AblationRequest& request);

// "key=a,b,[c,d]" -> key and its values (commas inside brackets do not split). UsageError when
// malformed.
std::pair<std::string, std::vector<std::string>> ParseSweep(const std::string& sweep);

}  // namespace bodyslam::training
