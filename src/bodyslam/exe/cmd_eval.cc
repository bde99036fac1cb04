// bodyslam eval traj    --gt F --est F [--format tum|kitti|auto] [--align none|se3|sim3]
//                       [--delta N] [--delta-unit frames|m] [--max-diff S]
//                       [--protocol evo|snippet5] [--json OUT]
// bodyslam eval depth   --gt DIR --pred DIR [--preset hamlyn|scared|none] [--min M] [--max M]
//                       [--median-scale|--no-median-scale] [--json OUT]
// bodyslam eval compare --out DIR [--gt F] [--samples frames|runs] [LABEL=]RUN_OR_JSON...
#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <sstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/datasets/datasets.h"  // --gt scared:DIR etc.
#include "bodyslam/eval/depth_metrics.h"
#include "bodyslam/eval/report.h"
#include "bodyslam/eval/results_json.h"
#include "bodyslam/eval/trajectory_metrics.h"
#include "bodyslam/exe/commands.h"
#include "bodyslam/io/trajectory.h"

namespace bodyslam::exe {
namespace {

namespace fs = std::filesystem;

// The trajectory files' format; auto: 12 numbers a line is KITTI, anything else TUM.
enum class FileFormat { kAuto, kTum, kKitti };
constexpr EnumName<FileFormat> kFileFormatNames[] = {
    {"auto", FileFormat::kAuto}, {"tum", FileFormat::kTum}, {"kitti", FileFormat::kKitti}};

// Config of `eval traj`: section `traj`.
struct EvalTrajOptions {
  eval::TrajectoryEvalOptions traj;
  FileFormat format = FileFormat::kAuto;
  bool per_sample = true;
  void Visit(OptionVisitor& v) {
    v.Section("traj", traj, "Trajectory metrics (evo's definitions).");
    v.Enum("format", format, kFileFormatNames,
           "Trajectory file format (auto: 12 numbers a line = KITTI, else TUM).");
    v.Field("per_sample", per_sample,
            "Write per-pose/per-pair errors and the aligned trajectory into the JSON.");
  }
  void Check() const { CheckSection("traj", traj); }
};

struct EvalDepthOptions {
  eval::DepthEvalOptions depth;
  double gt_unit_m = 0;
  double pred_unit_m = 0;
  void Visit(OptionVisitor& v) {
    v.Section("depth", depth, "Depth metrics (monodepth2's compute_errors).");
    v.Field("gt_unit_m", gt_unit_m,
            "Metres per unit of ground-truth 16-bit PNGs; 0 = intrinsics.yaml, else 1e-3.");
    v.Field("pred_unit_m", pred_unit_m,
            "Metres per unit of predicted 16-bit PNGs; 0 = intrinsics.yaml, else 1e-3.");
  }
  void Check() const {
    CheckSection("depth", depth);
    CHECK_OPTION_GE(gt_unit_m, 0);
    CHECK_OPTION_GE(pred_unit_m, 0);
  }
};

struct EvalCompareOptions {
  eval::CompareInputOptions input;
  eval::ReportOptions report;
  void Visit(OptionVisitor& v) {
    v.Enum("samples", input.samples, eval::kSampleUnitNames,
           "Samples per method: per frame/pair/image errors, or one value (rmse) per input.");
    v.Field("gt", input.gt, "Ground truth (TUM) for run folders that carry none.");
    v.Enum("align", input.align, eval::kAlignmentNames,
           "Alignment for run folders evaluated on the fly.");
    v.Field("max_diff", input.max_diff, "Association window (s) for run folders.");
    v.Field("title", report.title, "Report title.");
    v.Field("alpha", report.alpha, "Significance level highlighted in the tests table.");
  }
  void Check() const {
    CheckOption(input.max_diff >= 0, "max_diff", "must be >= 0");
    CheckOption(report.alpha > 0 && report.alpha < 1, "alpha", "must be in (0, 1)");
  }
};

io::TrajectoryFormat DetectFormat(const fs::path& path) {
  std::ifstream in(path);
  if (!in) throw Error(Str(path.string(), ": cannot open the trajectory file"));
  std::string line;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    for (char& c : line) {
      if (c == ',' || c == '\t') c = ' ';
    }
    std::istringstream fields(line);
    std::string f;
    int count = 0;
    while (fields >> f) ++count;
    return count == 12 ? io::TrajectoryFormat::kKitti : io::TrajectoryFormat::kTum;
  }
  throw Error(Str(path.string(), ": the trajectory file holds no poses"));
}

io::TrajectoryFormat FormatOf(const fs::path& path, FileFormat format) {
  switch (format) {
    case FileFormat::kTum:
      return io::TrajectoryFormat::kTum;
    case FileFormat::kKitti:
      return io::TrajectoryFormat::kKitti;
    case FileFormat::kAuto:
      break;
  }
  return DetectFormat(path);
}

std::string StatsRow(const char* name, const eval::ErrorStats& s) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%-16s %12.6f %12.6f %12.6f %12.6f %12.6f %12.6f %7zu\n", name,
                s.rmse, s.mean, s.median, s.std, s.min, s.max, s.n);
  return buf;
}

