// Options of the CycleVO networks and losses (paper section 3.1; docs/architecture.md "One CycleVO
// training step").
//
// Torch-free on purpose: the config system, the CLI and the docs include this header.
// Defaults are the paper's architecture and objective (eq. 1-4); the authors' public Python code
// differs in a few places, which are available behind switches (see LossOptions).
#pragma once

#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/models/cyclevo/dense_flow_kernel.h"

namespace bodyslam::cyclevo {

enum class DiscriminatorVariant { kPatchGan, kAuthors };
inline constexpr EnumName<DiscriminatorVariant> kDiscriminatorVariantNames[] = {
    {"patchgan", DiscriminatorVariant::kPatchGan}, {"authors", DiscriminatorVariant::kAuthors}};

enum class PosePool { kMean, kMoments, kFlatten };
inline constexpr EnumName<PosePool> kPosePoolNames[] = {
    {"mean", PosePool::kMean}, {"moments", PosePool::kMoments}, {"flatten", PosePool::kFlatten}};

enum class Norm { kInstance, kBatch, kNone };
inline constexpr EnumName<Norm> kNormNames[] = {
    {"instance", Norm::kInstance}, {"batch", Norm::kBatch}, {"none", Norm::kNone}};

enum class Init { kNormal, kTorch };
inline constexpr EnumName<Init> kInitNames[] = {{"normal", Init::kNormal}, {"torch", Init::kTorch}};

enum class Translate { kDecoder, kWarp, kDepth };
inline constexpr EnumName<Translate> kTranslateNames[] = {
    {"decoder", Translate::kDecoder}, {"warp", Translate::kWarp}, {"depth", Translate::kDepth}};

enum class RotationLoss { kChordal, kChordalSquared, kQuaternion };
inline constexpr EnumName<RotationLoss> kRotationLossNames[] = {
    {"chordal", RotationLoss::kChordal},
    {"chordal_squared", RotationLoss::kChordalSquared},
    {"quaternion", RotationLoss::kQuaternion}};

// 3x3 stride-1 convolutions on the CPU (train.conv3x3, bench train.conv3x3).
enum class Conv3x3Kernel { kWinograd, kDirect };
inline constexpr EnumName<Conv3x3Kernel> kConv3x3KernelNames[] = {
    {"winograd", Conv3x3Kernel::kWinograd}, {"direct", Conv3x3Kernel::kDirect}};

enum class TranslationLoss { kL1, kMseCosine };
inline constexpr EnumName<TranslationLoss> kTranslationLossNames[] = {
    {"l1", TranslationLoss::kL1}, {"mse_cosine", TranslationLoss::kMseCosine}};

// The two PatchGAN discriminators D_A (judges previous frames) and D_B (judges current frames).
struct DiscriminatorOptions {
  // `patchgan`: CycleGAN's NLayerDiscriminator (n_layers stride-2 4x4 convs, then two stride-1
  // 4x4 convs; n_layers = 3 is the 70x70 PatchGAN). `authors`: the authors' code's variant
  // (n_layers + 1 stride-2 4x4 convs, ZeroPad(1,0,1,0), a 4x4 conv; output H/2^(n_layers+1)).
  DiscriminatorVariant variant = DiscriminatorVariant::kPatchGan;
  // Channels of the first conv; doubled after every stride-2 conv, capped at 8x.
  int base_width = 64;
  // Number of stride-2 layers after the first (patchgan); see `variant` for `authors`.
  int n_layers = 3;

