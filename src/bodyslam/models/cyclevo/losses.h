// CycleVO losses (paper eq. 1-4; docs/architecture.md "One CycleVO training step").
//
// Every loss returns a 0-dim tensor and is differentiable in all its inputs. Batch reductions are
// means; per-sample reductions are stated per function.
#pragma once

#include <torch/torch.h>

#include <optional>

#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/cyclevo/options.h"

namespace bodyslam::cyclevo {

// Added under the square root of the chordal distance so its gradient stays finite at R = R_hat.
inline constexpr double kChordalEps = 1e-12;

// LSGAN: mean((prediction - target)^2) with target 1 (real) or 0 (fake), over all patch scores.
torch::Tensor LsganLoss(const torch::Tensor& prediction, bool target_real);
// The discriminator's LSGAN loss, 0.5 * (LsganLoss(real, 1) + LsganLoss(fake, 0)) as in CycleGAN.
torch::Tensor DiscriminatorLoss(const torch::Tensor& prediction_real,
                                const torch::Tensor& prediction_fake);

// Image-cycle L1: mean |recovered - real| over every pixel, channel and sample.
torch::Tensor ImageL1(const torch::Tensor& recovered, const torch::Tensor& real);

// Chordal distance ||R - R_hat||_F per sample, computed as sqrt(sum + kChordalEps); `squared`
// gives sum ((R - R_hat)^2) instead. Mean over the batch. R, R_hat: [B, 3, 3].
torch::Tensor ChordalLoss(const torch::Tensor& R, const torch::Tensor& R_hat, bool squared);
// Translation L1: sum_i |t_i - t_hat_i| over the 3 components per sample, mean over the batch.
torch::Tensor TranslationL1(const torch::Tensor& t, const torch::Tensor& t_hat);
// The authors' rotation term: ||q / |q| - q_hat / |q_hat|||_2 per sample, mean over the batch.
// (Their code takes one norm over the whole batch; the per-sample mean is the batch-size-
// independent form.) q, q_hat: [B, 4].
torch::Tensor QuaternionDistance(const torch::Tensor& q, const torch::Tensor& q_hat);
// The authors' translation term: mean_i (t_i - t_hat_i)^2 + (1 - cos(t, t_hat)) per sample
// (cosine with eps 1e-8), mean over the batch.
torch::Tensor TranslationMseCosine(const torch::Tensor& t, const torch::Tensor& t_hat);

// Images in [-1, 1] brought to [0, 1], the range SSIM's constants assume.
// SSIM over 3x3 windows (reflection padding; C1 = 0.01^2, C2 = 0.03^2, as monodepth2), per pixel
// and channel, of images in [0, 1]: [B, C, H, W].
torch::Tensor Ssim(const torch::Tensor& a, const torch::Tensor& b);
// The photometric error per pixel [B, 1, H, W] of images in [0, 1]: ssim_weight * (1 - SSIM) / 2
// + (1 - ssim_weight) * |a - b|, mean over channels.
torch::Tensor PhotometricError(const torch::Tensor& a, const torch::Tensor& b, double ssim_weight);

// The view-synthesis loss of one direction (LossOptions::photometric_weight): `source` warped into
// the view of `target` by source_from_target `pose7` with the target's z-depth and intrinsics
// [B, 4], compared photometrically at options.photometric_scales scales and averaged over the
// target pixels that have a depth. A pixel the warp leaves out (auto-masked, or projected behind
// or outside the source) is charged the error of no motion (monodepth2's per-pixel minimum with
// the identity error). `warped` is the full-size warped source (the translated frame).
struct ViewSynthesis {
  torch::Tensor loss;
  torch::Tensor warped;
};
ViewSynthesis ViewSynthesisLoss(const torch::Tensor& source, const torch::Tensor& target,
                                const torch::Tensor& target_depth, const torch::Tensor& pose7,
                                const torch::Tensor& intrinsics, const LossOptions& options);

// loss.depth_weight: the scale-invariant log error (Eigen et al. 2014, lambda = 1) between a log
// inverse depth [B, 1, h, w] and a z-depth [B, 1, H, W] (0 = none; H, W multiples of h, w)
// area-averaged to h x w over the cells whose pixels all have a depth: per sample
// mean(d^2) - mean(d)^2 with d = prediction + log(depth); mean over the samples with cells.
torch::Tensor ScaleInvariantDepthLoss(const torch::Tensor& log_inverse_depth,
                                      const torch::Tensor& depth);

// One direction of the pose cycle: rotation and translation terms between the pose of the real
// pair (`real`) and the pose from the recovered frame (`recovered`), per options.rotation_loss /
// translation_loss. `real` is detached first when options.detach_targets.
struct PoseCycleTerms {
  torch::Tensor rotation;
  torch::Tensor translation;
};
PoseCycleTerms PoseCycleLoss(const RelativePose& real, const RelativePose& recovered,
                             const LossOptions& options);

// The generator side of one training step, exactly as docs/architecture.md's "One CycleVO training
// step" (f1 = previous, f2 = current frame):
//   M12 = P_AB(f1, f2), M21 = P_BA(f2, f1); fake2 = G_AB(f1, M12), fake1 = G_BA(f2, M21);
//   rec1 = G_BA(fake2, M21), rec2 = G_AB(fake1, M12); M12_hat = P_AB(rec1, f2),
//   M21_hat = P_BA(rec2, f1).
// With model.translate: depth (`geometry` given) G is the warp with the data's depth instead:
//   fake2 = warp(f1, depth2, M12), fake1 = warp(f2, depth1, M21), rec1 = warp(fake2, depth1, M21),
//   rec2 = warp(fake1, depth2, M12), and w_photo * (VS(f1 -> f2) + VS(f2 -> f1)) is added.
//   total = w_adv * (LSGAN(D_B(fake2), 1) + LSGAN(D_A(fake1), 1))
//         + lambda1 * (L1(rec1, f1) + L1(rec2, f2))
//         + lambda2 * (rot(R12, R12_hat) + trans(t12, t12_hat) + rot(R21, R21_hat) + trans(...))
//         + w_idt * (L1(G_BA(f1, I), f1) + L1(G_AB(f2, I), f2)) / 2
//         + w_pair * (L1(fake2, f2) + L1(fake1, f1))   (not in the paper; 0 by default)
//         + w_static * static_pose                      (not in the paper; 0 by default)
//         + w_depth * depth, the depth head's error     (not in the paper; 0 by default)
//         + w_photo * photometric                       (not in the paper; 0 by default).
// The adversarial terms are evaluated only when adversarial_weight > 0 (zero otherwise).
// The discriminators' parameters are frozen while their graph is built, so total.backward()
// leaves their gradients untouched. Terms with weight 0 are still evaluated for logging where
// cheap: the pose cycle without autograd (E + P on the recovered frames), the recovered frames
// without autograd when lambda1 and lambda2 are both 0, the identity loss not at all (zero).
struct GeneratorLosses {
  torch::Tensor total;
  torch::Tensor adversarial_ab;  // LSGAN(D_B(fake2), real): G_AB fooling D_B
  torch::Tensor adversarial_ba;  // LSGAN(D_A(fake1), real): G_BA fooling D_A
  torch::Tensor image_cycle;     // L1(rec1, f1) + L1(rec2, f2)
  torch::Tensor pose_cycle;      // pose_rotation + pose_translation
  torch::Tensor pose_rotation;   // both directions
  torch::Tensor pose_translation;
  torch::Tensor identity;     // 0 when identity_weight == 0
  torch::Tensor pair;         // L1(fake2, f2) + L1(fake1, f1), computed always (cheap)
  torch::Tensor photometric;  // VS(f1 -> f2) + VS(f2 -> f1); 0 without geometry
  torch::Tensor depth;        // the depth head's scale-invariant error; 0 when its weight is 0
  torch::Tensor static_pose;  // L_static of P_AB(f1, f1) and P_BA(f2, f2); 0 when its weight is 0
  // For the discriminator step and the sample grids.
  torch::Tensor fake1, fake2, rec1, rec2;
  RelativePose pose12, pose21;          // from the real pairs: prev_from_cur, cur_from_prev
  RelativePose pose12_hat, pose21_hat;  // from (rec1, f2) and (rec2, f1)
};
GeneratorLosses ComputeGeneratorLosses(Generator& g_ab, Generator& g_ba, Discriminator& d_a,
                                       Discriminator& d_b, const torch::Tensor& f1,
                                       const torch::Tensor& f2, const LossOptions& options,
                                       const ViewGeometry& geometry = {});

}  // namespace bodyslam::cyclevo
