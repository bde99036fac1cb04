// The `ddp` stage of `bodyslam bench`: training pairs/s of 1 rank and of R ranks on this
// machine, through the real path: `bodyslam launch --nproc R -- train --distributed` (TCPStore
// rendezvous + Gloo process group on loopback, the trainer of `bodyslam train`). Torch-free: the
// training runs are child processes; this file writes their config and reads their metrics.csv.
//
// Runs (each a fresh `launch`, in turn, `repeats` rounds so load drift hits all of them alike):
//   ranks_1_threads_1   1 rank  x 1 thread,  batch_size pairs per step
//   ranks_R_threads_1   R ranks x 1 thread,  batch_size pairs per rank (R x batch_size per step)
//   ranks_1_threads_R   1 rank  x R threads, R x batch_size pairs per step (the same global batch
//                       as the R-rank run: the other way to use R cores for the same training)
// The rate of a run counts the steps after the first `warmup` (start-up, first allocations and
// the data cache's first epoch are excluded): per step, global batch / step time, from rank 0's
// `seconds` column (the all-reduce makes rank 0's step the global step).
#include <cmath>
#include <fstream>
#include <sstream>

#include "bodyslam/bench/process.h"
#include "bodyslam/bench/stages.h"
#include "bodyslam/bench/stats.h"
#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"
#include "bodyslam/sim/synth.h"
#include "bodyslam/training/train_options.h"

