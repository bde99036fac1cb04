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
  DiscriminatorVariant variant = DiscriminatorVariant::kPatchGan;
  int base_width = 64;
  int n_layers = 3;

  void Visit(OptionVisitor& v);
  void Check() const;
};

struct NetworkOptions {
  // Side of the square centre crop the networks see (pixels). Not a config key: the trainer sets
  // it from data.crop, a pose file stores it, so one value has one key. Must be divisible by
  // 2^(len(encoder_widths) - 1) so the decoder restores the input size exactly.
  int crop = 128;
  std::vector<int> encoder_widths = {64, 128, 256};
  int residual_blocks = 9;
  int pose_conv_width = 512;
  int pose_hidden = 128;
  bool coordinates = false;
  bool image_input = true;
  bool depth_head = false;
  bool flow_input = false;
  std::vector<int> flow_levels = {kFlowLevels};
  PosePool pose_pool = PosePool::kMean;
  Norm norm = Norm::kInstance;
  Init init = Init::kNormal;
  double init_gain = 0.02;
  Translate translate = Translate::kDecoder;
  double warp_focal = 0.0;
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
  double lambda1 = 10.0;
  double lambda2 = 10.0;
  double adversarial_weight = 1.0;
  double identity_weight = 0.0;
  RotationLoss rotation_loss = RotationLoss::kChordal;
  TranslationLoss translation_loss = TranslationLoss::kL1;
  bool detach_targets = false;
  double pair_weight = 0.0;
  double static_weight = 0.0;
  double depth_weight = 0.0;

  double photometric_weight = 0.0;
  double ssim_weight = 0.85;
  int photometric_scales = 3;
  bool automask = true;
  bool gain_compensation = true;

  void Visit(OptionVisitor& v);
  void Check() const;
};

}  // namespace bodyslam::cyclevo
