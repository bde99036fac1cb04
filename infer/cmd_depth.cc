// bodyslam depth --sequence SEQ --out DIR [--config F] [--intrinsics F] [--set k=v]...
// Writes DIR/depth/NNNNNN.png (16-bit, metres = value * output.depth_unit_m) for every frame,
// DIR/intrinsics.yaml (the sequence's camera with that depth_unit_m, so `bodyslam eval depth
// --pred DIR` reads the unit) and DIR/config.yaml. Config sections: depth, output, runtime.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/runtime_options.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/depth/depth_backend.h"
#include "bodyslam/exe/commands.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::exe {
namespace {

struct DepthOutputOptions {
  double depth_unit_m = 1e-5;
  void Visit(OptionVisitor& v) {
    v.Field("depth_unit_m", depth_unit_m, "Metres per unit of the 16-bit depth PNGs.");
  }
  void Check() const { CheckOption(depth_unit_m > 0, "depth_unit_m", "must be > 0"); }
};

struct DepthCommandOptions {
  depth::DepthOptions depth;
  DepthOutputOptions output;
  RuntimeOptions runtime;
  void Visit(OptionVisitor& v) {
    v.Section("depth", depth, "Metric depth backend.");
    v.Section("output", output, "Depth PNG encoding.");
    v.Section("runtime", runtime, "Threads, device and logging.");
  }
  void Check() const {
    CheckSection("depth", depth);
    CheckSection("output", output);
    CheckSection("runtime", runtime);
    CheckOption(depth.backend != depth::Backend::kNone, "depth.backend",
                "is none: there is no depth to write");
  }
};

struct DepthArgs {
  ConfigArgs config;
  std::filesystem::path sequence, out, intrinsics, depth_weights;
  bool print_config = false;
};

void RunDepth(const DepthArgs& args) {
  std::vector<std::string> flags;
  if (!args.depth_weights.empty())
    flags.push_back("depth.weights=" + std::filesystem::absolute(args.depth_weights).string());
  const auto options = LoadOptions<DepthCommandOptions>(BuildConfigSource(args.config, flags));
  if (args.print_config) {
    std::cout << ToYaml(options);
    return;
  }
  if (args.sequence.empty()) throw UsageError("bodyslam depth: --sequence SEQ is required");
  if (args.out.empty()) throw UsageError("bodyslam depth: --out DIR is required");
  ApplyRuntimeBasics(options.runtime);
  const io::Sequence seq = io::Sequence::Open(args.sequence, args.intrinsics);
  auto backend = depth::MakeDepthBackend(options.depth, seq, options.runtime.device);
  EnsureDirectory(args.out / "depth");
  WriteResolvedConfig(args.out, options);
  Stopwatch watch;
  ProgressBar bar("depth", static_cast<int64_t>(seq.size()));
  depth::WriteSequenceDepth(*backend, seq, args.out / "depth", options.output.depth_unit_m,
                            [&](size_t done) { bar.Update(static_cast<int64_t>(done)); });
  bar.Finish();
  io::Intrinsics intr = seq.intrinsics();
  intr.depth_unit_m = options.output.depth_unit_m;
  intr.num_frames = static_cast<int>(seq.size());
  io::WriteIntrinsics(args.out / "intrinsics.yaml", intr);
  const double s = watch.Seconds();
  std::cout << "depth (" << backend->name() << "): " << seq.size() << " frames in " << s << " s ("
            << 1000.0 * s / std::max<size_t>(1, seq.size()) << " ms per frame)\n"
            << "  depth maps: " << (args.out / "depth").string() << "/NNNNNN.png\n";
}

}  // namespace

void RegisterDepth(CLI::App& app) {
  auto args = std::make_shared<DepthArgs>();
  CLI::App* cmd = app.add_subcommand("depth", "Write metric depth maps for a whole sequence");
  cmd->add_option("--sequence", args->sequence, "Sequence folder or video file");
  cmd->add_option("--out", args->out, "Output folder (depth/, intrinsics.yaml, config.yaml)");
  cmd->add_option("--intrinsics", args->intrinsics, "intrinsics.yaml for a video");
  cmd->add_option("--depth-weights", args->depth_weights,
                  "Depth network weights (= --set depth.weights=FILE)");
  cmd->add_flag("--print-config", args->print_config,
                "Print the resolved config (with docs) and exit");
  AddConfigOptions(cmd, &args->config);
  cmd->callback([args] { RunDepth(*args); });
}

}  // namespace bodyslam::exe
