#include "bodyslam/models/cyclevo/options.h"

#include <algorithm>

namespace bodyslam::cyclevo {

void DiscriminatorOptions::Visit(OptionVisitor& v) {
  v.Enum("variant", variant, kDiscriminatorVariantNames,
         "PatchGAN variant: CycleGAN's NLayerDiscriminator (70x70 for n_layers 3) or the "
         "authors' code's one.");
  v.Field("base_width", base_width, "Channels of the first discriminator conv.");
  v.Field("n_layers", n_layers, "Stride-2 layers after the first conv (3 = 70x70 PatchGAN).");
}

void DiscriminatorOptions::Check() const {
  CHECK_OPTION_GE(base_width, 1);
  CHECK_OPTION_IN(n_layers, 1, 6);
}

void NetworkOptions::Visit(OptionVisitor& v) {
  v.Field("encoder_widths", encoder_widths,
          "Encoder channels: after the 7x7 conv, then after each stride-2 conv.");
  v.Field("residual_blocks", residual_blocks, "Residual blocks of the decoder.");
  v.Field("pose_conv_width", pose_conv_width, "Channels of the pose tail's stride-2 conv.");
  v.Field("pose_hidden", pose_hidden, "Hidden units of the pose tail's MLP.");
  v.Enum("pose_pool", pose_pool, kPosePoolNames,
         "How the pose tail reduces its conv map: the average over positions (mean, the "
         "paper's), the average and its first moments in x and y (moments: sees a roll), or "
         "every position with its own weights (flatten).");
  v.Field("coordinates", coordinates,
          "Append each pixel's x and y in [-1, 1] to the encoder's input (CoordConv; not the "
          "paper's): lets the pose network tell where a motion is seen.");
  v.Field("flow_input", flow_input,
          "Append the dense optical flow prev -> cur (pyramidal Lucas-Kanade, units of 2 px) to "
          "the encoder's input (not the paper's): the network reads sub-pixel motion, a roll "
          "above all, that it does not learn to measure on smooth tissue.");
  v.Field("flow_levels", flow_levels,
          "Depths of the flow's coarse-to-fine pyramid (model.flow_input); with several, each "
          "pixel takes the flow whose photometric residual is lowest.");
  v.Enum("norm", norm, kNormNames, "Normalisation layer after convs.");
  v.Enum("init", init, kInitNames,
         "Weight init: CycleGAN's N(0, init_gain) or LibTorch's default.");
  v.Field("init_gain", init_gain, "Standard deviation of the `normal` init.");
  v.Enum("translate", translate, kTranslateNames,
         "Translate mode: G outputs the frame (decoder, the paper), the depth with which the "
         "input frame is warped by M (warp), or no decoder: the frame is warped by M with the "
         "data's own depth and intrinsics (depth; needs data.depth).");
  v.Field("warp_focal", warp_focal,
          "Focal length of the crop in pixels for translate: warp (0 = the crop side).");
  v.Field("translation_unit_m", translation_unit_m,
          "translate: depth: metres per unit of the predicted translation (0.01 = centimetres).");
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
  v.Field("lambda1", lambda1, "Weight of the image-cycle L1 loss (paper eq. 1).");
  v.Field("lambda2", lambda2, "Weight of the pose-cycle loss (paper eq. 1-2); 0 = ablation.");
  v.Field("adversarial_weight", adversarial_weight, "Weight of each LSGAN generator term.");
  v.Field("identity_weight", identity_weight,
          "Weight of the identity loss (0 = paper; the authors' code uses 5).");
  v.Enum("rotation_loss", rotation_loss, kRotationLossNames,
         "Rotation term of the pose cycle: ||R - R_hat||_F (paper), its square, or the "
         "authors' quaternion distance.");
  v.Enum("translation_loss", translation_loss, kTranslationLossNames,
         "Translation term of the pose cycle: summed L1 (paper) or MSE + cosine (authors).");
  v.Field("detach_targets", detach_targets,
          "Detach the real pair's poses in the pose cycle (paper: no).");
  v.Field("pair_weight", pair_weight,
          "Weight of the paired translation loss L1(fake2, f2) + L1(fake1, f1) (0 = paper).");
  v.Field("static_weight", static_weight,
          "Weight of the static-pair loss ||R - I||_F + |t|_1 of each pose network on a frame "
          "paired with itself (a quarter of the batch; 0 = paper).");
  v.Field("photometric_weight", photometric_weight,
          "Weight of the view-synthesis loss (SSIM + L1, auto-masked, multi-scale; 0 = paper). "
          "Needs model.translate: depth.");
  v.Field("ssim_weight", ssim_weight, "Share of the SSIM term in the photometric error.");
  v.Field("photometric_scales", photometric_scales, "Image scales of the photometric loss.");
  v.Field("automask", automask,
          "Keep only pixels whose warped error is below the unwarped one (monodepth2).");
  v.Field("gain_compensation", gain_compensation,
          "Divide out the pair's brightness ratio before the photometric comparison.");
}

void LossOptions::Check() const {
  CHECK_OPTION_GE(lambda1, 0);
  CHECK_OPTION_GE(lambda2, 0);
  CHECK_OPTION_GE(adversarial_weight, 0);
  CHECK_OPTION_GE(identity_weight, 0);
  CHECK_OPTION_GE(pair_weight, 0);
  CHECK_OPTION_GE(static_weight, 0);
  CHECK_OPTION_GE(photometric_weight, 0);
  CHECK_OPTION_IN(ssim_weight, 0, 1);
  CHECK_OPTION_IN(photometric_scales, 1, 5);
}

}  // namespace bodyslam::cyclevo
