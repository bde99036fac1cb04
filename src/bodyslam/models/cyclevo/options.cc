#include "bodyslam/models/cyclevo/options.h"

#include <algorithm>

namespace bodyslam::cyclevo {

void DiscriminatorOptions::Visit(OptionVisitor& v) {
  v.Enum("variant", variant, kDiscriminatorVariantNames,
         "PatchGAN variant: CycleGAN's NLayerDiscriminator (70x70 for n_layers 3) or the "
         "authors' code's one.\n"
         "patchgan = n_layers stride-2 4x4 convs, then two stride-1 4x4 convs.\n"
         "authors = n_layers + 1 stride-2 4x4 convs, ZeroPad(1,0,1,0), a 4x4 conv: output "
         "H/2^(n_layers+1).");
  v.Field("base_width", base_width,
          "Channels of the first discriminator conv; doubled after every stride-2 conv, capped at "
          "8x.");
  v.Field("n_layers", n_layers,
          "Stride-2 layers after the first conv (3 = 70x70 PatchGAN); for authors see variant.");
}

void DiscriminatorOptions::Check() const {
  CHECK_OPTION_GE(base_width, 1);
  CHECK_OPTION_IN(n_layers, 1, 6);
}

void NetworkOptions::Visit(OptionVisitor& v) {
  v.Field("encoder_widths", encoder_widths,
          "Encoder channels: after the 7x7 conv, then after each stride-2 conv.\n"
          "One stride-2 3x3 conv per further entry; the decoder mirrors them back.\n"
          "Paper: 64, 128, 256 (z is 256 x crop/4 x crop/4).");
  v.Field("residual_blocks", residual_blocks,
          "Residual blocks of the decoder G at the bottleneck width.");
  v.Field("pose_conv_width", pose_conv_width,
          "Channels of the pose tail's stride-2 3x3 conv (paper: 512).");
  v.Field("pose_hidden", pose_hidden,
          "Hidden units of the pose tail's MLP: its first Linear (Linear 512->128->7).");
  v.Enum("pose_pool", pose_pool, kPosePoolNames,
         "How the pose tail reduces its conv map [B, C, s, s] to the Linear's input.\n"
         "mean (the paper's): the average over positions, [B, C]; it cannot tell a roll from its\n"
         "opposite where the texture is too smooth for a local curl (docs/cyclevo_training.md).\n"
         "moments: the average and the first moments mean(z), mean(x z), mean(y z), x, y in\n"
         "[-1, 1] across the map, [B, 3C]: a roll (the curl of the motion field,\n"
         "sum(x v_y - y v_x)) and a forward step (its divergence) are linear in them.\n"
         "flatten: every position with its own weights, [B, C s^2].");
  v.Retired("pose_flatten", "pose_pool: flatten replaces pose_flatten: true, mean its false");
  v.Field("coordinates", coordinates,
          "Append each pixel's x and y in [-1, 1] to the encoder's input (CoordConv; not the "
          "paper's).\n"
          "Lets the pose network tell where a motion is seen: convolutions and the pose tail's\n"
          "global average pool cannot otherwise, yet that is what separates a roll from its\n"
          "opposite and a forward step from a withdrawal (their flow fields hold the same local\n"
          "motions in other places).");
  v.Field("image_input", image_input,
          "Give the encoder the pair's colours (the paper). false: the flow alone (needs\n"
          "model.flow_input), so that the pose cannot come from what the frames show, only from\n"
          "how they move (docs/cyclevo_training.md, \"The flow alone\").");
  v.Field("depth_head", depth_head,
          "A training-only head on the pose encoder that predicts the first frame's log inverse\n"
          "depth (loss.depth_weight; not the paper's). Depth tells a sideways step from a turn\n"
          "(docs/cyclevo_training.md, \"The sideways step read as a turn\"). Not exported.");
  v.Field("flow_input", flow_input,
          "Append the dense optical flow prev -> cur to the encoder's input (not the paper's).\n"
          "DenseFlow, a pyramidal Lucas-Kanade solve, in units of 2 px. The network then reads\n"
          "sub-pixel motion, a roll above all, that it does not learn to measure on smooth tissue\n"
          "(docs/cyclevo_training.md, \"Where roll is lost\"). Pose mode only sees a real pair;\n"
          "translate mode's [f, f] has zero flow.");
  v.Field("flow_levels", flow_levels,
          "Depths of the flow's coarse-to-fine pyramid (model.flow_input; 2x2 pooling a level).\n"
          "With several, each pixel takes the flow of the depth whose photometric residual is\n"
          "lowest: a deeper pyramid follows larger motions and is worse on small ones\n"
          "(docs/cyclevo_training.md, \"The flow's pyramid\"). The default is the one depth the\n"
          "networks before session 14 were trained with, so a checkpoint without the key reads\n"
          "as it was trained.");
  v.Enum("norm", norm, kNormNames,
         "Normalisation layer after convs (instance = CycleGAN's InstanceNorm2d, no affine).");
  v.Enum("init", init, kInitNames,
         "Weight init: CycleGAN's N(0, init_gain) or LibTorch's default.\n"
         "normal = N(0, init_gain) weights, zero biases; torch = LibTorch's default\n"
         "Kaiming-uniform, as the authors' code leaves it.");
  v.Field("init_gain", init_gain, "Standard deviation of the `normal` init.");
  v.Enum("translate", translate, kTranslateNames,
         "Translate mode: what the decoder G produces (not the paper's unless decoder).\n"
         "decoder (the paper): G outputs the translated frame itself (Tanh, 3 channels).\n"
         "warp: G outputs the depth of the frame to be generated (1 channel, a sigmoid disparity\n"
         "in [1/kWarpMaxDepth, 1/kWarpMinDepth]); the translated frame is the input frame\n"
         "inversely warped by M (pinhole camera, focal warp_focal, principal point at the crop\n"
         "centre). M then has its geometric meaning (prev_from_cur moves f_prev to f_cur)\n"
         "instead of being a free 7-number code the decoder may read in any basis. Pose mode,\n"
         "the pose tail and the exported pose network are the same as with decoder.\n"
         "depth: no decoder; the input frame is inversely warped by M with the real z-depth of\n"
         "the frame to be generated (needs data.depth: sequence) and the crops' own intrinsics\n"
         "(each training sequence's intrinsics.yaml, scaled by the resize and shifted by the\n"
         "crop): view synthesis of the real neighbouring frame, so M must carry the motion.\n"
         "The objective of configs/cyclevo_vs.yaml (with loss.photometric_weight).");
  v.Field("warp_focal", warp_focal,
          "Focal length of the crop in pixels for translate: warp (0 = the crop side, a 53 degree\n"
          "field of view): the frames' fx after data.resize_shorter; cropping keeps it.");
  v.Field("translation_unit_m", translation_unit_m,
          "translate: depth: metres per unit of the predicted translation (0.01 = centimetres).\n"
          "The depth is divided by it before the warp, so the network predicts translations in\n"
          "this unit; exported poses are in it too. In centimetres they are of order 0.1 per\n"
          "frame, where Adam's steps on the last layer are small against them; in metres a step\n"
          "of the last layer would be larger than the motion.");
  v.Section("discriminator", discriminator, "PatchGAN discriminators D_A, D_B.");
}

void NetworkOptions::Check() const {
  CheckOption(encoder_widths.size() >= 2, "encoder_widths",
              "needs at least 2 entries (the 7x7 conv and one stride-2 conv)");
  CheckOption(
      std::all_of(encoder_widths.begin(), encoder_widths.end(), [](int w) { return w >= 1; }),
      "encoder_widths", "every width must be >= 1");
  CheckOption(encoder_widths.size() <= 6, "encoder_widths", "at most 6 entries");
  const int divisor = 1 << Downsamplings();
  CheckOption(crop >= divisor && crop % divisor == 0, "crop",
              Str("must be a positive multiple of ", divisor, " (2^", Downsamplings(), " for ",
                  encoder_widths.size(), " encoder widths), got ", crop));
  CHECK_OPTION_GE(residual_blocks, 0);
  CHECK_OPTION_GE(pose_conv_width, 1);
  CHECK_OPTION_GE(pose_hidden, 1);
  CheckOption(image_input || flow_input, "image_input",
              "false needs model.flow_input: true (the encoder would read nothing)");
  CheckOption(!flow_levels.empty() && flow_levels.size() <= 4, "flow_levels",
              "needs 1 to 4 pyramid depths");
  for (const int l : flow_levels)
    CheckOption(l >= 1 && l <= kMaxFlowLevels, "flow_levels",
                Str("every depth must be 1..", kMaxFlowLevels, ", got ", l));
  CHECK_OPTION_GT(init_gain, 0);
  CHECK_OPTION_GT(translation_unit_m, 0);
  CHECK_OPTION_GE(warp_focal, 0);
  CheckSection("discriminator", discriminator);
  // The discriminator's stride-2 convs must leave at least a 2x2 grid for its 4x4 convs.
  const int d_strides =
      discriminator.n_layers + (discriminator.variant == DiscriminatorVariant::kAuthors ? 1 : 0);
  CheckOption(crop >> d_strides >= 2, "discriminator.n_layers",
              Str("too many stride-2 layers (", d_strides, ") for crop ", crop));
}

void LossOptions::Visit(OptionVisitor& v) {
  v.Field("lambda1", lambda1,
          "Weight of the image-cycle L1 loss (paper eq. 1): L1(rec1, f1) + L1(rec2, f2).\n"
          "The paper gives no number; 10 is CycleGAN's lambda and the literal factor in the\n"
          "authors' code.");
  v.Field("lambda2", lambda2,
          "Weight of the pose-cycle loss (paper eq. 1-2); 0 = ablation.\n"
          "The paper gives no number: its ablation (Fig. 5) only contrasts lambda2 != 0 with 0.\n"
          "The authors' code gives the image- and pose-cycle terms one factor: default = lambda1.");
  v.Field("adversarial_weight", adversarial_weight,
          "Weight of each LSGAN generator term, L_adv(G) and L_adv(F) (1 in eq. 1).");
  v.Field("identity_weight", identity_weight,
          "Weight of the identity loss (0 = paper; the authors' code uses 5).\n"
          "L_idt = (L1(G_BA(f1, I), f1) + L1(G_AB(f2, I), f2)) / 2, I the identity motion.");
  v.Enum("rotation_loss", rotation_loss, kRotationLossNames,
         "Rotation term of the pose cycle: ||R - R_hat||_F (paper), its square, or the authors'.\n"
         "chordal = ||R - R_hat||_F per sample (eq. 3); chordal_squared = its square;\n"
         "quaternion = ||q - q_hat||_2 of the unit quaternions (the authors' code).");
  v.Enum("translation_loss", translation_loss, kTranslationLossNames,
         "Translation term of the pose cycle: summed L1 (paper) or MSE + cosine (authors).\n"
         "l1 = sum_i |t_i - t_hat_i| per sample (eq. 4);\n"
         "mse_cosine = mean_i (t_i - t_hat_i)^2 + (1 - cos(t, t_hat)) per sample.");
  v.Field("detach_targets", detach_targets,
          "Detach the real pair's poses (the targets) in the pose cycle.\n"
          "The paper and the authors' code let the gradient flow into both sides.");
  v.Field("pair_weight", pair_weight,
          "Weight of the paired translation loss L1(fake2, f2) + L1(fake1, f1) (0 = paper).\n"
          "The paper's pre-task is G(f_prev, M) ~ f_cur, but its objective (eq. 1) never compares\n"
          "fake2 with f2: previous and current frames come from one distribution, so the\n"
          "adversarial terms are met by G(f, M) = f, the image cycle then holds for every M and\n"
          "the pose cycle for every pose tail. This term is what makes M carry the motion.");
  v.Field("static_weight", static_weight,
          "Weight of the static-pair loss (0 = paper): a frame paired with itself has not moved.\n"
          "||R - I||_F + |t|_1 of P_AB(f1, f1) and P_BA(f2, f2), on the first quarter of the\n"
          "batch (at least one pair). The auto-masked photometric loss gives such pairs no\n"
          "gradient (every pixel is masked); without this term a network reads a rotation of up\n"
          "to 0.2 deg on identical frames (docs/cyclevo_training.md, \"Passes\").");
  v.Field("depth_weight", depth_weight,
          "Weight of the depth head's loss (0 = paper; needs model.depth_head and data.depth).\n"
          "Per sample, the scale-invariant log error of Eigen et al. 2014 between the head's log\n"
          "inverse depth of f1 (P_AB's encoder) and of f2 (P_BA's) and the data's depth, area-\n"
          "averaged to the encoder map: mean(d^2) - mean(d)^2 over the cells with depth.");
  v.Field("photometric_weight", photometric_weight,
          "Weight of the view-synthesis loss (SSIM + L1, auto-masked, multi-scale; 0 = paper).\n"
          "Needs model.translate: depth.\n"
          "As monodepth2 (Godard et al. 2019), per pixel between the target frame and the source\n"
          "frame warped into it: pe(a, b) = ssim_weight * (1 - SSIM(a, b)) / 2\n"
          "+ (1 - ssim_weight) * |a - b| (3x3 SSIM, mean over channels). Pixels without depth or\n"
          "projected outside the source are left out. Averaged over photometric_scales and over\n"
          "both directions (fake2 vs f2, fake1 vs f1).");
  v.Field("ssim_weight", ssim_weight, "Share of the SSIM term in the photometric error.");
  v.Field("photometric_scales", photometric_scales,
          "Image scales of the photometric loss.\n"
          "Scale s warps the 2^s-times smaller frames with the intrinsics scaled to them, which\n"
          "widens the basin of convergence.");
  v.Field("automask", automask,
          "Keep only pixels whose warped error is below the unwarped one (monodepth2).\n"
          "The per-pixel minimum of the two errors.");
  v.Field("gain_compensation", gain_compensation,
          "Divide out the pair's brightness ratio before the photometric comparison.\n"
          "Mean of the target over the valid pixels / mean of the warped source there, per sample\n"
          "and channel, not differentiated: a gain change between frames (auto-exposure, the\n"
          "light's distance) is not motion.");
}

void LossOptions::Check() const {
  CHECK_OPTION_GE(lambda1, 0);
  CHECK_OPTION_GE(lambda2, 0);
  CHECK_OPTION_GE(adversarial_weight, 0);
  CHECK_OPTION_GE(identity_weight, 0);
  CHECK_OPTION_GE(pair_weight, 0);
  CHECK_OPTION_GE(static_weight, 0);
  CHECK_OPTION_GE(depth_weight, 0);
  CHECK_OPTION_GE(photometric_weight, 0);
  CHECK_OPTION_IN(ssim_weight, 0, 1);
  CHECK_OPTION_IN(photometric_scales, 1, 5);
}

}  // namespace bodyslam::cyclevo
