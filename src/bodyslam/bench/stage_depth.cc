// Depth stage of `bodyslam bench`: ZoeDepth's official full-size architecture with random
// weights, one forward pass (model(x): PrepForMidas, BEiT-L/16, DPT, metric head; no flip
// augmentation) per frame, next to bench/zoe_peer.py when it exists.
#include <torch/torch.h>

#include <map>

#include "bodyslam/bench/flops.h"
#include "bodyslam/bench/process.h"
#include "bodyslam/bench/stages.h"
#include "bodyslam/bench/stats.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/precision.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/models/zoe/zoe_model.h"

namespace bodyslam::bench {

namespace {
constexpr double kGiga = 1e9;
}  // namespace

Json RunDepthStage(StageContext& context) {
  const DepthBenchOptions& o = context.options.depth;
  const char* variant = NameOf(o.variant, zoe::kVariantNames);
  log::Info("bench depth: ZoeD_", variant, " (official size, random weights) at ", o.height, "x",
            o.width, ", ", context.threads, " thread(s)");
  // Our rows by precision ("fp32" -> `ours`, "bf16" -> `bf16.ours`); a precision this CPU cannot
  // run gets a skip reason instead.
  std::map<std::string, Json> rows;
  std::map<std::string, double> row_ms;
  double flops = 0;
  int64_t params = 0;
  {
    const PeakRssScope rss;  // the model's weights are part of this stage's peak
    torch::manual_seed(0);
    zoe::ZoeDepth model(zoe::ZoeConfig::Official(o.variant));
    model->RandomizeParameters(0);
    model->eval();
    for (const auto& p : model->parameters()) params += p.numel();
    c10::InferenceMode guard;
    const torch::Tensor x = torch::rand({1, 3, o.height, o.width});
    torch::Tensor fp32_depth;
    for (const std::string& precision : o.precisions) {
      Json ours;
      if (precision == "bf16" && !zoe::ZoeDepthImpl::Bf16Supported()) {
        ours["skipped"] = "this CPU has no AVX512-BF16 (or LibTorch has no oneDNN)";
        log::Info("bench depth: bf16 row skipped: no AVX512-BF16 on this CPU");
        rows[precision] = ours;
        continue;
      }
      model->SetPrecision(ValueOf(precision, kPrecisionNames, "bench.depth.precisions"));
      torch::Tensor depth;
      {
        FlopCounter counter;  // one untimed pass, counted (it is also the first warm-up pass)
        depth = model->Forward(x).metric_depth;
        const double counted = static_cast<double>(counter.total());
        if (flops == 0) flops = counted;
        ours["flops_counted"] = counted;
      }
      for (int i = 1; i < o.warmup; ++i) depth = model->Forward(x).metric_depth;
      std::vector<double> ms;
      for (int r = 0; r < o.repeats; ++r) {
        Stopwatch watch;
        depth = model->Forward(x).metric_depth;
        ms.push_back(1000.0 * watch.Seconds());
      }
      if (!torch::isfinite(depth).all().item<bool>())
        throw Error(Str("bench depth: ZoeDepth (", precision, ") produced non-finite depth"));
      const double median_ms = Summarize(ms).median;
      row_ms[precision] = median_ms;
      ours["precision"] = precision;
      ours["ms_per_frame"] = StatsJson(ms);
      ours["gflops"] = flops / (median_ms / 1000.0) / kGiga;
      ours["peak_fraction"] = PeakFraction(flops, median_ms / 1000.0, context.peak_gflops);
      ours["peak_rss_mb"] = rss.PeakMb();
      ours["peak_rss_method"] = rss.method();
      ours["rss_before_model_mb"] = rss.rss_before_mb();
      ours["output_shape"] = depth.sizes().vec();
      if (precision == "fp32") fp32_depth = depth;
      if (precision != "fp32" && fp32_depth.defined()) {
        // How far this precision's depth is from fp32's on the same input and weights.
        const auto rel = (depth - fp32_depth).abs() / fp32_depth.abs().clamp_min(1e-6);
        ours["depth_rel_diff_vs_fp32"] = {{"max", rel.max().item<double>()},
                                          {"mean", rel.mean().item<double>()}};
      }
      log::Info("bench depth: ours ", precision, " ", median_ms, " ms/frame");
      rows[precision] = ours;
    }
  }
  PeerRun peer;
  if (o.variant == zoe::Variant::kNK) {
    peer.absent_reason = "bench/zoe_peer.py implements ZoeD_N and ZoeD_K only";
  } else {
    peer = RunPeer(
        context, "zoe_peer.py",
        {"--mode", "forward", "--variant", variant, "--height", std::to_string(o.height), "--width",
         std::to_string(o.width), "--warmup", std::to_string(std::max(o.warmup, 1)), "--repeats",
         std::to_string(o.repeats), "--threads", std::to_string(context.threads)},
        "depth_peer.json");
  }

  Json out;
  out["what"] = Str("ZoeD_", variant, " forward (model(x), no flip augmentation) at ", o.height,
                    "x", o.width, ", random weights");
  out["threads"] = context.threads;
  out["flops_per_frame"] = flops;
  out["params"] = {{"ours", params}};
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
    for (const auto& [precision, ms] : row_ms) {
      if (const auto s = Speedup(peer_ms, ms)) rows[precision]["speedup"] = *s;
    }
  }
  out["peer"] = PeerJson(peer, peer_figures);
  // fp32: the top-level `ours` / `speedup` / `peak_fraction` (as before); bf16 under `bf16`.
  for (auto& [precision, row] : rows) {
    Json* target = &out;
    if (precision != "fp32") target = &out[precision];
    if (row.contains("speedup")) (*target)["speedup"] = row.at("speedup");
    if (row.contains("peak_fraction")) (*target)["peak_fraction"] = row.at("peak_fraction");
    (*target)["ours"] = row;
  }
  return out;
}

}  // namespace bodyslam::bench
