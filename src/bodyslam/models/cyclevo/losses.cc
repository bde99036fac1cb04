#include "bodyslam/models/cyclevo/losses.h"

namespace bodyslam::cyclevo {

namespace {

constexpr double kCosineEps = 1e-8;  // torch.nn.functional.cosine_similarity's default

void CheckSameShape(const torch::Tensor& a, const torch::Tensor& b, const char* what) {
  TORCH_CHECK(a.sizes() == b.sizes(), "cyclevo: ", what, " expects equal shapes, got ", a.sizes(),
              " and ", b.sizes());
}

}  // namespace

torch::Tensor LsganLoss(const torch::Tensor& prediction, bool target_real) {
  return (prediction - (target_real ? 1.0 : 0.0)).square().mean();
}

torch::Tensor DiscriminatorLoss(const torch::Tensor& prediction_real,
                                const torch::Tensor& prediction_fake) {
  return 0.5 * (LsganLoss(prediction_real, true) + LsganLoss(prediction_fake, false));
}

torch::Tensor ImageL1(const torch::Tensor& recovered, const torch::Tensor& real) {
  CheckSameShape(recovered, real, "ImageL1");
  return (recovered - real).abs().mean();
}

torch::Tensor ChordalLoss(const torch::Tensor& R, const torch::Tensor& R_hat, bool squared) {
  CheckSameShape(R, R_hat, "ChordalLoss");
  TORCH_CHECK(R.dim() == 3 && R.size(1) == 3 && R.size(2) == 3,
              "cyclevo: ChordalLoss expects [B, 3, 3], got ", R.sizes());
  const torch::Tensor sum = (R - R_hat).square().sum({1, 2});
  return (squared ? sum : (sum + kChordalEps).sqrt()).mean();
}

torch::Tensor TranslationL1(const torch::Tensor& t, const torch::Tensor& t_hat) {
  CheckSameShape(t, t_hat, "TranslationL1");
  TORCH_CHECK(t.dim() == 2 && t.size(1) == 3, "cyclevo: TranslationL1 expects [B, 3], got ",
              t.sizes());
  return (t - t_hat).abs().sum(1).mean();
}

torch::Tensor QuaternionDistance(const torch::Tensor& q, const torch::Tensor& q_hat) {
  CheckSameShape(q, q_hat, "QuaternionDistance");
  TORCH_CHECK(q.dim() == 2 && q.size(1) == 4, "cyclevo: QuaternionDistance expects [B, 4], got ",
              q.sizes());
  const torch::Tensor d = q / q.norm(2, 1, true) - q_hat / q_hat.norm(2, 1, true);
  return (d.square().sum(1) + kChordalEps).sqrt().mean();
}

torch::Tensor TranslationMseCosine(const torch::Tensor& t, const torch::Tensor& t_hat) {
  CheckSameShape(t, t_hat, "TranslationMseCosine");
  TORCH_CHECK(t.dim() == 2 && t.size(1) == 3, "cyclevo: TranslationMseCosine expects [B, 3], got ",
              t.sizes());
  const torch::Tensor mse = (t - t_hat).square().mean(1);
  const torch::Tensor cosine = torch::nn::functional::cosine_similarity(
      t, t_hat, torch::nn::functional::CosineSimilarityFuncOptions().dim(1).eps(kCosineEps));
  return (mse + (1.0 - cosine)).mean();
}

PoseCycleTerms PoseCycleLoss(const RelativePose& real, const RelativePose& recovered,
                             const LossOptions& options) {
  const RelativePose target = options.detach_targets ? real.Detached() : real;
  PoseCycleTerms terms;
  if (options.rotation_loss == "quaternion") {
    terms.rotation = QuaternionDistance(target.q, recovered.q);
  } else {
    terms.rotation = ChordalLoss(target.R, recovered.R, options.rotation_loss == "chordal_squared");
  }
  terms.translation = options.translation_loss == "mse_cosine"
                          ? TranslationMseCosine(target.t, recovered.t)
                          : TranslationL1(target.t, recovered.t);
  return terms;
}

GeneratorLosses ComputeGeneratorLosses(Generator& g_ab, Generator& g_ba, Discriminator& d_a,
                                       Discriminator& d_b, const torch::Tensor& f1,
                                       const torch::Tensor& f2, const LossOptions& options) {
  TORCH_CHECK(f1.sizes() == f2.sizes(), "cyclevo: frame batches differ in shape: ", f1.sizes(),
              " and ", f2.sizes());
  // D_A and D_B only judge here; their own step comes with the detached fakes.
  FrozenParameters frozen({d_a.ptr().get(), d_b.ptr().get()});

  GeneratorLosses out;
  out.pose12 = g_ab->Pose(f1, f2);  // prev_from_cur
  out.pose21 = g_ba->Pose(f2, f1);  // cur_from_prev
  out.fake2 = g_ab->Translate(f1, out.pose12);
  out.fake1 = g_ba->Translate(f2, out.pose21);
  out.rec1 = g_ba->Translate(out.fake2, out.pose21);
  out.rec2 = g_ab->Translate(out.fake1, out.pose12);

  out.adversarial_ab = LsganLoss(d_b->forward(out.fake2), true);
  out.adversarial_ba = LsganLoss(d_a->forward(out.fake1), true);
  out.image_cycle = ImageL1(out.rec1, f1) + ImageL1(out.rec2, f2);
  out.pair = ImageL1(out.fake2, f2) + ImageL1(out.fake1, f1);

  {
    // With lambda2 = 0 the pose cycle is only logged: no graph for it.
    std::optional<torch::NoGradGuard> no_grad;
    if (options.lambda2 == 0) no_grad.emplace();
    out.pose12_hat = g_ab->Pose(out.rec1, f2);
    out.pose21_hat = g_ba->Pose(out.rec2, f1);
    const PoseCycleTerms c12 = PoseCycleLoss(out.pose12, out.pose12_hat, options);
    const PoseCycleTerms c21 = PoseCycleLoss(out.pose21, out.pose21_hat, options);
    out.pose_rotation = c12.rotation + c21.rotation;
    out.pose_translation = c12.translation + c21.translation;
    out.pose_cycle = out.pose_rotation + out.pose_translation;
  }

  if (options.identity_weight > 0) {
    const RelativePose identity = IdentityPose(f1.size(0), f1.options());
    out.identity = 0.5 * (ImageL1(g_ba->Translate(f1, identity), f1) +
                          ImageL1(g_ab->Translate(f2, identity), f2));
  } else {
    out.identity = torch::zeros({}, f1.options());
  }

  out.total = options.adversarial_weight * (out.adversarial_ab + out.adversarial_ba) +
              options.lambda1 * out.image_cycle;
  if (options.lambda2 > 0) out.total = out.total + options.lambda2 * out.pose_cycle;
  if (options.identity_weight > 0) out.total = out.total + options.identity_weight * out.identity;
  if (options.pair_weight > 0) out.total = out.total + options.pair_weight * out.pair;
  return out;
}

}  // namespace bodyslam::cyclevo
