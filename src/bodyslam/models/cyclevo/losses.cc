#include "bodyslam/models/cyclevo/losses.h"

#include <optional>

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

torch::Tensor Ssim(const torch::Tensor& a, const torch::Tensor& b) {
  CheckSameShape(a, b, "Ssim");
  namespace F = torch::nn::functional;
  constexpr double kC1 = 0.01 * 0.01, kC2 = 0.03 * 0.03;
  const auto pad = [](const torch::Tensor& x) {
    return F::pad(x, F::PadFuncOptions({1, 1, 1, 1}).mode(torch::kReflect));
  };
  const auto pool = [](const torch::Tensor& x) {
    return F::avg_pool2d(x, F::AvgPool2dFuncOptions(3).stride(1));
  };
  const torch::Tensor pa = pad(a), pb = pad(b);
  const torch::Tensor mu_a = pool(pa), mu_b = pool(pb);
  const torch::Tensor var_a = pool(pa * pa) - mu_a * mu_a;
  const torch::Tensor var_b = pool(pb * pb) - mu_b * mu_b;
  const torch::Tensor cov = pool(pa * pb) - mu_a * mu_b;
  const torch::Tensor num = (2 * mu_a * mu_b + kC1) * (2 * cov + kC2);
  const torch::Tensor den = (mu_a * mu_a + mu_b * mu_b + kC1) * (var_a + var_b + kC2);
  return (num / den).clamp(-1, 1);
}

torch::Tensor PhotometricError(const torch::Tensor& a, const torch::Tensor& b, double ssim_weight) {
  CheckSameShape(a, b, "PhotometricError");
  const torch::Tensor l1 = (a - b).abs().mean(1, /*keepdim=*/true);
  if (ssim_weight == 0) return l1;
  const torch::Tensor dssim = ((1 - Ssim(a, b)) / 2).mean(1, /*keepdim=*/true);
  return ssim_weight * dssim + (1 - ssim_weight) * l1;
}

namespace {

// x [B, C, H, W] averaged over 2^s x 2^s blocks.
torch::Tensor Downscale(const torch::Tensor& x, int s) {
  if (s == 0) return x;
  const int64_t f = int64_t{1} << s;
  return torch::nn::functional::avg_pool2d(x, torch::nn::functional::AvgPool2dFuncOptions(f));
}

// Per sample and channel, sum(target * mask) / sum(image * mask): the brightness ratio.
torch::Tensor GainRatio(const torch::Tensor& image, const torch::Tensor& target,
                        const torch::Tensor& mask) {
  const torch::Tensor num = (target * mask).sum({2, 3}, true);
  const torch::Tensor den = (image * mask).sum({2, 3}, true);
  return torch::where(den > 1e-6, num / den.clamp_min(1e-6), torch::ones_like(den));
}

}  // namespace

ViewSynthesis ViewSynthesisLoss(const torch::Tensor& source, const torch::Tensor& target,
                                const torch::Tensor& target_depth, const torch::Tensor& pose7,
                                const torch::Tensor& intrinsics, const LossOptions& options) {
  CheckSameShape(source, target, "ViewSynthesisLoss");
  const torch::Tensor src01 = (source + 1) / 2, tgt01 = (target + 1) / 2;
  ViewSynthesis out;
  torch::Tensor total = torch::zeros({}, source.options());
  for (int s = 0; s < options.photometric_scales; ++s) {
    const double f = static_cast<double>(int64_t{1} << s);
    const torch::Tensor src = Downscale(src01, s), tgt = Downscale(tgt01, s);
    torch::Tensor depth = target_depth, k = intrinsics;
    if (s > 0) {
      torch::NoGradGuard no_grad;
      // Depth averaged over the pixels that have one; a block with a hole has none.
      const torch::Tensor has = (target_depth > 0).to(target_depth.dtype());
      const torch::Tensor covered = Downscale(has, s);
      depth =
          torch::where(covered > 0.999, Downscale(target_depth * has, s) / covered.clamp_min(1e-6),
                       torch::zeros_like(covered));
      // Pixel centres: (c + 0.5) / f - 0.5.
      k = torch::cat({intrinsics.slice(1, 0, 2) / f, (intrinsics.slice(1, 2, 4) + 0.5) / f - 0.5},
                     1);
    }
    WarpedView view = WarpWithIntrinsics(src, depth, pose7, k);
    if (s == 0) out.warped = view.image * 2 - 1;
    torch::Tensor warped = view.image, unwarped = src;
    if (options.gain_compensation) {
      torch::Tensor ratio, ratio_id;
      {
        torch::NoGradGuard no_grad;  // the ratio itself is not differentiated
        ratio = GainRatio(view.image, tgt, view.valid);
        ratio_id = GainRatio(src, tgt, torch::ones_like(view.valid));
      }
      warped = view.image * ratio;
      unwarped = src * ratio_id;
    }
    const torch::Tensor error = PhotometricError(warped, tgt, options.ssim_weight);
    torch::Tensor identity;  // the error of no motion at all
    {
      torch::NoGradGuard no_grad;
      identity = PhotometricError(unwarped, tgt, options.ssim_weight);
      // Pixels the warp explains no better than no motion at all (static with the camera, the
      // light's own pattern) are left out, as monodepth2's per-pixel minimum does.
      if (options.automask) view.valid = view.valid * (error < identity).to(error.dtype());
    }
    // Every pixel with a depth counts: one the warp explains is charged its error, one it leaves
    // out (auto-masked, or sent behind or outside the source) the error of no motion. A pose that
    // sends every pixel out of view then scores what no motion scores, never better (averaged
    // over the explained pixels alone, it scored 0: a degenerate minimum).
    const torch::Tensor has_depth = (depth > 0).to(error.dtype());
    const torch::Tensor charged = view.valid * error + (has_depth - view.valid) * identity;
    total = total + charged.sum() / has_depth.sum().clamp_min(1.0);
  }
  out.loss = total / options.photometric_scales;
  return out;
}