void WriteConfigBeside(const fs::path& output, const std::string& yaml) {
  WriteFileAtomic(fs::path(output.string() + ".config.yaml"), yaml);
}

struct TrajArgs {
  ConfigArgs config;
  fs::path gt, est, json;
  std::optional<std::string> format, align, protocol, delta_unit;
  std::optional<double> delta, max_diff;
  bool print_config = false;
};

void RunTraj(const TrajArgs& args) {
  std::vector<std::string> flags;
  if (args.format) flags.push_back("format=" + *args.format);
  if (args.align) flags.push_back("traj.align=" + *args.align);
  if (args.protocol) flags.push_back("traj.protocol=" + *args.protocol);
  if (args.delta_unit) flags.push_back("traj.delta_unit=" + *args.delta_unit);
  if (args.delta) flags.push_back(Str("traj.delta=", *args.delta));
  if (args.max_diff) flags.push_back(Str("traj.max_diff=", *args.max_diff));
  const auto options = LoadOptions<EvalTrajOptions>(BuildConfigSource(args.config, flags));
  if (args.print_config) {
    std::cout << ToYaml(options);
    return;
  }
  if (args.gt.empty() || args.est.empty()) {
    throw UsageError("bodyslam eval traj: --gt FILE and --est FILE are required");
  }
  const io::Trajectory gt = io::ReadTrajectory(args.gt, FormatOf(args.gt, options.format));
  const io::Trajectory est = io::ReadTrajectory(args.est, FormatOf(args.est, options.format));
  const eval::TrajectoryEvalResult r = eval::EvaluateTrajectory(gt, est, options.traj);

  std::cout << "ground truth " << args.gt.string() << " (" << gt.size() << " poses), estimate "
            << args.est.string() << " (" << est.size() << " poses)\n"
            << "associated " << r.pairs << " poses (max. diff " << options.traj.max_diff
            << " s), alignment " << NameOf(r.align, eval::kAlignmentNames) << ", scale "
            << std::setprecision(7) << r.scale << ", protocol "
            << NameOf(r.protocol, eval::kProtocolNames) << "\n";
  char header[256];
  std::snprintf(header, sizeof(header), "%-16s %12s %12s %12s %12s %12s %12s %7s\n", "metric",
                "rmse", "mean", "median", "std", "min", "max", "n");
  const bool snippets = r.protocol == eval::Protocol::kSnippet5;
  std::cout << header << StatsRow(snippets ? "ATE (snippet)" : "ATE (APE t)", r.ate_stats)
            << StatsRow("APE rot (deg)", r.ape_rot_stats)
            << StatsRow(Str("RTE (", options.traj.delta, " ",
                            NameOf(options.traj.delta_unit, eval::kDeltaUnitNames), ")")
                            .c_str(),
                        r.rte_stats)
            << StatsRow(snippets ? "RE (snippet,deg)" : "RRE (deg)", r.rre_stats);
  if (!args.json.empty()) {
    eval::TrajectoryJsonOptions jo;
    jo.per_sample = options.per_sample;
    jo.delta = options.traj.delta;
    jo.delta_unit = options.traj.delta_unit;
    if (args.json.has_parent_path()) EnsureDirectory(args.json.parent_path());
    WriteFileAtomic(args.json, eval::TrajectoryResultJson(r, jo));
    WriteConfigBeside(args.json, ToYaml(options));
    std::cout << "json: " << args.json.string() << "\n";
  }
}

struct DepthArgs {
  ConfigArgs config;
  fs::path gt, pred, json;
  std::optional<std::string> preset;
  std::optional<double> min, max, gt_unit, pred_unit;
  bool median_scale = false, no_median_scale = false;
  bool print_config = false;
};