namespace bodyslam::bench {
namespace fs = std::filesystem;

TrainRate TrainRateAfterWarmup(const fs::path& metrics_csv, int warmup) {
  std::istringstream in(ReadFileToString(metrics_csv));
  std::string line;
  if (!std::getline(in, line) || line.rfind("step,", 0) != 0)
    throw Error(Str("bench ddp: '", metrics_csv.string(), "' has no metrics.csv header"));
  TrainRate rate;
  bool have_start = false;
  double previous_seconds = 0;
  int64_t previous_step = 0;
  int line_number = 1;
  while (std::getline(in, line)) {
    ++line_number;
    if (line.empty()) continue;
    const size_t last_comma = line.rfind(',');
    char* end = nullptr;
    const long long step = std::strtoll(line.c_str(), &end, 10);
    if (last_comma == std::string::npos || end == line.c_str() || *end != ',')
      throw Error(Str("bench ddp: ", metrics_csv.string(), ":", line_number, ": malformed row"));
    const double seconds = std::strtod(line.c_str() + last_comma + 1, nullptr);
    if (step < warmup) continue;
    if (step == warmup) {
      have_start = true;
      rate.seconds = -seconds;
    } else if (have_start) {
      if (step != previous_step + 1)
        throw Error(Str("bench ddp: ", metrics_csv.string(), ":", line_number, ": step ", step,
                        " follows step ", previous_step, " (needs train.log_every: 1)"));
      rate.step_seconds.push_back(seconds - previous_seconds);
      if (rate.first_step == 0) rate.first_step = step;
      rate.last_step = step;
    }
    previous_step = step;
    previous_seconds = seconds;
  }
  if (!have_start || rate.step_seconds.empty())
    throw Error(Str("bench ddp: '", metrics_csv.string(), "' has no row for step ", warmup,
                    " or none after it"));
  rate.seconds += previous_seconds;
  return rate;
}

namespace {

struct RunSpec {
  int ranks = 1;
  int threads = 1;
  int batch_size = 1;  // per rank
  std::string name() const { return Str("ranks_", ranks, "_threads_", threads); }
  int global_batch() const { return ranks * batch_size; }
};

struct RunSamples {
  std::vector<double> pairs_per_s;  // one per timed step, over every round
  std::vector<double> step_s;
  std::vector<double> run_pairs_per_s;  // timed pairs / timed seconds, one per round
  std::vector<double> wall_s;           // whole `launch` (start-up, rendezvous, saving)
  std::vector<double> cores_used;       // CPU seconds of the launch and its ranks / wall_s
  double max_rss_mb = 0;
};

training::CycleVoTrainConfig TrainConfig(const StageContext& context, const fs::path& sequence) {
  const DdpBenchOptions& o = context.options.ddp;
  training::CycleVoTrainConfig c;
  c.data.train = {fs::absolute(sequence)};
  c.data.crop = o.crop;
  c.data.workers = 1;
  c.model = context.options.model;
  c.train.batch_size = o.batch_size;
  c.train.steps = o.warmup + o.steps;
  c.train.seed = 0;
  c.train.pool_size = o.pool_size;
  c.train.log_every = 1;
  c.train.sample_every = 0;
  c.train.checkpoint_every = 1000000;  // only the final save, after the last logged step
  c.train.keep_checkpoints = 1;
  c.train.val_every = 0;
  c.train.best_metric = training::BestMetric::kLoss;
  c.train.distributed.backend = training::CollectiveBackend::kGloo;
  c.train.distributed.timeout_s = o.timeout_s;
  c.runtime.threads = 1;
  c.runtime.log_level = log::Level::kWarning;
  return c;
}

fs::path Executable(const StageContext& context) {
  const fs::path& given = context.options.ddp.executable;
  const fs::path exe = given.empty() ? SelfExe() : given;
  if (!fs::exists(exe))
    throw Error(Str("bench ddp: ddp.executable '", exe.string(), "' does not exist"));
  if (given.empty() && exe.filename() != "bodyslam")
    throw Error(Str("bench ddp: this executable ('", exe.string(),
                    "') is not bodyslam; set ddp.executable to the bodyslam binary"));
  return exe;
}

Json Figures(const RunSpec& spec, const RunSamples& s) {
  Json j;
  j["ranks"] = spec.ranks;
  j["threads_per_rank"] = spec.threads;
  j["batch_size_per_rank"] = spec.batch_size;
  j["global_batch"] = spec.global_batch();
  j["pairs_per_s"] = StatsJson(s.pairs_per_s);
  j["step_s"] = StatsJson(s.step_s);
  j["timed_pairs_per_s"] = StatsJson(s.run_pairs_per_s);
  j["launch_wall_s"] = StatsJson(s.wall_s);
  // How much of the machine the run got: below ranks x threads_per_rank when other processes
  // compete for the cores (then the rates say more about the load than about the scaling).
  j["cores_used"] = StatsJson(s.cores_used);
  j["cores_requested"] = spec.ranks * spec.threads;
  j["max_rss_mb"] = s.max_rss_mb;
  j["peak_rss_method"] = "child_maxrss (the largest of the launcher and its ranks)";
  return j;
}

}  // namespace

Json RunDdpStage(StageContext& context) {
  const DdpBenchOptions& o = context.options.ddp;
  const fs::path exe = Executable(context);
  const fs::path dir = context.work_dir / "ddp";
  EnsureDirectory(dir);
  const fs::path sequence = dir / "sequence";
  log::Info("bench ddp: rendering ", o.frames, " frames (", o.width, "x", o.height, ")");
  sim::RenderSynthetic(BenchSynthOptions(o.frames, o.width, o.height, o.seed), sequence);
  const training::CycleVoTrainConfig base = TrainConfig(context, sequence);
  const fs::path config = dir / "train.yaml";
  WriteFileAtomic(config, ToYaml(base, /*with_docs=*/false));

  const std::vector<RunSpec> specs = {
      {1, 1, o.batch_size}, {o.ranks, 1, o.batch_size}, {1, o.ranks, o.ranks * o.batch_size}};
  std::vector<RunSamples> samples(specs.size());
  for (int round = 0; round < o.repeats; ++round) {
    for (size_t i = 0; i < specs.size(); ++i) {
      const RunSpec& spec = specs[i];
      const fs::path run = dir / Str("round", round, "_", spec.name());
      fs::remove_all(run);
      const std::vector<std::string> argv = {
          exe.string(), "launch",
          "--nproc",    std::to_string(spec.ranks),
          "--",         "train",
          "--config",   config.string(),
          "--out",      run.string(),
          "--set",      Str("runtime.threads=", spec.threads),
          "--set",      Str("train.batch_size=", spec.batch_size)};
      log::Info("bench ddp: round ", round + 1, "/", o.repeats, ": ", spec.ranks, " rank(s) x ",
                spec.threads, " thread(s), ", spec.global_batch(), " pairs per step");
      // OpenMP/OpenBLAS pools sized like the intra-op threads (torch::set_num_threads covers
      // OpenMP; the variables make sure no library starts one thread per core on its own).
      const ChildResult child = RunChild(argv, {Str("OMP_NUM_THREADS=", spec.threads),
                                                Str("OPENBLAS_NUM_THREADS=", spec.threads)});
      if (child.exit_code != 0 || !fs::exists(run / "metrics.csv")) {
        log::Err(child.output);
        throw Error(Str("bench ddp: `bodyslam launch --nproc ", spec.ranks,
                        " -- train` failed (exit ", child.exit_code, "); run folder '",
                        run.string(), "'"));
      }
      const TrainRate rate = TrainRateAfterWarmup(run / "metrics.csv", o.warmup);
      if (rate.last_step != o.warmup + o.steps)
        throw Error(Str("bench ddp: '", (run / "metrics.csv").string(), "' ends at step ",
                        rate.last_step, ", expected ", o.warmup + o.steps));
      RunSamples& s = samples[i];
      for (double t : rate.step_seconds) {
        s.step_s.push_back(t);
        s.pairs_per_s.push_back(t > 0 ? spec.global_batch() / t : 0);
      }
      s.run_pairs_per_s.push_back(rate.step_seconds.size() * spec.global_batch() / rate.seconds);
      s.wall_s.push_back(child.seconds);
      s.cores_used.push_back(child.seconds > 0 ? child.cpu_seconds / child.seconds : 0);
      s.max_rss_mb = std::max(s.max_rss_mb, child.max_rss_mb);
    }
  }

  Json result;
  Json& cfg = result["config"];
  cfg["path"] =
      "bodyslam launch --nproc R -- train --distributed (TCPStore + ProcessGroupGloo, "
      "127.0.0.1)";
  cfg["backend"] = "gloo";
  const cyclevo::NetworkOptions& m = context.options.model;
  cfg["model"] = {
      {"encoder_widths", m.encoder_widths},
      {"residual_blocks", m.residual_blocks},
      {"pose_conv_width", m.pose_conv_width},
      {"pose_hidden", m.pose_hidden},
      {"norm", NameOf(m.norm, cyclevo::kNormNames)},
      {"translate", NameOf(m.translate, cyclevo::kTranslateNames)},
      {"discriminator",
       {{"variant", NameOf(m.discriminator.variant, cyclevo::kDiscriminatorVariantNames)},
        {"base_width", m.discriminator.base_width},
        {"n_layers", m.discriminator.n_layers}}}};
  cfg["model_note"] = "the `model` section (default: the paper's architecture)";
  cfg["crop"] = o.crop;
  cfg["batch_size_per_rank"] = o.batch_size;
  cfg["pool_size"] = o.pool_size;
  cfg["warmup_steps_excluded"] = o.warmup;
  cfg["timed_steps"] = o.steps;
  cfg["rounds"] = o.repeats;
  cfg["frames"] = o.frames;
  cfg["frame_size"] = {o.width, o.height};
  cfg["data_workers_per_rank"] = base.data.workers;
  Json runs = Json::object();
  for (size_t i = 0; i < specs.size(); ++i) runs[specs[i].name()] = Figures(specs[i], samples[i]);
  result["runs"] = runs;

  const double one = Summarize(samples[0].pairs_per_s).median;
  const double ranks = Summarize(samples[1].pairs_per_s).median;
  const double threads = Summarize(samples[2].pairs_per_s).median;
  result["scaling_efficiency"] = ranks / (o.ranks * one);
  result["scaling_efficiency_of"] =
      Str(specs[1].name(), " vs ", specs[0].name(), ": median pairs/s of ", o.ranks,
          " ranks x 1 thread / (", o.ranks, " x median pairs/s of 1 rank x 1 thread)");
  // The alternative use of the same cores: one process with R threads at the same global batch.
  result["thread_scaling_efficiency"] = threads / (o.ranks * one);
  result["ranks_over_threads"] = ranks / threads;
  result["ranks_over_threads_of"] =
      Str("median pairs/s of ", specs[1].name(), " / that of ", specs[2].name(), " (both ",
          specs[1].global_batch(), " pairs per step)");
  return result;
}

}  // namespace bodyslam::bench