PoseCycleTerms PoseCycleLoss(const RelativePose& real, const RelativePose& recovered,
                             const LossOptions& options) {
  const RelativePose target = options.detach_targets ? real.Detached() : real;
  PoseCycleTerms terms;
  if (options.rotation_loss == RotationLoss::kQuaternion) {
    terms.rotation = QuaternionDistance(target.q, recovered.q);
  } else {
    terms.rotation =
        ChordalLoss(target.R, recovered.R, options.rotation_loss == RotationLoss::kChordalSquared);
  }
  terms.translation = options.translation_loss == TranslationLoss::kMseCosine
                          ? TranslationMseCosine(target.t, recovered.t)
                          : TranslationL1(target.t, recovered.t);
  return terms;
}

torch::Tensor ScaleInvariantDepthLoss(const torch::Tensor& log_inverse_depth,
                                      const torch::Tensor& depth) {
  const int64_t h = log_inverse_depth.size(2), w = log_inverse_depth.size(3);
  TORCH_CHECK(
      depth.dim() == 4 && depth.size(1) == 1 && depth.size(2) % h == 0 && depth.size(3) % w == 0,
      "ScaleInvariantDepthLoss: depth ", depth.sizes(), " is not a multiple of ",
      log_inverse_depth.sizes());
  const std::vector<int64_t> cell = {depth.size(2) / h, depth.size(3) / w};
  namespace F = torch::nn::functional;
  const torch::Tensor valid = (depth > 0).to(depth.dtype());
  const torch::Tensor covered = F::avg_pool2d(valid, F::AvgPool2dFuncOptions(cell));
  const torch::Tensor mean_depth =
      F::avg_pool2d(depth * valid, F::AvgPool2dFuncOptions(cell)) / covered.clamp_min(1e-12);
  const torch::Tensor mask = (covered > 0.999).to(depth.dtype()).detach();
  const torch::Tensor d = (log_inverse_depth + mean_depth.clamp_min(1e-12).log().detach()) * mask;
  const torch::Tensor n = mask.sum({1, 2, 3});
  const torch::Tensor has = (n > 0).to(depth.dtype());
  const torch::Tensor safe_n = n.clamp_min(1);
  const torch::Tensor mean = d.sum({1, 2, 3}) / safe_n;
  const torch::Tensor per_sample = (d * d).sum({1, 2, 3}) / safe_n - mean * mean;
  return (per_sample * has).sum() / has.sum().clamp_min(1);
}