void RunDepth(const DepthArgs& args) {
  std::vector<std::string> flags;
  if (args.preset) flags.push_back("depth.preset=" + *args.preset);
  if (args.min) flags.push_back(Str("depth.min_depth=", *args.min));
  if (args.max) flags.push_back(Str("depth.max_depth=", *args.max));
  if (args.median_scale) flags.push_back("depth.median_scaling=on");
  if (args.no_median_scale) flags.push_back("depth.median_scaling=off");
  if (args.gt_unit) flags.push_back(Str("gt_unit_m=", *args.gt_unit));
  if (args.pred_unit) flags.push_back(Str("pred_unit_m=", *args.pred_unit));
  const auto options = LoadOptions<EvalDepthOptions>(BuildConfigSource(args.config, flags));
  if (args.print_config) {
    std::cout << ToYaml(options);
    return;
  }
  if (args.gt.empty() || args.pred.empty()) {
    throw UsageError("bodyslam eval depth: --gt DIR and --pred DIR are required");
  }
  // `--gt hamlyn:DIR` (a dataset's own layout) is converted once into a cache under the temp
  // folder; sequence and depth folders pass unchanged.
  const fs::path gt = datasets::ResolveSequenceSpec(
      args.gt.string(), fs::temp_directory_path() / "bodyslam_sequences");
  const eval::DepthEvalResult r = eval::EvaluateDepthFolders(
      gt, args.pred, options.depth, options.gt_unit_m, options.pred_unit_m);
  const auto resolved = options.depth.Resolved();
  std::cout << "depth: " << r.per_image.size() << " images (" << r.skipped << " skipped), range "
            << resolved.min_depth << " - " << resolved.max_depth << " m, median scaling "
            << (resolved.MedianScale() ? "on" : "off") << " (median ratio " << r.mean.scale_ratio
            << ")\n";
  char buf[512];
  std::snprintf(buf, sizeof(buf), "%10s %10s %10s %10s %10s %10s %10s\n", "abs_rel", "sq_rel",
                "rmse", "rmse_log", "a1", "a2", "a3");
  std::cout << buf;
  std::snprintf(buf, sizeof(buf), "%10.4f %10.4f %10.4f %10.4f %10.4f %10.4f %10.4f\n",
                r.mean.abs_rel, r.mean.sq_rel, r.mean.rmse, r.mean.rmse_log, r.mean.a1, r.mean.a2,
                r.mean.a3);
  std::cout << buf;
  if (!args.json.empty()) {
    if (args.json.has_parent_path()) EnsureDirectory(args.json.parent_path());
    WriteFileAtomic(args.json, eval::DepthResultJson(r));
    WriteConfigBeside(args.json, ToYaml(options));
    std::cout << "json: " << args.json.string() << "\n";
  }
}

struct CompareArgs {
  ConfigArgs config;
  fs::path out, gt;
  std::optional<std::string> samples, title;
  std::vector<std::string> inputs;
  bool print_config = false;
};

// "LABEL=PATH" or "PATH" (label = the folder name, or for FOLDER/eval.json the folder's name, or
// the file's stem).
std::pair<std::string, fs::path> SplitLabel(const std::string& arg) {
  const auto eq = arg.find('=');
  if (eq != std::string::npos && eq > 0 && !fs::exists(arg)) {
    return {arg.substr(0, eq), fs::path(arg.substr(eq + 1))};
  }
  fs::path p(arg);
  while (!p.empty() && p.filename().empty()) p = p.parent_path();  // trailing slash
  std::string label = p.filename().string();
  if (fs::is_regular_file(p)) {
    label = p.stem().string();
    if ((label == "eval" || label == "traj" || label == "depth") && p.has_parent_path()) {
      label = p.parent_path().filename().string();
    }
  }
  return {label, p};
}

void RunCompare(const CompareArgs& args) {
  std::vector<std::string> flags;
  if (args.samples) flags.push_back("samples=" + *args.samples);
  auto source = BuildConfigSource(args.config, flags);
  auto options = LoadOptions<EvalCompareOptions>(source);
  // Free text and paths are set directly (a --set value would be parsed as YAML).
  if (!args.gt.empty()) options.input.gt = args.gt;
  if (args.title) options.report.title = *args.title;
  if (args.print_config) {
    std::cout << ToYaml(options);
    return;
  }
  if (args.out.empty()) throw UsageError("bodyslam eval compare: --out DIR is required");
  if (args.inputs.empty()) {
    throw UsageError("bodyslam eval compare: give at least one RUN_OR_JSON (LABEL=PATH groups)");
  }
  std::vector<eval::MethodSamples> methods;
  std::map<std::string, size_t> index;
  std::map<std::string, bool> explicit_label;
  for (const auto& arg : args.inputs) {
    const auto [label, path] = SplitLabel(arg);
    const bool is_explicit = arg.find('=') != std::string::npos && !fs::exists(arg);
    auto it = index.find(label);
    if (it == index.end()) {
      index[label] = methods.size();
      explicit_label[label] = is_explicit;
      methods.push_back({});
      methods.back().label = label;
      it = index.find(label);
    } else if (!is_explicit || !explicit_label[label]) {
      throw UsageError(Str("bodyslam eval compare: two inputs are both labelled '", label,
                           "'; name them LABEL=PATH (equal labels are pooled into one method)"));
    }
    eval::AddCompareInput(path, options.input, &methods[it->second]);
  }
  const auto summary = eval::WriteComparisonReport(args.out, methods, options.report);
  WriteResolvedConfig(args.out, options);
  std::cout << ReadFileToString(args.out / "summary.md");
  std::cout << "report:  " << (args.out / "report.html").string() << "\n"
            << "summary: " << (args.out / "summary.json").string() << ", "
            << (args.out / "summary.md").string() << "\n";
}

}  // namespace

