// One CycleVO optimisation step and the training checkpoint (all networks, all optimisers, step,
// epoch, the torch RNG state and the resolved config), written atomically.
//
//   CycleVONetworks nets(network_options);
//   CycleVOOptimizers optim(nets, optimizer_options);
//   TrainStepResult r = TrainStep(nets, optim, f1, f2, loss_options);
//   SaveCheckpoint(out / "last.pt", nets, optim, {step, epoch, config_yaml, ""});
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "bodyslam/models/cyclevo/losses.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/options.h"

namespace bodyslam::cyclevo {

// The four networks of a run: G_AB (previous -> current), G_BA (current -> previous), D_A (judges
// previous frames), D_B (judges current frames).
struct CycleVONetworks {
  explicit CycleVONetworks(const NetworkOptions& options);

  NetworkOptions options;
  Generator g_ab, g_ba;
  Discriminator d_a, d_b;

  void To(const torch::Device& device);
  void Train(bool on = true);
  // Parameters of both generators, G_AB's first: what the generator optimiser trains.
  std::vector<torch::Tensor> GeneratorParameters() const;
};

// CycleGAN's history of generated images (Shrivastava et al. 2017): the discriminators see a mix
// of the newest fakes and older ones. Until `capacity` images are stored every image is stored
// and returned; then each image is, with probability 1/2, swapped for a random stored one (which
// is returned instead). Draws from torch's default CPU generator, whose state the checkpoint
// keeps, so a resumed run makes the same choices. capacity 0 passes the images through.
class ImagePool {
 public:
  explicit ImagePool(int capacity = 50);
  // images [B, C, H, W] (detached inside) -> [B, C, H, W] for the discriminator.
  torch::Tensor Query(const torch::Tensor& images);
  int capacity() const { return capacity_; }
  int size() const { return static_cast<int>(images_.size()); }

  void Save(torch::serialize::OutputArchive& archive) const;
  // Error (with `what` in the message) when the archive holds more images than capacity().
  void Load(torch::serialize::InputArchive& archive, const torch::Device& device,
            const std::string& what);

 private:
  int capacity_;
  std::vector<torch::Tensor> images_;  // each [C, H, W]
};

// The two pools of a run: fakes of domain A (previous frames, for D_A) and of domain B.
struct CycleVOImagePools {
  explicit CycleVOImagePools(int capacity = 50) : a(capacity), b(capacity) {}
  ImagePool a, b;
};

// One Adam for both generators, one per discriminator.
struct CycleVOOptimizers {
  CycleVOOptimizers(CycleVONetworks& networks, const OptimizerOptions& options);

  torch::optim::Adam generators;
  torch::optim::Adam d_a;
  torch::optim::Adam d_b;

  // Sets lr on every parameter group of the three (linear decay is the trainer's schedule).
  void SetLearningRate(double lr);
};

// Scalar values of one step's terms (taken before the optimiser steps) and its images.
struct TrainStepResult {
  double total = 0;  // generator objective, paper eq. 1 (+ identity when enabled)
  double adversarial_ab = 0, adversarial_ba = 0, image_cycle = 0;
  double pose_cycle = 0, pose_rotation = 0, pose_translation = 0, identity = 0;
  double discriminator_a = 0, discriminator_b = 0;
  torch::Tensor fake1, fake2, rec1, rec2;  // detached, for sample grids

  // (name, value) of every scalar in a fixed order, for metrics files and progress bars.
  std::vector<std::pair<std::string, double>> Named() const;
};

// CycleGAN's step order: the generators first (ComputeGeneratorLosses with D frozen, backward,
// Adam step), then D_A on (f1, fake1.detach()) and D_B on (f2, fake2.detach()), each with its
// own Adam step. The discriminators see the fakes made before the generators' update, passed
// through `pools` when given (D_A gets pools->a.Query(fake1), D_B pools->b.Query(fake2)).
TrainStepResult TrainStep(CycleVONetworks& networks, CycleVOOptimizers& optimizers,
                          const torch::Tensor& f1, const torch::Tensor& f2,
                          const LossOptions& options, CycleVOImagePools* pools = nullptr);

// What a checkpoint stores besides the weights and optimiser states.
struct CheckpointState {
  int64_t step = 0;           // optimisation steps done
  int64_t epoch = 0;          // epochs done
  std::string config_yaml;    // the run's resolved config (informational; not re-read on load)
  std::string trainer_state;  // opaque bytes of the trainer (data-loader RNG, image pools, ...)
};

// Writes networks, optimisers, `state`, the network options (YAML), the image pools when given
// and the default CPU generator's state to `path` atomically (temporary file + rename): an
// interrupted save leaves the previous checkpoint intact. Error naming the path on failure.
void SaveCheckpoint(const std::filesystem::path& path, const CycleVONetworks& networks,
                    const CycleVOOptimizers& optimizers, const CheckpointState& state,
                    const CycleVOImagePools* pools = nullptr);

// Reads a SaveCheckpoint file into `networks` (which must have the same architecture: build them
// from ReadCheckpointNetworkOptions) and, when not null, `optimizers` and `pools` (a checkpoint
// saved without pools leaves them empty); tensors go to `device`. With `restore_rng` the default
// CPU generator continues exactly where it was saved. Error naming the path for a missing,
// corrupt, foreign or mismatched file.
CheckpointState LoadCheckpoint(const std::filesystem::path& path, CycleVONetworks& networks,
                               CycleVOOptimizers* optimizers, const torch::Device& device,
                               bool restore_rng = true, CycleVOImagePools* pools = nullptr);

// The NetworkOptions a checkpoint was trained with (to build matching networks before loading).
NetworkOptions ReadCheckpointNetworkOptions(const std::filesystem::path& path);

}  // namespace bodyslam::cyclevo