  void Visit(OptionVisitor& v);
  void Check() const;
};

struct NetworkOptions {
  // Side of the square centre crop the networks see (pixels). Not a config key: the trainer sets
  // it from data.crop, a pose file stores it, so one value has one key. Must be divisible by
  // 2^(len(encoder_widths) - 1) so the decoder restores the input size exactly.
  int crop = 128;
  // Encoder channels: the first after the 7x7 conv, then one stride-2 3x3 conv per further entry.
  // The decoder mirrors them back. Paper: 64, 128, 256 (z is 256 x crop/4 x crop/4).
  std::vector<int> encoder_widths = {64, 128, 256};
  // Residual blocks of the decoder G at the bottleneck width.
  int residual_blocks = 9;
  // Channels of the pose tail's stride-2 3x3 conv (512 in the paper's architecture).
  int pose_conv_width = 512;
  // Hidden units of the pose tail's first Linear (Linear 512->128->7).
  int pose_hidden = 128;
  // Two more input channels holding each pixel's x and y in [-1, 1] (CoordConv; not the paper's).
  // Convolutions and the pose tail's global average pool cannot otherwise tell where in the image
  // a motion is seen, which is what separates a roll from its opposite and a forward step from a
  // withdrawal (their flow fields hold the same local motions in other places).
  bool coordinates = false;
  // Two more input channels holding the dense optical flow prev -> cur (DenseFlow, a pyramidal
  // Lucas-Kanade solve, in units of 2 px; not the paper's). The network then reads sub-pixel
  // motion that it does not learn to measure on smooth tissue by itself, above all a roll
  // (docs/cyclevo_training.md, "Where roll is lost"). Pose mode only sees a real pair; translate
  // mode's [f, f] has zero flow.
  bool flow_input = false;
  // Depths of the flow's pyramid (DenseFlow; 2x2 pooling per level). With several, each pixel
  // takes the flow of the depth whose photometric residual is lowest: a deeper pyramid follows
  // larger motions and is worse on small ones (docs/cyclevo_training.md, "The flow's pyramid").
  // The default is the one depth the networks before session 14 were trained with, so a
  // checkpoint without the key reads as it was trained.
  std::vector<int> flow_levels = {kFlowLevels};
  // How the pose tail reduces its conv map [B, C, s, s] to the Linear's input (not the paper's
  // unless `mean`):
  // `mean` (the paper): the average over positions, [B, C]. It cannot tell a roll from its
  //   opposite where the texture is too smooth for a local curl (docs/cyclevo_training.md).
  // `moments`: the average and the first moments, mean(z), mean(x z), mean(y z) with x, y in
  //   [-1, 1] across the map, [B, 3C]. A roll is the curl of the motion field, sum(x v_y - y v_x),
  //   and a forward step its divergence: both are linear in these moments.
  // `flatten`: every position with its own weights, [B, C s^2].
  PosePool pose_pool = PosePool::kMean;
  // Normalisation after convs: `instance` (CycleGAN's InstanceNorm2d, no affine), `batch`, `none`.
  Norm norm = Norm::kInstance;
  // Weight initialisation: `normal` (CycleGAN: N(0, init_gain) weights, zero biases) or `torch`
  // (LibTorch's default Kaiming-uniform, as the authors' code leaves it).
  Init init = Init::kNormal;
  double init_gain = 0.02;
  // What translate mode's decoder G produces (not the paper's architecture unless `decoder`):
  // `decoder` (the paper): G outputs the translated frame itself (Tanh, 3 channels).
  // `warp`: G outputs the depth of the frame to be generated (1 channel, a sigmoid disparity in
  // [1/kWarpMaxDepth, 1/kWarpMinDepth]), and the translated frame is the input frame inversely
  // warped by the motion M (pinhole camera, focal `warp_focal`, principal point at the crop
  // centre). The motion then has its geometric meaning (prev_from_cur moves f_prev to f_cur)
  // instead of being a free 7-number code the decoder may read in any basis. Pose mode, the
  // pose tail and the exported pose network are the same in both.
  // `depth`: no decoder. The translated frame is the input frame inversely warped by M with the
  // real z-depth of the frame to be generated (data.depth: sequence) and the crops' own
  // intrinsics (each training sequence's intrinsics.yaml, scaled by the resize and shifted by the
  // crop): view synthesis of the real neighbouring frame, so M must carry the motion. The
  // learning objective of configs/cyclevo_vs.yaml (with loss.photometric_weight).
  Translate translate = Translate::kDecoder;
  // Focal length of the crop in its pixels for `translate: warp` (the frames' fx after
  // data.resize_shorter; cropping keeps it). 0 = the crop side (a 53 degree field of view).
  double warp_focal = 0.0;
  // Translate `depth`: metres per unit of the pose tail's translation. The depth is divided by it
  // before the warp, so the network predicts translations in this unit (0.01: centimetres, values
  // of order 0.1 per frame, where Adam's steps on the last layer are small against them; in metres
  // a step of the last layer would be larger than the motion). Exported poses are in this unit.
  double translation_unit_m = 1.0;
  DiscriminatorOptions discriminator;

  void Visit(OptionVisitor& v);
  void Check() const;