GeneratorLosses ComputeGeneratorLosses(Generator& g_ab, Generator& g_ba, Discriminator& d_a,
                                       Discriminator& d_b, const torch::Tensor& f1,
                                       const torch::Tensor& f2, const LossOptions& options,
                                       const ViewGeometry& geometry) {
  TORCH_CHECK(f1.sizes() == f2.sizes(), "cyclevo: frame batches differ in shape: ", f1.sizes(),
              " and ", f2.sizes());
  // D_A and D_B only judge here; their own step comes with the detached fakes.
  FrozenParameters frozen({d_a.ptr().get(), d_b.ptr().get()});

  GeneratorLosses out;
  if (options.depth_weight > 0) {
    TORCH_CHECK(geometry.defined(), "cyclevo: loss.depth_weight needs the data's depth");
    GeneratorImpl::PoseAndDepth ab = g_ab->PoseWithDepth(f1, f2);
    GeneratorImpl::PoseAndDepth ba = g_ba->PoseWithDepth(f2, f1);
    out.pose12 = ab.pose;
    out.pose21 = ba.pose;
    out.depth = ScaleInvariantDepthLoss(ab.log_inverse_depth, geometry.depth1) +
                ScaleInvariantDepthLoss(ba.log_inverse_depth, geometry.depth2);
  } else {
    out.pose12 = g_ab->Pose(f1, f2);  // prev_from_cur
    out.pose21 = g_ba->Pose(f2, f1);  // cur_from_prev
    out.depth = torch::zeros({}, f1.options());
  }
  // The recovered frames carry gradients only into the image and pose cycles; with both weights
  // 0 they are only logged, and their warps build no graph.
  std::optional<torch::NoGradGuard> no_cycle_graph;
  const auto without_cycle_graph = [&] {
    if (options.lambda1 == 0 && options.lambda2 == 0) no_cycle_graph.emplace();
  };
  if (geometry.defined()) {
    // Translate `depth`: G is the warp with the data's depth (view synthesis of the real frame).
    const auto warp = [&](const torch::Tensor& source, const torch::Tensor& target_depth,
                          const RelativePose& pose) {
      return WarpWithIntrinsics(source, target_depth, pose.Vector7(), geometry.intrinsics).image;
    };
    const ViewSynthesis vs2 = ViewSynthesisLoss(f1, f2, geometry.depth2, out.pose12.Vector7(),
                                                geometry.intrinsics, options);
    const ViewSynthesis vs1 = ViewSynthesisLoss(f2, f1, geometry.depth1, out.pose21.Vector7(),
                                                geometry.intrinsics, options);
    out.photometric = vs2.loss + vs1.loss;
    out.fake2 = vs2.warped;
    out.fake1 = vs1.warped;
    without_cycle_graph();
    out.rec1 = warp(out.fake2, geometry.depth1, out.pose21);
    out.rec2 = warp(out.fake1, geometry.depth2, out.pose12);
  } else {
    out.fake2 = g_ab->Translate(f1, out.pose12);
    out.fake1 = g_ba->Translate(f2, out.pose21);
    without_cycle_graph();
    out.rec1 = g_ba->Translate(out.fake2, out.pose21);
    out.rec2 = g_ab->Translate(out.fake1, out.pose12);
    out.photometric = torch::zeros({}, f1.options());
  }
  no_cycle_graph.reset();

  if (options.adversarial_weight > 0) {
    out.adversarial_ab = LsganLoss(d_b->forward(out.fake2), true);
    out.adversarial_ba = LsganLoss(d_a->forward(out.fake1), true);
  } else {
    out.adversarial_ab = out.adversarial_ba = torch::zeros({}, f1.options());
  }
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

  if (options.static_weight > 0) {
    // A frame paired with itself: the identity, whatever the scene.
    const int64_t n = std::max<int64_t>(1, f1.size(0) / 4);
    const auto static_loss = [](const RelativePose& pose) {
      const RelativePose identity = IdentityPose(pose.R.size(0), pose.R.options());
      return ChordalLoss(identity.R, pose.R, /*squared=*/false) + TranslationL1(identity.t, pose.t);
    };
    const torch::Tensor a = f1.slice(0, 0, n), b = f2.slice(0, 0, n);
    out.static_pose = static_loss(g_ab->Pose(a, a)) + static_loss(g_ba->Pose(b, b));
  } else {
    out.static_pose = torch::zeros({}, f1.options());
  }

  out.total = options.adversarial_weight * (out.adversarial_ab + out.adversarial_ba) +
              options.lambda1 * out.image_cycle;
  if (options.lambda2 > 0) out.total = out.total + options.lambda2 * out.pose_cycle;
  if (options.identity_weight > 0) out.total = out.total + options.identity_weight * out.identity;
  if (options.pair_weight > 0) out.total = out.total + options.pair_weight * out.pair;
  if (options.static_weight > 0) out.total = out.total + options.static_weight * out.static_pose;
  if (options.depth_weight > 0) out.total = out.total + options.depth_weight * out.depth;
  if (options.photometric_weight > 0)
    out.total = out.total + options.photometric_weight * out.photometric;
  return out;
}

}  // namespace bodyslam::cyclevo
