// Subcommands whose modules are not built yet: they are listed in --help and, when run, say what
// is missing and exit 1, so scripts fail loudly instead of silently doing nothing.
#include <CLI/CLI.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/exe/commands.h"

namespace bodyslam::exe {
namespace {
void Pending(CLI::App& app, const char* name, const char* description, const char* missing) {
  CLI::App* command = app.add_subcommand(name, std::string(description) + " [not built yet]");
  command->allow_extras();
  command->callback([name, missing] {
    throw Error(Str("bodyslam ", name, ": not built yet: ", missing));
  });
}
}  // namespace

#ifndef BODYSLAM_HAVE_SYNTH
void RegisterSynth(CLI::App& app) {
  Pending(app, "synth", "Render a synthetic endoscopy sequence", "the renderer (issue #2)");
}
#endif
#ifndef BODYSLAM_HAVE_TRAIN
void RegisterTrain(CLI::App& app) {
  Pending(app, "train", "Train CycleVO on unlabelled video", "the CycleVO trainer (issue #4)");
}
#endif
#ifndef BODYSLAM_HAVE_EXPORT
void RegisterExport(CLI::App& app) {
  Pending(app, "export", "Export the pose network for infer", "CycleVO export (issue #4)");
}
#endif
#ifndef BODYSLAM_HAVE_INFER
void RegisterInfer(CLI::App& app) {
  Pending(app, "infer", "Run the SLAM loop on a sequence or video", "the SLAM loop (issue #6)");
}
#endif
#ifndef BODYSLAM_HAVE_DEPTH
void RegisterDepth(CLI::App& app) {
  Pending(app, "depth", "Write depth maps for a sequence", "the depth backends (issue #5)");
}
#endif
#ifndef BODYSLAM_HAVE_EVAL
void RegisterEval(CLI::App& app) {
  Pending(app, "eval", "Trajectory/depth metrics, statistics and reports",
          "the evaluation module (issue #3)");
}
#endif
#ifndef BODYSLAM_HAVE_ABLATE
void RegisterAblate(CLI::App& app) {
  Pending(app, "ablate", "Run a parameter sweep and compare", "ablations (issue #4)");
}
#endif
#ifndef BODYSLAM_HAVE_BENCH
void RegisterBench(CLI::App& app) {
  Pending(app, "bench", "Time each stage against the peers", "the benchmark harness (issue #9)");
}
#endif
#ifndef BODYSLAM_HAVE_LAUNCH
void RegisterLaunch(CLI::App& app) {
  Pending(app, "launch", "Start N local training ranks", "distributed training (issue #7)");
}
#endif
#ifndef BODYSLAM_HAVE_CONVERT
void RegisterConvert(CLI::App& app) {
  Pending(app, "convert", "Convert a public dataset to the sequence format",
          "the dataset readers (issue #10)");
}
#endif

}  // namespace bodyslam::exe
