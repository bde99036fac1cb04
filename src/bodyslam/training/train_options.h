// The configuration of `bodyslam train` (configs/cyclevo.yaml): sections data, model, loss,
// train and runtime. Torch-free.
#pragma once

#include <cstdint>
#include <string>

#include "bodyslam/core/options.h"
#include "bodyslam/core/runtime_options.h"
#include "bodyslam/models/cyclevo/options.h"
#include "bodyslam/training/data_options.h"

namespace bodyslam::training {

enum class CollectiveBackend { kGloo, kNccl };
inline constexpr EnumName<CollectiveBackend> kCollectiveBackendNames[] = {
    {"gloo", CollectiveBackend::kGloo}, {"nccl", CollectiveBackend::kNccl}};

// The criterion of best.pt.
enum class BestMetric { kAte, kRte, kRre, kLoss };
inline constexpr EnumName<BestMetric> kBestMetricNames[] = {{"ate", BestMetric::kAte},
                                                            {"rte", BestMetric::kRte},
                                                            {"rre", BestMetric::kRre},
                                                            {"loss", BestMetric::kLoss}};

// Data-parallel training (`bodyslam train --distributed`, see training/distributed.h). Only read
// when the run is distributed.
struct DistributedOptions {
  // Collective backend: gloo (CPU tensors). nccl needs a CUDA build of LibTorch with NCCL; this
  // build has none, so choosing it is a ConfigError when a distributed run starts.
  CollectiveBackend backend = CollectiveBackend::kGloo;
  // Seconds the rendezvous or one collective may wait for the other ranks before every rank stops
  // with an error (a dead peer is noticed at once; a hung one after this). Must exceed the longest
  // pause rank 0 takes alone (validation on data.val, writing a checkpoint).
  double timeout_s = 1800;
  // Gradients are all-reduced in flattened buckets of at most this many MiB.
  int bucket_mb = 25;

  void Visit(OptionVisitor& v) {
    v.Enum("backend", backend, kCollectiveBackendNames, "Collective backend (gloo on CPU).");
    v.Field("timeout_s", timeout_s, "Seconds a collective waits for the other ranks.");
    v.Field("bucket_mb", bucket_mb, "Gradient all-reduce bucket size in MiB.");
  }
  void Check() const {
    CHECK_OPTION_GT(timeout_s, 0);
    CHECK_OPTION_GE(bucket_mb, 1);
  }
};

struct TrainOptions {
  // Pairs per optimisation step (per rank when distributed). The paper trains at 4.
  int batch_size = 4;
  // Optimisation steps in total (a resumed run continues up to this number).
  int64_t steps = 100000;
  // Seeds weight initialisation, pair order, augmentation and the image pools.
  int64_t seed = 0;
  // Adam for both generators (one optimiser) and for each discriminator (CycleGAN's settings).
  double lr = 2e-4;
  double beta1 = 0.5;
  double beta2 = 0.999;
  // Linear learning-rate decay to 0 from this step to `steps` (-1 = constant, CycleGAN's
  // "linear" policy with n_epochs_decay expressed in steps).
  int64_t decay_start = -1;
  // Image pool of generated frames the discriminators see (CycleGAN: 50; 0 = off).
  int pool_size = 50;
  // metrics.csv gets a row every N steps (1 = every step).
  int log_every = 1;
  // samples/step_NNNNNNN.png (real / generated / recovered frames) every N steps (0 = never).
  int sample_every = 500;
  // checkpoints/step_NNNNNNN.pt and checkpoints/last.pt every N steps; always at the end.
  int checkpoint_every = 1000;
  // Periodic checkpoints kept (older ones are removed; 0 = keep all).
  int keep_checkpoints = 5;
  // Validation on data.val every N steps (0 = only at the end).
  int val_every = 1000;
  // Criterion for best.pt: validation `ate`, `rte` or `rre` (lower is better), or training
  // `loss` (the mean generator loss since the previous validation) when there is no data.val.
  BestMetric best_metric = BestMetric::kAte;
  // Steps in a row with a non-finite loss or gradient (skipped, logged) before the run stops.
  int max_nonfinite_steps = 20;
  // 3x3 stride-1 convolutions (residual blocks, decoder upsampling; ~94 % of a generator's
  // multiply-adds) on the CPU: `winograd` (oneDNN's Winograd F(4x4, 3x3), about 2.6-3x faster per
  // layer; rounds differently from direct by ~1e-6 relative) or `direct` (LibTorch's own, as
  // PyTorch). Other layers, CUDA and CPUs without AVX-512 always run direct.
  cyclevo::Conv3x3Kernel conv3x3 = cyclevo::Conv3x3Kernel::kWinograd;
  // The CPU fast paths of models/cyclevo/fast_layers.h and the fused Adam step (the same function
  // to float rounding); false = LibTorch's layers and torch::optim::Adam::step, for measuring them.
  bool fast_layers = true;
  // Data-parallel settings (used by `train --distributed` only).
  DistributedOptions distributed;

