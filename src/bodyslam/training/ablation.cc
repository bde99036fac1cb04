#include "bodyslam/training/ablation.h"

#include <fstream>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/eval/report.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "bodyslam/training/trainer.h"
#include "bodyslam/training/validation.h"

namespace bodyslam::training {
namespace fs = std::filesystem;

std::pair<std::string, std::vector<std::string>> ParseSweep(const std::string& sweep) {
  const size_t eq = sweep.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == sweep.size())
    throw UsageError(Str("--sweep '", sweep, "': expected key.path=v1,v2[,...]"));
  std::vector<std::string> values;
  std::string current;
  int depth = 0;
  for (char c : sweep.substr(eq + 1)) {
    if (c == '[' || c == '{') ++depth;
    if (c == ']' || c == '}') --depth;
    if (c == ',' && depth == 0) {
      values.push_back(current);
      current.clear();
    } else {
      current += c;
    }
  }
  values.push_back(current);
  for (const auto& v : values)
    if (v.empty()) throw UsageError(Str("--sweep '", sweep, "': empty value"));
  return {sweep.substr(0, eq), values};
}

namespace {

// A folder name for a setting label: keeps it readable, replaces what file systems dislike.
std::string FolderName(const std::string& label) {
  std::string out;
  for (char c : label)
    out += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '=' || c == '-' ||
            c == '_')
               ? c
               : '_';
  return out;
}

bool Finished(const fs::path& run, int64_t steps) {
  if (!fs::exists(run / "best.pt") || !fs::exists(run / "metrics.csv")) return false;
  std::ifstream in(run / "metrics.csv");
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return std::strtoll(last.c_str(), nullptr, 10) >= steps;
}

}  // namespace

AblationSummary RunAblation(const AblationRequest& request) {
  if (request.sweeps.empty()) throw UsageError("bodyslam ablate: at least one --sweep is required");
  if (request.seeds < 1) throw UsageError("bodyslam ablate: --seeds must be >= 1");
  // Settings: the cartesian product of the sweeps, as lists of assignments.
  std::vector<std::vector<std::string>> settings = {{}};
  for (const auto& sweep : request.sweeps) {
    const auto [key, values] = ParseSweep(sweep);
    std::vector<std::vector<std::string>> next;
    for (const auto& s : settings)
      for (const auto& v : values) {
        auto t = s;
        t.push_back(key + "=" + v);
        next.push_back(t);
      }
    settings = next;
  }
  EnsureDirectory(request.out);
  if (request.test.empty())
    log::Warn(
        "ablate: no --test sequences; the runs are scored on data.val, the sequences that "
        "chose each best.pt (a biased score)");
  AblationSummary summary;
  std::vector<eval::MethodSamples> methods;
  for (const auto& assignments : settings) {
    std::string label;
    for (const auto& a : assignments) label += (label.empty() ? "" : ", ") + a;
    summary.settings.push_back(label);
    eval::MethodSamples method;
    method.label = label;
    for (int seed = 0; seed < request.seeds; ++seed) {
      ConfigSource source =
          request.config.empty() ? ConfigSource() : ConfigSource::FromFile(request.config);
      source.ApplyOverrides(request.sets);
      source.ApplyOverrides(assignments);
      CycleVoTrainConfig base = LoadOptions<CycleVoTrainConfig>(source);
      source.ApplyOverride(Str("train.seed=", base.train.seed + seed));
      const CycleVoTrainConfig config = LoadOptions<CycleVoTrainConfig>(source);
      if (config.data.val.empty() && request.test.empty())
        throw ConfigError("data.val",
                          "ablate scores every run on --test sequences, or on data.val: give one");
      for (const fs::path& t : request.test)
        for (const auto* used : {&config.data.train, &config.data.val})
          for (const fs::path& u : *used)
            if (fs::weakly_canonical(t) == fs::weakly_canonical(u))
              throw UsageError(Str("bodyslam ablate: --test sequence '", t.string(),
                                   "' is also in data.train or data.val; score on sequences the "
                                   "runs never saw"));
      const fs::path run = request.out / FolderName(label) / Str("seed_", seed);
      summary.runs.push_back(run);
      if (Finished(run, config.train.steps)) {
        log::Info("ablate: ", label, " seed ", seed, ": finished earlier, reusing ", run.string());
      } else {
        log::Info("ablate: training ", label, " seed ", seed, " -> ", run.string());
        TrainRequest train{run, /*resume=*/fs::exists(run / "checkpoints" / "last.pt")};
        TrainCycleVo(config, train);
      }
      models::PoseEstimator estimator =
          models::PoseEstimator::Load(run / "best.pt", config.runtime.device);
      const ValidationSet val(request.test.empty() ? config.data.val : request.test,
                              estimator.input());
      std::vector<fs::path> paths;
      const auto results =
          val.Evaluate([&](const uint8_t* prev, const uint8_t* cur,
                           int n) { return estimator.EstimateCropped(prev, cur, n); },
                       &paths);
      for (size_t i = 0; i < results.size(); ++i) {
        const auto& r = results[i];
        auto add = [&](const char* key, const std::vector<double>& frames, double rmse) {
          auto& v = method.metrics[key];
          if (request.samples == eval::SampleUnit::kFrames)
            v.insert(v.end(), frames.begin(), frames.end());
          else
            v.push_back(rmse);
        };
        add("ate", r.ate, r.ate_stats.rmse);
        add("rte", r.rte, r.rte_stats.rmse);
        add("rre_deg", r.rre_deg, r.rre_stats.rmse);
        method.sources.push_back(Str(run.string(), " on ", paths[i].string()));
        if (seed == 0) {
          eval::TrackSamples track;
          track.name = Str(paths[i].filename().string(), " (seed 0)");
          for (size_t k = 0; k < r.ref.size(); ++k) {
            track.timestamps.push_back(r.ref[k].timestamp);
            track.gt_xyz.push_back(r.ref[k].world_from_cam.translation());
            track.est_xyz.push_back(r.est_aligned[k].world_from_cam.translation());
          }
          track.ate = r.ate;
          method.tracks.push_back(track);
        }
      }
    }
    methods.push_back(method);
  }
  eval::ReportOptions options;
  options.title = "BodySLAM ablation: " +
                  [&] {
                    std::string s;
                    for (const auto& sweep : request.sweeps) s += (s.empty() ? "" : " x ") + sweep;
                    return s;
                  }() +
                  Str(" (", request.seeds, " seed(s), ",
                      NameOf(request.samples, eval::kSampleUnitNames), " samples, scored on ",
                      request.test.empty() ? std::string("data.val: biased")
                                           : Str(request.test.size(), " test sequence(s)"),
                      ")");
  eval::WriteComparisonReport(request.out, methods, options);
  summary.report = request.out / "report.html";
  return summary;
}

}  // namespace bodyslam::training
