#include "bodyslam/training/train_step.h"

#include <torch/torch.h>

#include <limits>

#include "bodyslam/models/cyclevo/fast_layers.h"
#include "support/test_support.h"

namespace bodyslam::training {
namespace {

struct FastLayersScope {
  explicit FastLayersScope(bool enabled) : before(cyclevo::FastLayersEnabled()) {
    cyclevo::SetFastLayers(enabled);
  }
  ~FastLayersScope() { cyclevo::SetFastLayers(before); }
  bool before;
};

double MaxRelDiff(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-30)).item<double>();
}

TEST(AdamStep, EqualsTorchAdamAndKeepsItsState) {
  // Three steps of the fused update and of torch::optim::Adam::step from equal parameters and
  // gradients: equal parameters and moments to float rounding, the same state entries.
  torch::manual_seed(7);
  const std::vector<torch::Tensor> init = {torch::randn({5, 3}), torch::randn({37})};
  const std::vector<std::vector<torch::Tensor>> grads = {
      {torch::randn({5, 3}), torch::randn({37})},
      {torch::randn({5, 3}) * 10, torch::randn({37}) * 1e-3},
      {torch::randn({5, 3}), torch::randn({37})}};
  std::vector<std::vector<torch::Tensor>> params(2);
  std::vector<std::unique_ptr<torch::optim::Adam>> opts;
  for (int k = 0; k < 2; ++k) {
    for (const auto& t : init) params[k].push_back(t.clone().requires_grad_(true));
    opts.push_back(std::make_unique<torch::optim::Adam>(
        params[k], torch::optim::AdamOptions(2e-2).betas({0.5, 0.999})));
  }
  FastLayersScope fast(true);
  for (const auto& step_grads : grads) {
    for (int k = 0; k < 2; ++k)
      for (size_t i = 0; i < init.size(); ++i) params[k][i].mutable_grad() = step_grads[i].clone();
    opts[0]->step();
    AdamStep(*opts[1]);
  }
  for (size_t i = 0; i < init.size(); ++i) {
    EXPECT_GT((params[1][i] - init[i]).abs().max().item<double>(), 1e-3);  // it moved
    EXPECT_LT(MaxRelDiff(params[1][i], params[0][i]), 1e-6) << i;
  }
  ASSERT_EQ(opts[0]->state().size(), opts[1]->state().size());
  for (size_t i = 0; i < init.size(); ++i) {
    const auto key = [&](int k) {
      return c10::guts::to_string(params[k][i].unsafeGetTensorImpl());
    };
    const auto& a = static_cast<torch::optim::AdamParamState&>(*opts[0]->state().at(key(0)));
    const auto& b = static_cast<torch::optim::AdamParamState&>(*opts[1]->state().at(key(1)));
    EXPECT_EQ(a.step(), b.step());
    EXPECT_LT(MaxRelDiff(b.exp_avg(), a.exp_avg()), 1e-6);
    EXPECT_LT(MaxRelDiff(b.exp_avg_sq(), a.exp_avg_sq()), 1e-6);
  }
}

TEST(AllGradientsFinite, SeesInfAndNaNAnywhere) {
  FastLayersScope fast(true);
  torch::Tensor p = torch::zeros({200000}, torch::requires_grad());
  p.mutable_grad() = torch::randn({200000});
  EXPECT_TRUE(AllGradientsFinite({p}));
  p.mutable_grad()[123457] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(AllGradientsFinite({p}));
  p.mutable_grad()[123457] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(AllGradientsFinite({p}));
}

TEST(TrainStep, FastPathsGiveTheSameStepsAsLibTorchLayers) {
  // Three full training steps of tiny networks, once with LibTorch's layers and optimiser step and
  // once with the fast paths: the same losses to float rounding (those of steps 2 and 3 follow the
  // updated parameters). Parameters are not compared one by one: the biases of convolutions that
  // an instance norm follows have a zero gradient up to rounding noise, which Adam scales to
  // +-lr steps that change no output.
  cyclevo::NetworkOptions net;
  net.crop = 32;
  net.encoder_widths = {8, 16, 32};
  net.residual_blocks = 1;
  net.pose_conv_width = 16;
  net.pose_hidden = 8;
  net.discriminator.base_width = 8;
  net.discriminator.n_layers = 2;
  const cyclevo::LossOptions loss;
  torch::manual_seed(8);
  const torch::Tensor f1 = torch::rand({2, 3, 32, 32}) * 2 - 1;
  const torch::Tensor f2 = (f1.roll(2, 3) + 0.05 * torch::randn({2, 3, 32, 32})).clamp(-1, 1);
  std::vector<std::vector<double>> losses(2);
  for (const bool enabled : {false, true}) {
    FastLayersScope fast(enabled);
    torch::manual_seed(9);
    TrainOptions train;  // Adam 2e-4 (0.5, 0.999)
    train.pool_size = 4;
    CycleVoModels models(net, train);
    TrainStep step(models, loss);
    for (uint64_t k = 0; k < 3; ++k) {
      const StepOutcome out = step.Run(f1, f2, k);
      ASSERT_TRUE(out.finite);
      losses[enabled].push_back(out.generator.total.item<double>());
      losses[enabled].push_back(out.loss_d_a.item<double>() + out.loss_d_b.item<double>());
    }
  }
  ASSERT_EQ(losses[0].size(), losses[1].size());
  for (size_t i = 0; i < losses[0].size(); ++i)
    EXPECT_NEAR(losses[1][i], losses[0][i], 1e-4 * std::abs(losses[0][i])) << i;
}

}  // namespace
}  // namespace bodyslam::training