  void Visit(OptionVisitor& v) {
    v.Field("batch_size", batch_size, "Pairs per optimisation step (per rank).");
    v.Field("steps", steps, "Total optimisation steps.");
    v.Field("seed", seed, "Seed of initialisation, pair order, augmentation and pools.");
    v.Field("lr", lr, "Adam learning rate (generators and discriminators).");
    v.Field("beta1", beta1, "Adam beta1.");
    v.Field("beta2", beta2, "Adam beta2.");
    v.Field("decay_start", decay_start, "Linear LR decay to 0 from this step (-1 = constant).");
    v.Field("pool_size", pool_size, "Image pool size for the discriminators (0 = off).");
    v.Field("log_every", log_every, "metrics.csv row every N steps.");
    v.Field("sample_every", sample_every, "Sample grid PNG every N steps (0 = never).");
    v.Field("checkpoint_every", checkpoint_every, "Checkpoint every N steps.");
    v.Field("keep_checkpoints", keep_checkpoints, "Periodic checkpoints kept (0 = all).");
    v.Field("val_every", val_every, "Validate every N steps (0 = at the end only).");
    v.Enum("best_metric", best_metric, kBestMetricNames,
           "Criterion for best.pt (lower is better).");
    v.Field("max_nonfinite_steps", max_nonfinite_steps,
            "Non-finite steps in a row (skipped) before stopping.");
    v.Enum("conv3x3", conv3x3, cyclevo::kConv3x3KernelNames,
           "3x3 stride-1 convolutions on the CPU: winograd (oneDNN Winograd F(4x4,3x3), faster) "
           "or direct (LibTorch's, as PyTorch).");
    v.Field("fast_layers", fast_layers,
            "CPU fast paths (fused instance norm + activation, reflection padding, Adam step); "
            "false = LibTorch's layers, to measure them.");
    v.Section("distributed", distributed, "Data-parallel training (train --distributed).");
  }
  void Check() const {
    CHECK_OPTION_GE(batch_size, 1);
    CHECK_OPTION_GE(steps, 1);
    CHECK_OPTION_GT(lr, 0);
    CheckOption(beta1 >= 0 && beta1 < 1, "beta1", "must be in [0, 1)");
    CheckOption(beta2 >= 0 && beta2 < 1, "beta2", "must be in [0, 1)");
    CheckOption(decay_start == -1 || (decay_start >= 0 && decay_start < steps), "decay_start",
                "must be -1 or in [0, steps)");
    CHECK_OPTION_GE(pool_size, 0);
    CHECK_OPTION_GE(log_every, 1);
    CHECK_OPTION_GE(sample_every, 0);
    CHECK_OPTION_GE(checkpoint_every, 1);
    CHECK_OPTION_GE(keep_checkpoints, 0);
    CHECK_OPTION_GE(val_every, 0);
    CHECK_OPTION_GE(max_nonfinite_steps, 1);
    CheckSection("distributed", distributed);
  }
};

struct CycleVoTrainConfig {
  DataOptions data;
  cyclevo::NetworkOptions model;
  cyclevo::LossOptions loss;
  TrainOptions train;
  RuntimeOptions runtime;

  void Visit(OptionVisitor& v) {
    v.Section("data", data, "Training and validation data.");
    v.Section("model", model, "CycleVO network architecture (paper defaults).");
    v.Section("loss", loss, "Loss weights and variants (paper eq. 1-4 by default).");
    v.Section("train", train, "Optimisation, logging, checkpoints and validation.");
    v.Section("runtime", runtime, "Threads, device and logging.");
  }
  void Check() const;
};

}  // namespace bodyslam::training
