// Network stages of `bodyslam bench`: peak (dense products), train (one CycleVO training step)
// and pose (PoseEstimator), next to bench/cyclevo_peer.py.
#include <torch/torch.h>
#include <torch/version.h>

#include <random>

#include "bodyslam/bench/bench.h"
#include "bodyslam/bench/flops.h"
#include "bodyslam/bench/process.h"
#include "bodyslam/bench/stages.h"
#include "bodyslam/bench/stats.h"
#include "bodyslam/core/config.h"
#include "bodyslam/core/log.h"
#include "bodyslam/core/timer.h"
#include "bodyslam/models/cyclevo/fast_layers.h"
#include "bodyslam/models/cyclevo/losses.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/winograd_conv.h"
#include "bodyslam/models/posenet/module_state.h"
#include "bodyslam/models/posenet/pose_modules.h"
#include "bodyslam/models/posenet/pose_network.h"
#include "bodyslam/models/runtime/torch_runtime.h"
#include "bodyslam/training/image_pool.h"
#include "bodyslam/training/train_options.h"
#include "bodyslam/training/train_step.h"

namespace bodyslam::bench {
namespace fs = std::filesystem;

namespace {

constexpr double kGiga = 1e9;

int64_t CountParameters(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

// "64,128,256".
std::string JoinInts(const std::vector<int>& values) {
  std::string out;
  for (size_t i = 0; i < values.size(); ++i) out += (i ? "," : "") + std::to_string(values[i]);
  return out;
}

// The peer's architecture flags for a NetworkOptions.
std::vector<std::string> ArchitectureArgs(const cyclevo::NetworkOptions& net) {
  const std::string widths = JoinInts(net.encoder_widths);
  return {"--crop",
          std::to_string(net.crop),
          "--widths",
          widths,
          "--residual-blocks",
          std::to_string(net.residual_blocks),
          "--pose-conv-width",
          std::to_string(net.pose_conv_width),
          "--pose-hidden",
          std::to_string(net.pose_hidden),
          "--d-base",
          std::to_string(net.discriminator.base_width),
          "--d-layers",
          std::to_string(net.discriminator.n_layers),
          "--norm",
          NameOf(net.norm, cyclevo::kNormNames),
          "--init-gain",
          std::to_string(net.init_gain),
          "--pose-pool",
          NameOf(net.pose_pool, cyclevo::kPosePoolNames),
          "--flow-input",
          net.flow_input ? "1" : "0",
          "--flow-levels",
          JoinInts(net.flow_levels)};
}

void RequirePeerMirrors(const cyclevo::NetworkOptions& net) {
  if (net.discriminator.variant != cyclevo::DiscriminatorVariant::kPatchGan ||
      net.init != cyclevo::Init::kNormal || net.coordinates ||
      net.pose_pool == cyclevo::PosePool::kFlatten)
    throw UsageError(
        "bench: bench/cyclevo_peer.py mirrors model.discriminator.variant: patchgan, "
        "model.init: normal, model.coordinates false and model.pose_pool mean or moments only");
}

// Times `fn` once per sample after `warmup` untimed calls; seconds per call.
template <typename F>
std::vector<double> TimeCalls(int warmup, int repeats, int calls_per_sample, F&& fn) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> samples;
  for (int r = 0; r < repeats; ++r) {
    Stopwatch watch;
    for (int i = 0; i < calls_per_sample; ++i) fn();
    samples.push_back(watch.Seconds() / calls_per_sample);
  }
  return samples;
}

// Writes a pose file (the format of models/posenet/pose_network.h) of a random network.
void WriteRandomPoseFile(const cyclevo::NetworkOptions& net, const fs::path& file) {
  torch::manual_seed(0);
  models::PoseNet module(net);
  cyclevo::InitWeights(*module, net);
  module->pose_tail->ResetOutputBias();
  torch::serialize::OutputArchive archive;
  archive.write("format", c10::IValue(std::string(models::kPoseFileFormat)));
  archive.write("version", c10::IValue(models::kPoseFileVersion));
  archive.write("network", c10::IValue(ToYaml(models::NetworkDoc{net}, /*with_docs=*/false)));
  archive.write("crop", c10::IValue(static_cast<int64_t>(net.crop)));
  archive.write("resize_shorter", c10::IValue(static_cast<int64_t>(0)));
  models::SaveModuleState(archive, "", *module);
  models::SaveArchiveAtomic(archive, file);
}

// The network description and crop stored in a pose file.
cyclevo::NetworkOptions ReadPoseFileNetwork(const fs::path& file) {
  auto archive = models::OpenArchive(file);
  models::NetworkDoc doc = LoadOptions<models::NetworkDoc>(
      ConfigSource::FromString(models::ReadString(archive, "network", file), file.string()));
  doc.model.crop = static_cast<int>(models::ReadInt(archive, "crop", file));
  return doc.model;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Json RunPeakStage(StageContext& context) {
  const PeakBenchOptions& o = context.options.peak;
  c10::InferenceMode guard;
  Json kernels = Json::object();
  double best = 0;
  std::string best_name;
  auto record = [&](const std::string& name, double flops, const std::vector<double>& seconds,
                    const std::string& what) {
    std::vector<double> gflops;
    for (double s : seconds) gflops.push_back(flops / s / kGiga);
    const SampleStats stats = Summarize(gflops);
    kernels[name] = {{"what", what}, {"flops", flops}, {"gflops", StatsJson(gflops)}};
    if (stats.median > best) {
      best = stats.median;
      best_name = name;
    }
  };
  for (int n : o.sizes) {
    const torch::Tensor a = torch::randn({n, n});
    const torch::Tensor b = torch::randn({n, n});
    torch::Tensor c;
    const auto seconds = TimeCalls(1, o.repeats, 1, [&] { c = torch::mm(a, b); });
    record(Str("mm_", n), 2.0 * n * n * n, seconds, Str("torch::mm ", n, "x", n, " float32"));
  }
  if (o.conv_kernels) {
    for (int n : o.sizes) {
      // A 1x1 convolution over a 32x32 grid is the GEMM [1024, n] x [n, n], through oneDNN.
      const torch::Tensor x = torch::randn({1, n, 32, 32});
      const torch::Tensor w = torch::randn({n, n, 1, 1});
      torch::Tensor y;
      const auto seconds = TimeCalls(1, o.repeats, 1, [&] { y = torch::conv2d(x, w); });
      record(Str("conv1x1_", n), 2.0 * 1024 * n * n, seconds,
             Str("torch::conv2d 1x1, ", n, "->", n, " channels, 32x32 (GEMM 1024x", n, "x", n,
                 ", oneDNN)"));
    }
    const torch::Tensor x = torch::randn({1, 256, 32, 32});
    const torch::Tensor w = torch::randn({256, 256, 3, 3});
    torch::Tensor y;
    const auto seconds = TimeCalls(1, o.repeats, 4, [&] { y = torch::conv2d(x, w, {}, 1, 1); });
    record("conv3x3_256", 2.0 * 256 * 9 * 256 * 32 * 32, seconds,
           "torch::conv2d 3x3, 256->256 channels, 32x32, padding 1 (oneDNN)");
  }
  context.peak_gflops = best;
  Json out;
  out["what"] = "dense products of the same LibTorch; peak = the fastest kernel's median";
  out["torch_version"] = TORCH_VERSION;
  out["threads"] = torch::get_num_threads();
  out["kernels"] = kernels;
  out["peak_gflops"] = best;
  out["peak_kernel"] = best_name;
  return out;
}

// ---------------------------------------------------------------------------------------------

// The training step `bench train` times: the paper's (this section's crop and batch, the loss
// and train.* defaults: Adam 2e-4 (0.5, 0.999)), or that of the training config train.config names.
struct BenchedStep {
  std::string name;  // "paper" or the config's file name
  cyclevo::NetworkOptions net;
  cyclevo::LossOptions loss;
  training::TrainOptions train;  // Adam's lr and betas, the image pools' size
  int batch_size = 0;
};

BenchedStep StepToTime(const TrainBenchOptions& o, const cyclevo::NetworkOptions& model) {
  BenchedStep step;
  if (o.config.empty()) {
    step.name = "paper";
    step.net = model;
    step.net.crop = o.crop;
    step.batch_size = o.batch_size;
    step.train.pool_size = o.pool_size;
    return step;
  }
  const auto config = LoadOptions<training::CycleVoTrainConfig>(ConfigSource::FromFile(o.config));
  step.name = fs::path(o.config).filename().string();
  step.net = config.model;
  step.net.crop = config.data.crop;
  step.loss = config.loss;
  step.train = config.train;
  step.train.pool_size = o.pool_size;
  step.batch_size = config.train.batch_size;
  return step;
}

// Random frames in [-1, 1] and, for model.translate: depth, random depth (3-8 cm, in the model's
// translation unit) and the crop's intrinsics (fx = fy = 0.7 crop, centred), as the peer makes.
struct BenchBatch {
  torch::Tensor f1, f2;
  cyclevo::ViewGeometry geometry;
};

BenchBatch RandomBatch(const BenchedStep& step) {
  const int b = step.batch_size, crop = step.net.crop;
  BenchBatch batch;
  batch.f1 = torch::rand({b, 3, crop, crop}) * 2 - 1;
  batch.f2 = torch::rand({b, 3, crop, crop}) * 2 - 1;
  if (!step.net.HasDecoder()) {
    const double unit = step.net.translation_unit_m;
    batch.geometry.depth1 = (0.03 + 0.05 * torch::rand({b, 1, crop, crop})) / unit;
    batch.geometry.depth2 = (0.03 + 0.05 * torch::rand({b, 1, crop, crop})) / unit;
    const double f = 0.7 * crop, c = (crop - 1) / 2.0;
    batch.geometry.intrinsics =
        torch::tensor({f, f, c, c}, torch::kFloat).view({1, 4}).repeat({b, 1});
  }
  return batch;
}

// The peer's objective flags (bench/cyclevo_peer.py train).
std::vector<std::string> ObjectiveArgs(const BenchedStep& step) {
  const cyclevo::LossOptions& l = step.loss;
  return {"--translate",
          NameOf(step.net.translate, cyclevo::kTranslateNames),
          "--lambda1",
          std::to_string(l.lambda1),
          "--lambda2",
          std::to_string(l.lambda2),
          "--adversarial-weight",
          std::to_string(l.adversarial_weight),
          "--photometric-weight",
          std::to_string(l.photometric_weight),
          "--ssim-weight",
          std::to_string(l.ssim_weight),
          "--scales",
          std::to_string(l.photometric_scales),
          "--automask",
          l.automask ? "1" : "0",
          "--gain-compensation",
          l.gain_compensation ? "1" : "0",
          "--translation-unit",
          std::to_string(step.net.translation_unit_m),
          "--lr",
          std::to_string(step.train.lr),
          "--beta1",
          std::to_string(step.train.beta1),
          "--beta2",
          std::to_string(step.train.beta2)};
}

void RequirePeerObjective(const BenchedStep& step) {
  const cyclevo::LossOptions& l = step.loss;
  const cyclevo::LossOptions paper;
  if (step.net.translate == cyclevo::Translate::kWarp || !step.net.image_input ||
      step.net.depth_head || l.identity_weight != 0 || l.pair_weight != 0 || l.static_weight != 0 ||
      l.rotation_loss != paper.rotation_loss || l.translation_loss != paper.translation_loss ||
      l.detach_targets != paper.detach_targets)
    throw UsageError(
        Str("bench: bench/cyclevo_peer.py mirrors model.translate decoder or depth "
            "with the colour input and the loss's default pose-cycle terms without the "
            "identity, pair, static-pair and depth-head terms; ",
            step.name, " sets others"));
}

Json RunTrainStage(StageContext& context) {
  const TrainBenchOptions& o = context.options.train;
  const BenchedStep step = StepToTime(o, context.options.model);
  const cyclevo::NetworkOptions& net = step.net;
  RequirePeerMirrors(net);
  RequirePeerObjective(step);
  log::Info("bench train: CycleVO step (", step.name, "), crop ", net.crop, ", batch ",
            step.batch_size, ", ", context.threads, " thread(s)");

  Json ours;
  double our_step_s = 0;
  double flops = 0;
  {
    torch::manual_seed(0);
    cyclevo::SetWinogradConvolutions(o.conv3x3 == cyclevo::Conv3x3Kernel::kWinograd);
    cyclevo::SetFastLayers(o.fast_layers);
    training::CycleVoModels models(net, step.train);
    const BenchBatch batch = RandomBatch(step);
    // The trainer's step itself (training/train_step.h): generators with the discriminators
    // frozen, backward, discriminators on pooled detached fakes (when the adversarial weight is
    // not 0), backward, the Adam updates, the same finiteness checks.
    training::TrainStep step_runner(models, step.loss);
    uint64_t calls = 0;
    auto train_step = [&] {
      if (!step_runner.Run(batch.f1, batch.f2, 2 * calls, batch.geometry).finite)
        throw Error("bench train: non-finite loss or gradient");
      ++calls;
    };
    {
      // One untimed step, counted on the direct convolutions: the counter observes
      // aten::convolution, which the Winograd path does not call. The figure is the network's
      // arithmetic; Winograd does fewer multiplications for it, so peak_fraction is the effective
      // fraction (it can exceed what the direct algorithm could reach).
      cyclevo::SetWinogradConvolutions(false);
      FlopCounter counter;
      train_step();
      flops = static_cast<double>(counter.total());
      cyclevo::SetWinogradConvolutions(o.conv3x3 == cyclevo::Conv3x3Kernel::kWinograd);
    }
    const PeakRssScope rss;
    const auto seconds = TimeCalls(std::max(0, o.warmup - 1), o.repeats, 1, train_step);
    our_step_s = Summarize(seconds).median;
    ours["step_s"] = StatsJson(seconds);
    ours["pairs_per_s"] = step.batch_size / our_step_s;
    ours["flops_per_step"] = flops;
    ours["gflops"] = flops / our_step_s / kGiga;
    ours["peak_fraction"] = PeakFraction(flops, our_step_s, context.peak_gflops);
    ours["peak_rss_mb"] = rss.PeakMb();
    ours["peak_rss_method"] = rss.method();
    ours["fast_layers"] = cyclevo::FastLayersEnabled();
    ours["conv3x3"] = cyclevo::WinogradConvolutionsEnabled() && cyclevo::WinogradAvailable()
                          ? "winograd"
                          : "direct";
    ours["params"] = {{"generator", CountParameters(*models.g_ab)},
                      {"discriminator", CountParameters(*models.d_a)},
                      {"pose_network", CountParameters(*models.g_ab->encoder) +
                                           CountParameters(*models.g_ab->pose_tail)}};
  }

  std::vector<std::string> args = {"train",
                                   "--batch",
                                   std::to_string(step.batch_size),
                                   "--pool",
                                   std::to_string(o.pool_size),
                                   "--warmup",
                                   std::to_string(o.warmup),
                                   "--repeats",
                                   std::to_string(o.repeats),
                                   "--threads",
                                   std::to_string(context.threads)};
  for (const auto& a : ArchitectureArgs(net)) args.push_back(a);
  for (const auto& a : ObjectiveArgs(step)) args.push_back(a);
  const PeerRun peer = RunPeer(context, "cyclevo_peer.py", args, "train_peer.json");

  Json out;
  out["what"] =
      Str("one CycleVO training step (", step.name, ": translate ",
          NameOf(net.translate, cyclevo::kTranslateNames), ", lambda1 ", step.loss.lambda1,
          ", lambda2 ", step.loss.lambda2, ", adversarial ", step.loss.adversarial_weight,
          ", photometric ", step.loss.photometric_weight, "; Adam updates) at crop ", net.crop,
          ", batch ", step.batch_size, "; random frames", net.HasDecoder() ? "" : " and depth");
  out["objective"] = step.name;
  out["crop"] = net.crop;
  out["batch_size"] = step.batch_size;
  out["threads"] = context.threads;
  out["ours"] = ours;
  Json peer_figures;
  if (peer.ran) {
    const std::vector<double> samples = peer.result.at("step_s_samples").get<std::vector<double>>();
    const double peer_step_s = Summarize(samples).median;
    peer_figures["step_s"] = StatsJson(samples);
    peer_figures["pairs_per_s"] = step.batch_size / peer_step_s;
    peer_figures["gflops"] = flops / peer_step_s / kGiga;
    peer_figures["peak_fraction"] = PeakFraction(flops, peer_step_s, context.peak_gflops);
    peer_figures["peak_rss_mb"] = peer.result.value("peak_rss_mb", 0.0);
    peer_figures["peak_rss_method"] = peer.result.value("peak_rss_method", "");
    peer_figures["process_max_rss_mb"] = peer.max_rss_mb;
    peer_figures["params"] = peer.result.at("params");
    out["params_equal"] = peer.result.at("params") == ours["params"];
    if (const auto s = Speedup(peer_step_s, our_step_s)) out["speedup"] = *s;
  }
  out["peer"] = PeerJson(peer, peer_figures);
  out["peak_fraction"] = ours["peak_fraction"];
  return out;
}

// ---------------------------------------------------------------------------------------------

Json RunPoseStage(StageContext& context) {
  const PoseBenchOptions& o = context.options.pose;
  fs::path file = o.checkpoint;
  cyclevo::NetworkOptions net;
  if (file.empty()) {
    net = context.options.model;
    net.crop = o.crop;
    file = context.work_dir / "pose_random.pt";
    WriteRandomPoseFile(net, file);
  } else {
    net = ReadPoseFileNetwork(file);
  }
  RequirePeerMirrors(net);
  models::PoseEstimator estimator = models::PoseEstimator::Load(file, Device::kCpu);
  const int crop = estimator.input().crop;
  int64_t params = 0;
  {
    models::PoseNet module(net);
    params = CountParameters(*module);
  }
  log::Info("bench pose: ", file.string(), " (crop ", crop, ", ", params, " parameters), ",
            context.threads, " thread(s)");

  // FLOPs of one pair (batch 1), counted.
  std::mt19937 rng(0);
  auto random_crops = [&](int n) {
    std::vector<uint8_t> v(static_cast<size_t>(n) * crop * crop * 3);
    for (auto& x : v) x = static_cast<uint8_t>(rng() & 0xff);
    return v;
  };
  double flops_per_pair = 0;
  {
    // Counted on the modules' own forward: the timed inference path's prepacked convolutions
    // are not aten::convolution calls, which is what the counter observes. Same arithmetic.
    models::PoseInferenceOptions reference;
    reference.module_forward = true;
    models::PoseEstimator counted = models::PoseEstimator::Load(file, Device::kCpu, reference);
    const auto prev = random_crops(1), cur = random_crops(1);
    FlopCounter counter;
    counted.EstimateCropped(prev.data(), cur.data(), 1);
    flops_per_pair = static_cast<double>(counter.total());
  }

  const std::string batches_arg = JoinInts(o.batches);
  std::vector<std::string> args = {"pose",
                                   "--batches",
                                   batches_arg,
                                   "--iters",
                                   std::to_string(o.iters),
                                   "--warmup",
                                   std::to_string(o.warmup),
                                   "--repeats",
                                   std::to_string(o.repeats),
                                   "--threads",
                                   std::to_string(context.threads)};
  for (const auto& a : ArchitectureArgs(net)) args.push_back(a);

  Json results = Json::object();
  std::vector<Json> ours_by_batch;
  std::vector<double> our_ms;
  for (int batch : o.batches) {
    const auto prev = random_crops(batch), cur = random_crops(batch);
    const PeakRssScope rss;
    const auto seconds = TimeCalls(o.warmup, o.repeats, o.iters, [&] {
      estimator.EstimateCropped(prev.data(), cur.data(), batch);
    });
    std::vector<double> ms;
    for (double s : seconds) ms.push_back(1000.0 * s / batch);
    const double median_ms = Summarize(ms).median;
    Json ours;
    ours["ms_per_frame"] = StatsJson(ms);
    ours["frames_per_s"] = 1000.0 / median_ms;
    ours["gflops"] = flops_per_pair / (median_ms / 1000.0) / kGiga;
    ours["peak_fraction"] = PeakFraction(flops_per_pair, median_ms / 1000.0, context.peak_gflops);
    ours["peak_rss_mb"] = rss.PeakMb();
    ours["peak_rss_method"] = rss.method();
    ours_by_batch.push_back(ours);
    our_ms.push_back(median_ms);
  }
  const PeerRun peer = RunPeer(context, "cyclevo_peer.py", args, "pose_peer.json");
  for (size_t i = 0; i < o.batches.size(); ++i) {
    const std::string key = std::to_string(o.batches[i]);
    Json entry;
    entry["batch"] = o.batches[i];
    entry["ours"] = ours_by_batch[i];
    Json peer_figures;
    if (peer.ran) {
      const Json& p = peer.result.at("batches").at(key);
      const std::vector<double> ms = p.at("ms_per_frame_samples").get<std::vector<double>>();
      const double median_ms = Summarize(ms).median;
      peer_figures["ms_per_frame"] = StatsJson(ms);
      peer_figures["frames_per_s"] = 1000.0 / median_ms;
      peer_figures["gflops"] = flops_per_pair / (median_ms / 1000.0) / kGiga;
      peer_figures["peak_fraction"] =
          PeakFraction(flops_per_pair, median_ms / 1000.0, context.peak_gflops);
      peer_figures["peak_rss_mb"] = p.value("peak_rss_mb", 0.0);
      peer_figures["peak_rss_method"] = p.value("peak_rss_method", "");
      if (const auto s = Speedup(median_ms, our_ms[i])) entry["speedup"] = *s;
    }
    entry["peer"] = PeerJson(peer, peer_figures);
    entry["peak_fraction"] = ours_by_batch[i]["peak_fraction"];
    results["batch_" + key] = entry;
  }

  Json out;
  out["what"] = "pose inference (encoder + pose tail) from uint8 crops to SO(3)-projected poses";
  out["network"] = file.string();
  out["random_weights"] = o.checkpoint.empty();
  out["path"] = estimator.path();  // which inference path PoseEstimator chose (the timed one)
  out["crop"] = crop;
  out["threads"] = context.threads;
  out["flops_per_pair"] = flops_per_pair;
  out["params"] = {{"ours", params}};
  if (peer.ran) {
    out["params"]["peer"] = peer.result.at("params").at("pose_network");
    out["params_equal"] = peer.result.at("params").at("pose_network").get<int64_t>() == params;
    out["peer_process_max_rss_mb"] = peer.max_rss_mb;
  }
  for (auto& [key, value] : results.items()) out[key] = value;
  return out;
}

}  // namespace bodyslam::bench

namespace bodyslam::bench {
void ApplyBenchRuntime(const RuntimeOptions& runtime) { models::ApplyTorchRuntime(runtime); }
}  // namespace bodyslam::bench