  // Number of stride-2 convs in the encoder (= x2 upsamplings in the decoder).
  int Downsamplings() const { return static_cast<int>(encoder_widths.size()) - 1; }
  // Side of the latent grid z for a `crop` input.
  int LatentSize() const { return crop >> Downsamplings(); }
  // The focal length translate mode `warp` uses (warp_focal, or the crop side when 0).
  double WarpFocal() const { return warp_focal > 0 ? warp_focal : static_cast<double>(crop); }
  // Translate `depth` warps with the data's depth: no decoder or pose conditioning is built.
  bool HasDecoder() const { return translate != Translate::kDepth; }
};

struct LossOptions {
  // Weight of the image-cycle L1 loss, L_cycImg = L1(rec1, f1) + L1(rec2, f2) (eq. 1). The paper
  // gives no number; 10 is CycleGAN's lambda and the literal factor in the authors' code.
  double lambda1 = 10.0;
  // Weight of the pose-cycle loss L_cycPose (eq. 1-2). The paper gives no number either: its
  // ablation (Fig. 5) only contrasts lambda2 != 0 with lambda2 = 0. The authors' code multiplies
  // the image- and pose-cycle terms by the same factor, so the default equals lambda1.
  double lambda2 = 10.0;
  // Weight of each adversarial term, L_adv(G) and L_adv(F) (1 in eq. 1).
  double adversarial_weight = 1.0;
  // Weight of the identity loss (0 = off, the paper). The authors' code uses 5 with
  // L_idt = (L1(G_BA(f1, I), f1) + L1(G_AB(f2, I), f2)) / 2, I the identity motion.
  double identity_weight = 0.0;
  // Rotation term of L_cycPose: `chordal` = ||R - R_hat||_F per sample (eq. 3, the paper),
  // `chordal_squared` = ||R - R_hat||_F^2, `quaternion` = ||q - q_hat||_2 of the unit quaternions
  // (the authors' code).
  RotationLoss rotation_loss = RotationLoss::kChordal;
  // Translation term of L_cycPose: `l1` = sum_i |t_i - t_hat_i| per sample (eq. 4, the paper),
  // `mse_cosine` = mean_i (t_i - t_hat_i)^2 + (1 - cos(t, t_hat)) per sample (authors' variant).
  TranslationLoss translation_loss = TranslationLoss::kL1;
  // Detach the pose-cycle targets (the poses of the real pair). The paper and the authors' code
  // let the gradient flow into both sides.
  bool detach_targets = false;
  // Weight of the paired translation loss L_pair = L1(fake2, f2) + L1(fake1, f1) (0 = off, the
  // paper). The paper's pre-task is G(f_prev, M) ~ f_cur, but its objective (eq. 1) never
  // compares fake2 with f2: previous and current frames come from one distribution, so the
  // adversarial terms are met by G(f, M) = f, the image cycle then holds for every M, and the
  // pose cycle for every pose tail. This term is what makes M carry the motion.
  double pair_weight = 0.0;
  // Weight of the static-pair loss (0 = off, the paper): a frame paired with itself has not
  // moved, so L_static = ||R - I||_F + |t|_1 of P_AB(f1, f1) and P_BA(f2, f2), on the first
  // quarter of the batch (at least one pair). The auto-masked photometric loss gives such pairs
  // no gradient at all (every pixel is masked), and a network trained without them reads a
  // rotation of up to 0.2 deg on identical frames (docs/cyclevo_training.md, "Passes").
  double static_weight = 0.0;

  // Weight of the photometric view-synthesis loss (0 = off, the paper), for model.translate:
  // depth. As monodepth2 (Godard et al. 2019): per pixel, pe(a, b) = ssim_weight * (1 -
  // SSIM(a, b)) / 2 + (1 - ssim_weight) * |a - b| (3x3 SSIM, mean over channels), between the
  // target frame and the source frame warped into it; auto-masking keeps a pixel only where the
  // warped error is below the error of the unwarped source (per-pixel minimum of the two); pixels
  // without depth or projected outside the source are left out. Averaged over
  // photometric_scales image scales (scale s warps the 2^s-times smaller frames with the
  // intrinsics scaled to them, which widens the basin of convergence) and over both directions
  // (fake2 vs f2, fake1 vs f1).
  double photometric_weight = 0.0;
  double ssim_weight = 0.85;
  int photometric_scales = 3;
  bool automask = true;
  // Divide out the brightness ratio of the pair (mean of the target over the valid pixels / mean
  // of the warped source there, per sample and channel, not differentiated) before comparing: a
  // gain change between frames (auto-exposure, the light's distance) is not motion.
  bool gain_compensation = true;

  void Visit(OptionVisitor& v);
  void Check() const;
};

}  // namespace bodyslam::cyclevo
