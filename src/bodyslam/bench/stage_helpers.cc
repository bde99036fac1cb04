// Helpers shared by the stages of `bodyslam bench` (declared in stages.h): the peer runner, the
// speedup / peak-fraction arithmetic and the load average. Torch-free (library bench_core).
#include <cmath>
#include <fstream>

#include "bodyslam/bench/process.h"
#include "bodyslam/bench/stages.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/core/log.h"

namespace bodyslam::bench {
namespace fs = std::filesystem;

std::optional<double> Speedup(double peer_time, double our_time) {
  if (!(peer_time > 0) || !(our_time > 0)) return std::nullopt;
  return peer_time / our_time;
}

Json PeerJson(const PeerRun& peer, const Json& figures) {
  if (!peer.ran) return Json{{"absent", peer.absent_reason}};
  Json j = figures;
  j["seconds"] = peer.seconds;
  return j;
}

Json PeakFraction(double flops, double seconds, double peak_gflops) {
  if (!(peak_gflops > 0) || !(seconds > 0)) return nullptr;
  return flops / seconds / 1e9 / peak_gflops;
}

std::vector<double> LoadAverage() {
  std::ifstream in("/proc/loadavg");
  std::vector<double> load(3, std::nan(""));
  in >> load[0] >> load[1] >> load[2];
  return load;
}

PeerRun RunPeer(const StageContext& context, const std::string& script,
                const std::vector<std::string>& args, const std::string& json_name) {
  PeerRun run;
  if (!context.options.bench.peers) {
    run.absent_reason = "peers off (bench.peers: false)";
    return run;
  }
  const fs::path path = context.peer_dir / script;
  if (!fs::exists(path)) {
    run.absent_reason = Str("'", path.string(), "' does not exist");
    return run;
  }
  if (!fs::exists(context.options.bench.python)) {
    run.absent_reason =
        Str("bench.python '", context.options.bench.python.string(), "' does not exist");
    return run;
  }
  const fs::path json = context.work_dir / json_name;
  fs::remove(json);
  std::vector<std::string> argv = {context.options.bench.python.string(), path.string()};
  argv.insert(argv.end(), args.begin(), args.end());
  argv.push_back("--json");
  argv.push_back(json.string());
  log::Info("bench: peer ", script, " (", context.threads, " thread(s))");
  const ChildResult child = RunChild(argv, {Str("OMP_NUM_THREADS=", context.threads)});
  if (child.exit_code != 0 || !fs::exists(json)) {
    log::Err(child.output);
    throw Error(Str("bench: peer '", path.string(), "' failed (exit ", child.exit_code, ")"));
  }
  run.ran = true;
  run.result = Json::parse(ReadFileToString(json));
  run.max_rss_mb = child.max_rss_mb;
  run.seconds = child.seconds;
  return run;
}

}  // namespace bodyslam::bench
