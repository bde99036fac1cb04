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
  CollectiveBackend backend = CollectiveBackend::kGloo;
  double timeout_s = 1800;
  int bucket_mb = 25;

  void Visit(OptionVisitor& v) {
    v.Enum("backend", backend, kCollectiveBackendNames,
           "Collective backend (gloo on CPU tensors).\n"
           "nccl needs a CUDA build of LibTorch with NCCL; this build has none, so choosing it is\n"
           "a ConfigError when a distributed run starts.");
    v.Field(
        "timeout_s", timeout_s,
        "Seconds a collective (or the rendezvous) waits for the other ranks.\n"
        "Then every rank stops with an error: a dead peer is noticed at once, a hung one after\n"
        "this. Must exceed the longest pause rank 0 takes alone (validation on data.val,\n"
        "writing a checkpoint).");
    v.Field("bucket_mb", bucket_mb,
            "Gradient all-reduce bucket size in MiB (flattened buckets of at most this).");
  }
  void Check() const {
    CHECK_OPTION_GT(timeout_s, 0);
    CHECK_OPTION_GE(bucket_mb, 1);
  }
};

struct TrainOptions {
  int batch_size = 4;
  int64_t steps = 100000;
  int64_t seed = 0;
  double lr = 2e-4;
  double beta1 = 0.5;
  double beta2 = 0.999;
  int64_t decay_start = -1;
  int pool_size = 50;
  int log_every = 1;
  int sample_every = 500;
  int checkpoint_every = 1000;
  int keep_checkpoints = 5;
  int val_every = 1000;
  BestMetric best_metric = BestMetric::kAte;
  int max_nonfinite_steps = 20;
  cyclevo::Conv3x3Kernel conv3x3 = cyclevo::Conv3x3Kernel::kWinograd;
  bool fast_layers = true;
  DistributedOptions distributed;

  void Visit(OptionVisitor& v) {
    v.Field("batch_size", batch_size,
            "Pairs per optimisation step (per rank); the paper trains at 4.");
    v.Field("steps", steps,
            "Total optimisation steps (a resumed run continues up to this number).");
    v.Field("seed", seed, "Seed of initialisation, pair order, augmentation and pools.");
    v.Field("lr", lr,
            "Adam learning rate (generators and discriminators).\n"
            "One Adam for both generators and one for each discriminator (CycleGAN's settings).");
    v.Field("beta1", beta1, "Adam beta1.");
    v.Field("beta2", beta2, "Adam beta2.");
    v.Field("decay_start", decay_start,
            "Linear LR decay to 0 from this step to `steps` (-1 = constant).\n"
            "CycleGAN's \"linear\" policy with n_epochs_decay expressed in steps.");
    v.Field("pool_size", pool_size,
            "Image pool of generated frames for the discriminators (CycleGAN: 50; 0 = off).");
    v.Field("log_every", log_every, "metrics.csv row every N steps (1 = every step).");
    v.Field("sample_every", sample_every,
            "Sample grid PNG every N steps (0 = never).\n"
            "samples/step_NNNNNNN.png: real, generated and recovered frames.");
    v.Field("checkpoint_every", checkpoint_every,
            "Checkpoint every N steps (checkpoints/step_NNNNNNN.pt and checkpoints/last.pt);\n"
            "always at the end.");
    v.Field("keep_checkpoints", keep_checkpoints,
            "Periodic checkpoints kept (older ones are removed; 0 = all).");
    v.Field("val_every", val_every, "Validate on data.val every N steps (0 = at the end only).");
    v.Enum("best_metric", best_metric, kBestMetricNames,
           "Criterion for best.pt (lower is better).\n"
           "Validation ate, rte or rre, or training loss (the mean generator loss since the\n"
           "previous validation) when there is no data.val.");
    v.Field("max_nonfinite_steps", max_nonfinite_steps,
            "Non-finite steps in a row (skipped) before stopping.\n"
            "A step is non-finite when its loss or gradient is; it is skipped and logged.");
    v.Enum("conv3x3", conv3x3, cyclevo::kConv3x3KernelNames,
           "3x3 stride-1 convolutions on the CPU (residual blocks, decoder upsampling).\n"
           "winograd: oneDNN's Winograd F(4x4, 3x3), faster; rounds differently from direct by\n"
           "~1e-6 relative. direct: LibTorch's own, as PyTorch. Other layers, CUDA and CPUs\n"
           "without AVX-512 always run direct.");
    v.Field("fast_layers", fast_layers,
            "CPU fast paths (fused instance norm + activation, reflection padding, Adam step).\n"
            "Those of models/cyclevo/fast_layers.h and the fused Adam step, the same function to\n"
            "float rounding; false = LibTorch's layers and torch::optim::Adam::step, to measure\n"
            "them.");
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
