#include "bodyslam/training/train_step.h"

#include <ATen/Parallel.h>

#include <atomic>
#include <cmath>

#include "bodyslam/models/cyclevo/fast_layers.h"

// Compiled with -fopenmp (training/CMakeLists.txt): at::parallel_for runs on LibTorch's OpenMP
// threads and the `omp simd` loops vectorise.

namespace bodyslam::training {

namespace {

double Value(const torch::Tensor& t) { return t.defined() ? t.item<double>() : 0.0; }

bool FastFloat(const torch::Tensor& t) {
  return t.device().is_cpu() && t.scalar_type() == torch::kFloat && t.layout() == torch::kStrided &&
         t.is_contiguous();
}

// Clears the gradients. Fast paths: drops them (set to none, as PyTorch's zero_grad(set_to_none)),
// so the next backward writes fresh gradients instead of adding into zero-filled ones: the same
// values, one pass less. Every parameter of the four networks receives a gradient in every
// step, so the optimisers see the same parameters either way.
void ZeroGrad(torch::optim::Adam& opt) {
  if (!cyclevo::FastLayersEnabled()) {
    opt.zero_grad();
    return;
  }
  for (auto& group : opt.param_groups())
    for (auto& p : group.params())
      if (p.grad().defined()) p.mutable_grad() = torch::Tensor();
}

bool Finite(const torch::Tensor& t) {
  if (!cyclevo::FastLayersEnabled() || !FastFloat(t)) return torch::isfinite(t).all().item<bool>();
  const float* data = t.data_ptr<float>();
  std::atomic<bool> finite{true};
  at::parallel_for(0, t.numel(), 1 << 16, [&](int64_t begin, int64_t end) {
    // x * 0 is 0 for finite x and NaN for inf / NaN: the sum is finite iff every x is.
    float sum = 0;
#pragma omp simd reduction(+ : sum)
    for (int64_t i = begin; i < end; ++i) sum += data[i] * 0.0f;
    if (!std::isfinite(sum)) finite.store(false, std::memory_order_relaxed);
  });
  return finite.load();
}

void SetLr(torch::optim::Adam& opt, double lr) {
  for (auto& group : opt.param_groups())
    static_cast<torch::optim::AdamOptions&>(group.options()).lr(lr);
}

}  // namespace

bool AllGradientsFinite(const std::vector<torch::Tensor>& params) {
  for (const auto& p : params)
    if (p.grad().defined() && !Finite(p.grad())) return false;
  return true;
}

void AdamStep(torch::optim::Adam& opt) {
  bool fused = cyclevo::FastLayersEnabled();
  for (const auto& group : opt.param_groups()) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
    if (o.weight_decay() != 0 || o.amsgrad()) fused = false;
    for (const auto& p : group.params())
      if (p.grad().defined() && (!FastFloat(p) || !FastFloat(p.grad()) ||
                                 p.grad().sizes() != p.sizes() || p.grad().is_sparse()))
        fused = false;
  }
  if (!fused) {
    opt.step();
    return;
  }
  torch::NoGradGuard no_grad;
  auto& states = opt.state();
  for (auto& group : opt.param_groups()) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
    for (auto& p : group.params()) {
      if (!p.grad().defined()) continue;
      // The state torch::optim::Adam::step creates and keeps (so checkpoints are unchanged).
      const std::string key = c10::guts::to_string(p.unsafeGetTensorImpl());
      auto found = states.find(key);
      if (found == states.end()) {
        auto fresh = std::make_unique<torch::optim::AdamParamState>();
        fresh->step(0);
        fresh->exp_avg(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        fresh->exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        found = states.emplace(key, std::move(fresh)).first;
      }
      auto& state = static_cast<torch::optim::AdamParamState&>(*found->second);
      TORCH_CHECK(FastFloat(state.exp_avg()) && FastFloat(state.exp_avg_sq()),
                  "AdamStep: optimiser state of an unexpected layout");
      state.step(state.step() + 1);
      const double beta1 = std::get<0>(o.betas()), beta2 = std::get<1>(o.betas());
      const double bias_correction1 = 1 - std::pow(beta1, state.step());
      const double bias_correction2 = 1 - std::pow(beta2, state.step());
      // torch::optim::Adam's arithmetic, element by element, in one pass:
      //   m = m * b1 + (1 - b1) g;  v = v * b2 + (1 - b2) g^2;
      //   p += -lr / bc1 * m / (sqrt(v) / sqrt(bc2) + eps).
      const float b1 = static_cast<float>(beta1), one_minus_b1 = static_cast<float>(1 - beta1);
      const float b2 = static_cast<float>(beta2), one_minus_b2 = static_cast<float>(1 - beta2);
      const float sqrt_bc2 = static_cast<float>(std::sqrt(bias_correction2));
      const float eps = static_cast<float>(o.eps());
      const float step_size = static_cast<float>(-(o.lr() / bias_correction1));
      float* param = p.data_ptr<float>();
      const float* grad = p.grad().data_ptr<float>();
      float* m = state.exp_avg().data_ptr<float>();
      float* v = state.exp_avg_sq().data_ptr<float>();
      at::parallel_for(0, p.numel(), 1 << 15, [&](int64_t begin, int64_t end) {
#pragma omp simd
        for (int64_t i = begin; i < end; ++i) {
          const float g = grad[i];
          const float mi = m[i] * b1 + one_minus_b1 * g;
          const float vi = v[i] * b2 + one_minus_b2 * g * g;
          m[i] = mi;
          v[i] = vi;
          param[i] = param[i] + step_size * (mi / (std::sqrt(vi) / sqrt_bc2 + eps));
        }
      });
    }
  }
}