void RegisterEval(CLI::App& app) {
  CLI::App* cmd = app.add_subcommand(
      "eval", "Trajectory metrics (evo), depth metrics (monodepth2), statistics and reports");
  cmd->require_subcommand(1, 1);

  auto traj = std::make_shared<TrajArgs>();
  CLI::App* t =
      cmd->add_subcommand("traj", "APE/RPE of an estimated trajectory, as evo computes them");
  t->add_option("--gt", traj->gt, "Ground-truth trajectory (TUM or KITTI)");
  t->add_option("--est", traj->est, "Estimated trajectory (same format)");
  t->add_option("--format", traj->format, "tum | kitti | auto (default: by column count)");
  t->add_option("--align", traj->align, "none | se3 | sim3 (default sim3)");
  t->add_option("--delta", traj->delta, "RPE pair distance (default 1)");
  t->add_option("--delta-unit", traj->delta_unit, "frames | m (evo's path-length pairs)");
  t->add_option("--max-diff", traj->max_diff, "Max. timestamp difference (s), default 0.01");
  t->add_option("--protocol", traj->protocol, "evo | snippet5 (AF-SfMLearner's 5-frame ATE)");
  t->add_option("--json", traj->json, "Write the metrics as JSON (layout in docs/architecture.md)");
  t->add_flag("--print-config", traj->print_config, "Print the resolved config and exit");
  AddConfigOptions(t, &traj->config);
  t->callback([traj] { RunTraj(*traj); });

  auto depth = std::make_shared<DepthArgs>();
  CLI::App* d = cmd->add_subcommand("depth", "Depth metrics of monodepth2's compute_errors");
  d->add_option("--gt", depth->gt, "Ground-truth depth folder (or sequence folder)");
  d->add_option("--pred", depth->pred, "Predicted depth folder (files paired by name)");
  d->add_option("--preset", depth->preset, "hamlyn (1-300 mm) | scared (0-150 mm) | none");
  d->add_option("--min", depth->min, "Min. depth in metres (overrides the preset)");
  d->add_option("--max", depth->max, "Max. depth in metres (overrides the preset)");
  // Two plain flags: CLI11 2.1 sets an optional<bool> even when the flag is absent.
  CLI::Option* on = d->add_flag("--median-scale", depth->median_scale,
                                "Per-image median scaling (default: on for presets, off for none)");
  d->add_flag("--no-median-scale", depth->no_median_scale, "No median scaling")->excludes(on);
  d->add_option("--gt-unit", depth->gt_unit, "Metres per ground-truth PNG unit");
  d->add_option("--pred-unit", depth->pred_unit, "Metres per predicted PNG unit");
  d->add_option("--json", depth->json, "Write the metrics (means + per image) as JSON");
  d->add_flag("--print-config", depth->print_config, "Print the resolved config and exit");
  AddConfigOptions(d, &depth->config);
  d->callback([depth] { RunDepth(*depth); });

  auto cmp = std::make_shared<CompareArgs>();
  CLI::App* c = cmd->add_subcommand(
      "compare", "Table, pairwise tests and report.html (box plots, trajectories) over runs");
  c->add_option("--out", cmp->out, "Output folder (report.html, summary.json, summary.md)");
  c->add_option("--gt", cmp->gt, "Ground truth for run folders without one");
  c->add_option("--samples", cmp->samples, "frames (per-frame errors) | runs (one rmse per input)");
  c->add_option("--title", cmp->title, "Report title");
  c->add_flag("--print-config", cmp->print_config, "Print the resolved config and exit");
  AddConfigOptions(c, &cmp->config);
  c->add_option("inputs", cmp->inputs,
                "eval JSON files or run folders; LABEL=PATH pools inputs into one method");
  c->callback([cmp] { RunCompare(*cmp); });
}

}  // namespace bodyslam::exe
