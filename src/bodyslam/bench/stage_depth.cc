// Depth stage of `bodyslam bench`: ZoeDepth's official full-size architecture with random
// weights, one forward pass (model(x): PrepForMidas, BEiT-L/16, DPT, metric head; no flip
// augmentation) per frame, next to bench/zoe_peer.py when it exists.
#include <torch/torch.h>

#include "bodyslam/bench/flops.h"
#include "bodyslam/bench/process.h"
#include "bodyslam/bench/stages.h"
#include "bodyslam/bench/stats.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/models/zoe/zoe_model.h"

namespace bodyslam::bench {

namespace {
constexpr double kGiga = 1e9;

zoe::Variant ParseVariant(const std::string& v) {
  if (v == "N") return zoe::Variant::kN;
  if (v == "K") return zoe::Variant::kK;
  return zoe::Variant::kNK;
}
}  // namespace

Json RunDepthStage(StageContext& context) {
  const DepthBenchOptions& o = context.options.depth;
  log::Info("bench depth: ZoeD_", o.variant, " (official size, random weights) at ", o.height, "x",
            o.width, ", ", context.threads, " thread(s)");
  Json ours;
  double our_ms = 0;
  double flops = 0;
  int64_t params = 0;
  {
    const PeakRssScope rss;  // the model's weights are part of this stage's peak
    torch::manual_seed(0);
    zoe::ZoeDepth model(zoe::ZoeConfig::Official(ParseVariant(o.variant)));
    model->RandomizeParameters(0);
    model->eval();
    for (const auto& p : model->parameters()) params += p.numel();
    c10::InferenceMode guard;
    const torch::Tensor x = torch::rand({1, 3, o.height, o.width});
    torch::Tensor depth;
    {
      FlopCounter counter;  // one untimed pass, counted (it is also the first warm-up pass)
      depth = model->Forward(x).metric_depth;
      flops = static_cast<double>(counter.total());
    }
    for (int i = 1; i < o.warmup; ++i) depth = model->Forward(x).metric_depth;
    std::vector<double> ms;
    for (int r = 0; r < o.repeats; ++r) {
      Stopwatch watch;
      depth = model->Forward(x).metric_depth;
      ms.push_back(1000.0 * watch.Seconds());
    }
    if (!torch::isfinite(depth).all().item<bool>())
      throw Error("bench depth: ZoeDepth produced non-finite depth");
    our_ms = Summarize(ms).median;
    ours["ms_per_frame"] = StatsJson(ms);
    ours["gflops"] = flops / (our_ms / 1000.0) / kGiga;
    ours["peak_fraction"] = PeakFraction(flops, our_ms / 1000.0, context.peak_gflops);
    ours["peak_rss_mb"] = rss.PeakMb();
    ours["peak_rss_method"] = rss.method();
    ours["rss_before_model_mb"] = rss.rss_before_mb();
    ours["output_shape"] = depth.sizes().vec();
  }
  PeerRun peer;
  if (o.variant == "NK") {
    peer.absent_reason = "bench/zoe_peer.py implements ZoeD_N and ZoeD_K only";
  } else {
    peer = RunPeer(
      context, "zoe_peer.py",
      {"--mode", "forward", "--variant", o.variant, "--height", std::to_string(o.height), "--width",
       std::to_string(o.width), "--warmup", std::to_string(std::max(o.warmup, 1)), "--repeats",
       std::to_string(o.repeats), "--threads", std::to_string(context.threads)},
      "depth_peer.json");
  }

  Json out;
  out["what"] = Str("ZoeD_", o.variant, " forward (model(x), no flip augmentation) at ", o.height,
                    "x", o.width, ", random weights");
  out["threads"] = context.threads;
  out["flops_per_frame"] = flops;
  out["params"] = {{"ours", params}};
  out["ours"] = ours;
  Json peer_figures;
  if (peer.ran) {
    const std::vector<double> ms = peer.result.at("ms_samples").get<std::vector<double>>();
    const double peer_ms = Summarize(ms).median;
    peer_figures["ms_per_frame"] = StatsJson(ms);
    peer_figures["gflops"] = flops / (peer_ms / 1000.0) / kGiga;
    peer_figures["peak_fraction"] = PeakFraction(flops, peer_ms / 1000.0, context.peak_gflops);
    peer_figures["peak_rss_mb"] = peer.result.value("peak_rss_mb", 0.0);
    peer_figures["process_max_rss_mb"] = peer.max_rss_mb;
    if (peer.result.contains("params")) {
      out["params"]["peer"] = peer.result.at("params");
      out["params_equal"] = peer.result.at("params").get<int64_t>() == params;
    }
    if (const auto s = Speedup(peer_ms, our_ms)) out["speedup"] = *s;
  }
  out["peer"] = PeerJson(peer, peer_figures);
  out["peak_fraction"] = ours["peak_fraction"];
  return out;
}

}  // namespace bodyslam::bench
