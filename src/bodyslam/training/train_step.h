// One CycleVO training step (docs/architecture.md "One CycleVO training step"): the code `bodyslam
// train` runs for every batch and `bodyslam bench train` times, so the benchmark measures the
// trainer.
//
//   CycleVoModels models(config.model, config.train);     // networks, optimisers, image pools
//   TrainStep step(models, config.loss);
//   StepOutcome out = step.Run(f1, f2, pool_seed);  // gradients, then the three Adam updates
//
// Order (CycleGAN / dcgan.cpp): the generators' losses with the discriminators frozen, their
// backward; then both discriminators on the real frames and on the detached generated frames
// (through the image pools), their backward; then opt_g, opt_d_a, opt_d_b step. A step whose
// loss or gradients are not all finite is skipped: no optimiser steps and all gradients cleared.
// A data-parallel trainer calls ComputeGradients, averages the gradients over its ranks, then
// Apply() or Discard() as the ranks agree.
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "bodyslam/models/cyclevo/losses.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/options.h"
#include "bodyslam/training/image_pool.h"
#include "bodyslam/training/train_options.h"

namespace bodyslam::training {

struct StepOutcome {
  // False when a loss or a gradient was NaN/inf (the discriminator part is not run when the
  // generator part already was not finite).
  bool finite = false;
  cyclevo::GeneratorLosses generator;
  torch::Tensor loss_d_a, loss_d_b;  // undefined when the discriminator part did not run
};

// True when every element of every defined gradient of `params` is finite.
bool AllGradientsFinite(const std::vector<torch::Tensor>& params);

// opt.step() of torch::optim::Adam (no weight decay, no amsgrad), in one fused pass per parameter
// over the optimiser's own state (so its checkpoints are unchanged); the same update to float
// rounding. Falls back to opt.step() for anything else or when cyclevo::FastLayersEnabled() is off.
void AdamStep(torch::optim::Adam& opt);

// The four CycleVO networks, their three Adam optimisers (one for both generators, one per
// discriminator; train.lr, train.beta1/2) and the discriminators' two image pools
// (train.pool_size): what a TrainStep updates and a training checkpoint holds. The trainer,
// `bench train` and the tests build them here. The networks draw their initial weights from
// torch's RNG, in the order G_AB, G_BA, D_A, D_B.
struct CycleVoModels {
  CycleVoModels(const cyclevo::NetworkOptions& network, const TrainOptions& train,
                const torch::Device& device = torch::kCPU);

  cyclevo::Generator g_ab{nullptr}, g_ba{nullptr};
  cyclevo::Discriminator d_a{nullptr}, d_b{nullptr};
  std::unique_ptr<torch::optim::Adam> opt_g, opt_d_a, opt_d_b;
  ImagePool pool_a, pool_b;

  // The networks' buffers (running statistics), and their parameters and buffers.
  std::vector<torch::Tensor> Buffers() const;
  std::vector<torch::Tensor> Tensors() const;
};

class TrainStep {
 public:
  // Holds references: `models` and `loss` must outlive the TrainStep.
  TrainStep(CycleVoModels& models, const cyclevo::LossOptions& loss);

  // The gradients of both updates for one batch (f1 previous, f2 current frames, [B, 3, H, W] in
  // [-1, 1]); the generated frames pass the pools with seeds `pool_seed` (D_B's) and
  // `pool_seed ^ 1` (D_A's). Does not step the optimisers.
  // With `geometry` (model.translate: depth) the frames are warped with the data's depth. With
  // loss.adversarial_weight 0 the discriminators take no part: no loss, no gradient, no update.
  StepOutcome ComputeGradients(const torch::Tensor& f1, const torch::Tensor& f2, uint64_t pool_seed,
                               const cyclevo::ViewGeometry& geometry = {});
  // The three Adam updates from the current gradients.
  void Apply();
  // Clears every gradient (a skipped step).
  void Discard();
  // ComputeGradients, then Apply() when finite, Discard() otherwise.
  StepOutcome Run(const torch::Tensor& f1, const torch::Tensor& f2, uint64_t pool_seed,
                  const cyclevo::ViewGeometry& geometry = {});

  // Sets the learning rate of all three optimisers.
  void SetLearningRate(double lr);

  const std::vector<torch::Tensor>& generator_parameters() const { return g_params_; }
  const std::vector<torch::Tensor>& discriminator_parameters() const { return d_params_; }
  // The defined gradients of the generators, then of the discriminators.
  std::vector<torch::Tensor> DefinedGradients() const;

 private:
  cyclevo::Generator& g_ab_;
  cyclevo::Generator& g_ba_;
  cyclevo::Discriminator& d_a_;
  cyclevo::Discriminator& d_b_;
  torch::optim::Adam& opt_g_;
  torch::optim::Adam& opt_d_a_;
  torch::optim::Adam& opt_d_b_;
  ImagePool& pool_a_;
  ImagePool& pool_b_;
  const cyclevo::LossOptions& loss_;
  std::vector<torch::Tensor> g_params_, d_params_;
};

}  // namespace bodyslam::training
