// SLAM stage of `bodyslam bench`: `infer` end to end (RunInfer) on rendered sequences, with the
// sequence depth backend + map (the full loop without a depth network) and in pose-only mode
// (depth.backend none), its per-stage times from timing.json, and the cost-per-frame curves
// against sequence length and resolution.
#include <algorithm>
#include <cmath>
#include <map>

#include "bodyslam/bench/process.h"
#include "bodyslam/bench/stages.h"
#include "bodyslam/bench/stats.h"
#include "bodyslam/core/config.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/io/trajectory.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/slam/loop/frame_loop.h"

namespace bodyslam::bench {
namespace fs = std::filesystem;

namespace {

fs::path FindInferConfig(const StageContext& context) {
  const fs::path& given = context.options.slam.infer_config;
  if (!given.empty()) return given;
  for (const fs::path& candidate : {fs::current_path() / "configs" / "infer.yaml",
                                    context.source_dir / "configs" / "infer.yaml"})
    if (!candidate.empty() && fs::exists(candidate)) return candidate;
  throw ConfigError("slam.infer_config",
                    "configs/infer.yaml not found in the current directory or the repository; "
                    "set slam.infer_config");
}

enum class Mode { kFull, kPoseOnly };

slam::InferOptions LoadInferOptions(const StageContext& context, Mode mode) {
  ConfigSource source = ConfigSource::FromFile(FindInferConfig(context));
  source.ApplyOverrides(context.options.slam.overrides);
  std::vector<std::string> forced = {Str("runtime.threads=", context.threads)};
  if (mode == Mode::kFull) {
    forced.push_back("depth.backend=sequence");
    forced.push_back("map.enabled=true");
  } else {
    forced.push_back("depth.backend=none");
    forced.push_back("map.enabled=false");
  }
  source.ApplyOverrides(forced);
  return LoadOptions<slam::InferOptions>(source);
}

// One RunInfer into a fresh folder; its timing.json.
Json RunOnce(const slam::InferOptions& options, const fs::path& sequence, const fs::path& out) {
  fs::remove_all(out);
  slam::RunInfer(options, sequence, out);
  return Json::parse(ReadFileToString(out / "timing.json"));
}

// Warm-up and timed runs of one mode on one sequence: fps and per-stage ms/frame (medians over
// the timed runs, with spread).
Json TimeMode(const slam::InferOptions& options, const fs::path& sequence, const fs::path& out,
              int warmup, int repeats) {
  for (int i = 0; i < warmup; ++i) RunOnce(options, sequence, out);
  const PeakRssScope rss;
  std::vector<double> fps, ms_per_frame;
  std::map<std::string, std::vector<double>> stages;
  int frames = 0;
  for (int r = 0; r < repeats; ++r) {
    const Json timing = RunOnce(options, sequence, out);
    frames = timing.at("frames").get<int>();
    fps.push_back(timing.at("fps").get<double>());
    ms_per_frame.push_back(1000.0 * timing.at("total_s").get<double>() / frames);
    for (const auto& [stage, value] : timing.at("stages").items())
      stages[stage].push_back(value.at("ms_per_frame").get<double>());
  }
  Json j;
  j["frames"] = frames;
  j["fps"] = StatsJson(fps);
  j["ms_per_frame"] = StatsJson(ms_per_frame);
  Json per_stage = Json::object();
  for (const char* stage : slam::kInferStages) {
    const auto it = stages.find(stage);
    if (it != stages.end()) per_stage[stage] = StatsJson(it->second);
  }
  j["stages_ms_per_frame"] = per_stage;
  if (stages.count("scale") && stages.count("ukf")) {
    std::vector<double> odometry;
    for (size_t i = 0; i < stages["scale"].size(); ++i)
      odometry.push_back(stages["scale"][i] + stages["ukf"][i]);
    j["odometry_ukf_ms_per_frame"] = StatsJson(odometry);
  }
  j["peak_rss_mb"] = rss.PeakMb();
  j["peak_rss_method"] = rss.method();
  return j;
}

// A sequence folder holding the first `frames` frames of `full` (links to its files).
fs::path PrefixSequence(const fs::path& full, int frames, const fs::path& dir) {
  const io::Sequence seq = io::Sequence::Open(full);
  if (static_cast<int>(seq.size()) < frames)
    throw Error(
        Str("bench slam: '", full.string(), "' has ", seq.size(), " frames, ", frames, " needed"));
  fs::remove_all(dir);
  EnsureDirectory(dir / "rgb");
  EnsureDirectory(dir / "depth");
  std::vector<fs::path> rgb, depth;
  for (const auto& e : fs::directory_iterator(full / "rgb")) rgb.push_back(e.path());
  for (const auto& e : fs::directory_iterator(full / "depth")) depth.push_back(e.path());
  std::sort(rgb.begin(), rgb.end());
  std::sort(depth.begin(), depth.end());
  for (int i = 0; i < frames; ++i) {
    fs::create_symlink(rgb[i], dir / "rgb" / rgb[i].filename());
    fs::create_symlink(depth[i], dir / "depth" / depth[i].filename());
  }
  io::Trajectory gt(seq.groundtruth().begin(), seq.groundtruth().begin() + frames);
  io::WriteTumTrajectory(dir / "groundtruth.txt", gt);
  io::Intrinsics intr = seq.intrinsics();
  intr.num_frames = frames;
  io::WriteIntrinsics(dir / "intrinsics.yaml", intr);
  return dir;
}

fs::path Render(const StageContext& context, int frames, int width, int height) {
  const fs::path dir = context.work_dir / Str("slam_seq_", width, "x", height, "_", frames);
  if (!fs::exists(dir / "intrinsics.yaml")) {
    log::Info("bench slam: rendering ", frames, " frames (", width, "x", height, ")");
    sim::RenderSynthetic(BenchSynthOptions(frames, width, height, context.options.slam.seed), dir);
  }
  return dir;
}

}  // namespace

Json RunSlamStage(StageContext& context) {
  const SlamBenchOptions& o = context.options.slam;
  const slam::InferOptions full = LoadInferOptions(context, Mode::kFull);
  const slam::InferOptions pose_only = LoadInferOptions(context, Mode::kPoseOnly);
  const fs::path sequence = Render(context, o.frames, o.width, o.height);
  const fs::path runs = context.work_dir / "slam_runs";

  Json out;
  out["what"] = Str("bodyslam infer end to end on a rendered ", o.width, "x", o.height,
                    " sequence (", o.frames,
                    " frames): `full` = depth.backend sequence (no depth network) + "
                    "scale + UKF + pose graph + TSDF map; `pose_only` = depth.backend none");
  out["infer_config"] = FindInferConfig(context).string();
  out["pose_checkpoint"] = full.pose.checkpoint.string();
  out["threads"] = context.threads;
  log::Info("bench slam: full loop (sequence depth), ", o.warmup, " + ", o.repeats, " runs");
  out["full"] = TimeMode(full, sequence, runs / "full", o.warmup, o.repeats);
  log::Info("bench slam: pose-only, ", o.warmup, " + ", o.repeats, " runs");
  out["pose_only"] = TimeMode(pose_only, sequence, runs / "pose_only", o.warmup, o.repeats);

  // Cost per frame vs length: prefixes of one long sequence; one run each (after the warm-up
  // runs above), full mode.
  Json length_curve = Json::array();
  if (!o.curve_lengths.empty()) {
    const int longest = *std::max_element(o.curve_lengths.begin(), o.curve_lengths.end());
    const fs::path long_seq = Render(context, longest, o.curve_width, o.curve_height);
    for (int n : o.curve_lengths) {
      const fs::path prefix =
          PrefixSequence(long_seq, n, context.work_dir / Str("slam_prefix_", n));
      log::Info("bench slam: length curve, ", n, " frames at ", o.curve_width, "x", o.curve_height);
      Json point = TimeMode(full, prefix, runs / Str("length_", n), 0, 1);
      point["width"] = o.curve_width;
      point["height"] = o.curve_height;
      length_curve.push_back(point);
    }
  }
  Json resolution_curve = Json::array();
  for (size_t i = 0; i + 1 < o.resolutions.size(); i += 2) {
    const int w = o.resolutions[i], h = o.resolutions[i + 1];
    const fs::path seq = Render(context, o.resolution_frames, w, h);
    log::Info("bench slam: resolution curve, ", w, "x", h, " (", o.resolution_frames, " frames)");
    Json point = TimeMode(full, seq, runs / Str("resolution_", w, "x", h), 0, 1);
    point["width"] = w;
    point["height"] = h;
    resolution_curve.push_back(point);
  }
  out["scaling"] = {
      {"what",
       "cost per frame of the full loop (one run per point, so no spread) vs sequence "
       "length (prefixes of one rendered sequence) and vs resolution"},
      {"vs_length", length_curve},
      {"vs_resolution", resolution_curve}};
  out["peer"] = {{"absent",
                  "no peer: the authors' SLAM loop is not runnable here (the peers cover the "
                  "training step, pose inference and TSDF)"}};
  return out;
}

}  // namespace bodyslam::bench
