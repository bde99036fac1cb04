// bodyslam ablate --config F --sweep k=v1,v2[,...] [--seeds N] [--test SEQ...] --out DIR
//                 [--samples runs|frames] [--set k=v]...
#include <CLI/CLI.hpp>
#include <iostream>

#include "bodyslam/exe/commands.h"
#include "bodyslam/training/ablation.h"

namespace bodyslam::exe {

void RegisterAblate(CLI::App& app) {
  auto request = std::make_shared<training::AblationRequest>();
  auto samples = std::make_shared<std::string>("runs");
  CLI::App* cmd = app.add_subcommand(
      "ablate", "Train a parameter sweep x seeds, score each run and write the comparison report");
  cmd->add_option("--config", request->config,
                  "Base training config (e.g. configs/cyclevo_tiny.yaml)");
  cmd->add_option("--set", request->sets, "Base override key.path=value (repeatable)")->take_all();
  cmd->add_option("--sweep", request->sweeps,
                  "key.path=v1,v2[,...]; repeat for a grid (every combination is one setting)")
      ->required();
  cmd->add_option("--seeds", request->seeds, "Runs per setting (train.seed + 0..N-1)")
      ->default_val(3);
  cmd->add_option("--samples", *samples,
                  "Statistics over one value per run and sequence (runs) or over per-frame errors "
                  "(frames; autocorrelated, so its p-values are too small)")
      ->default_val("runs");
  cmd->add_option("--test", request->test,
                  "Sequences (with groundtruth.txt) the runs are scored on: none of data.train or "
                  "data.val. Without it the runs are scored on data.val, which chose best.pt")
      ->take_all();
  cmd->add_option("--out", request->out, "Output folder: <setting>/seed_<i>/ runs and report.html")
      ->required();
  cmd->callback([request, samples] {
    request->samples = ValueOf(*samples, eval::kSampleUnitNames, "--samples");
    const auto summary = training::RunAblation(*request);
    std::cout << "ablation of " << summary.settings.size() << " setting(s) x " << request->seeds
              << " seed(s)\n  report: " << summary.report.string() << "\n";
  });
}

}  // namespace bodyslam::exe