CycleVoModels::CycleVoModels(const cyclevo::NetworkOptions& network, const TrainOptions& train,
                             const torch::Device& device)
    : pool_a(train.pool_size), pool_b(train.pool_size) {
  g_ab = cyclevo::Generator(network);
  g_ba = cyclevo::Generator(network);
  d_a = cyclevo::Discriminator(network);
  d_b = cyclevo::Discriminator(network);
  for (torch::nn::Module* m :
       std::vector<torch::nn::Module*>{g_ab.get(), g_ba.get(), d_a.get(), d_b.get()})
    m->to(device);
  const auto adam = torch::optim::AdamOptions(train.lr).betas({train.beta1, train.beta2});
  std::vector<torch::Tensor> g_params = g_ab->parameters();
  for (const auto& p : g_ba->parameters()) g_params.push_back(p);
  opt_g = std::make_unique<torch::optim::Adam>(g_params, adam);
  opt_d_a = std::make_unique<torch::optim::Adam>(d_a->parameters(), adam);
  opt_d_b = std::make_unique<torch::optim::Adam>(d_b->parameters(), adam);
}

std::vector<torch::Tensor> CycleVoModels::Buffers() const {
  std::vector<torch::Tensor> all;
  for (const torch::nn::Module* m :
       std::vector<const torch::nn::Module*>{g_ab.get(), g_ba.get(), d_a.get(), d_b.get()})
    for (const auto& b : m->buffers()) all.push_back(b);
  return all;
}

std::vector<torch::Tensor> CycleVoModels::Tensors() const {
  std::vector<torch::Tensor> all;
  for (const torch::nn::Module* m :
       std::vector<const torch::nn::Module*>{g_ab.get(), g_ba.get(), d_a.get(), d_b.get()}) {
    for (const auto& p : m->parameters()) all.push_back(p);
    for (const auto& b : m->buffers()) all.push_back(b);
  }
  return all;
}

TrainStep::TrainStep(CycleVoModels& models, const cyclevo::LossOptions& loss)
    : g_ab_(models.g_ab),
      g_ba_(models.g_ba),
      d_a_(models.d_a),
      d_b_(models.d_b),
      opt_g_(*models.opt_g),
      opt_d_a_(*models.opt_d_a),
      opt_d_b_(*models.opt_d_b),
      pool_a_(models.pool_a),
      pool_b_(models.pool_b),
      loss_(loss) {
  for (const auto& group : opt_g_.param_groups())
    for (const auto& p : group.params()) g_params_.push_back(p);
  for (auto* opt : {&opt_d_a_, &opt_d_b_})
    for (const auto& group : opt->param_groups())
      for (const auto& p : group.params()) d_params_.push_back(p);
}

StepOutcome TrainStep::ComputeGradients(const torch::Tensor& f1, const torch::Tensor& f2,
                                        uint64_t pool_seed, const cyclevo::ViewGeometry& geometry) {
  StepOutcome out;
  // Generators (discriminators frozen inside ComputeGeneratorLosses), then discriminators on
  // detached (pooled) fakes.
  ZeroGrad(opt_g_);
  out.generator =
      cyclevo::ComputeGeneratorLosses(g_ab_, g_ba_, d_a_, d_b_, f1, f2, loss_, geometry);
  out.finite = std::isfinite(Value(out.generator.total));
  if (out.finite) {
    out.generator.total.backward();
    out.finite = AllGradientsFinite(g_params_);
  }
  if (!out.finite || loss_.adversarial_weight == 0) return out;
  ZeroGrad(opt_d_a_);
  ZeroGrad(opt_d_b_);
  const torch::Tensor fake2 = pool_b_.Query(out.generator.fake2.detach(), pool_seed);
  const torch::Tensor fake1 = pool_a_.Query(out.generator.fake1.detach(), pool_seed ^ 1);
  out.loss_d_b = cyclevo::DiscriminatorLoss(d_b_->forward(f2), d_b_->forward(fake2));
  out.loss_d_a = cyclevo::DiscriminatorLoss(d_a_->forward(f1), d_a_->forward(fake1));
  const torch::Tensor loss_d = out.loss_d_a + out.loss_d_b;
  out.finite = std::isfinite(Value(loss_d));
  if (out.finite) {
    loss_d.backward();
    out.finite = AllGradientsFinite(d_params_);
  }
  return out;
}

void TrainStep::Apply() {
  AdamStep(opt_g_);
  AdamStep(opt_d_a_);
  AdamStep(opt_d_b_);
}

void TrainStep::Discard() {
  ZeroGrad(opt_g_);
  ZeroGrad(opt_d_a_);
  ZeroGrad(opt_d_b_);
}

StepOutcome TrainStep::Run(const torch::Tensor& f1, const torch::Tensor& f2, uint64_t pool_seed,
                           const cyclevo::ViewGeometry& geometry) {
  StepOutcome out = ComputeGradients(f1, f2, pool_seed, geometry);
  if (out.finite) {
    Apply();
  } else {
    Discard();
  }
  return out;
}

void TrainStep::SetLearningRate(double lr) {
  SetLr(opt_g_, lr);
  SetLr(opt_d_a_, lr);
  SetLr(opt_d_b_, lr);
}

std::vector<torch::Tensor> TrainStep::DefinedGradients() const {
  std::vector<torch::Tensor> grads;
  for (const auto* params : {&g_params_, &d_params_})
    for (const auto& p : *params)
      if (p.grad().defined()) grads.push_back(p.grad());
  return grads;
}

}  // namespace bodyslam::training
