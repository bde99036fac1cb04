// ZoeDepth (Bhat et al. 2023) in native LibTorch: ZoeD_N, ZoeD_K and ZoeD_NK, reading the
// official checkpoint files (ZoeD_M12_N.pt, ...) directly.
//
// The module tree mirrors the official one, so the model's parameter and buffer names are the
// official state-dict keys: `core.core.pretrained.model.blocks.0.attn.qkv.weight`, ...,
// `seed_bin_regressor._net.0.weight`, `attractors.nyu.0._net.2.bias` (ZoeD_NK), ... A few
// official keys are accepted but not used (IsIgnoredKey): the per-block
// `relative_position_index` buffers (valid for the pretrain window only; the index is rebuilt for
// every input grid), and BEiT's classification `fc_norm` / `head`.
#pragma once

#include <torch/torch.h>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "bodyslam/core/precision.h"
#include "bodyslam/models/checkpoint/state_dict_reader.h"
#include "bodyslam/models/zoe/zoe_config.h"

namespace bodyslam::zoe {

struct Dpt;
struct SeedBinRegressor;
struct Mlp1x1;
struct Attractor;
struct ConditionalLogBinomial;
struct PatchTransformer;
struct Linear;
struct Conv;

// Named intermediate tensors with the fixture names ("prep", "beit_tokens_block05",
// "reassembled_1", "layer1_rn", "refinenet4", "head_out_conv", "rel_depth", "conv2",
// "seed_bin_centers", "seed_bin_widths_normed" (normed bins), "seed_projector", "projector_i",
// "attractor_i_centers", "attractor_i_b" (normed bins), "patch_transformer_out",
// "domain_logits" (NK), "clb_p", "clb_t", "metric_depth").
using Trace = std::map<std::string, torch::Tensor>;

struct ZoeOutput {
  torch::Tensor metric_depth;   // (B, 1, h, w) at network resolution, metres
  torch::Tensor rel_depth;      // (B, h, w) MiDaS relative (inverse-like) depth
  torch::Tensor domain_logits;  // (B, 2) for ZoeD_NK, undefined otherwise
  std::string domain;           // the head used ("" for ZoeD_N/K)
};

class ZoeDepthImpl : public torch::nn::Module {
 public:
  explicit ZoeDepthImpl(const ZoeConfig& config);

  // model(x): x is (B, 3, H, W) RGB in [0, 1]; resized and normalised as PrepForMidas does.
  // For ZoeD_NK the whole batch takes one head, chosen by the summed router logits.
  ZoeOutput Forward(const torch::Tensor& x, Trace* trace = nullptr);

  // model.infer(x): reflect padding, horizontal-flip averaging, bicubic upsampling back to the
  // input size; returns (B, 1, H, W) metric depth. `domains`, when given, receives the head each
  // pass used (original, flipped).
  torch::Tensor Infer(const torch::Tensor& x, bool with_flip_aug = true, bool pad_input = true,
                      std::vector<std::string>* domains = nullptr);

  const ZoeConfig& config() const { return config_; }

  // Kernel precision of the CPU inference path (OneDnnApplies): "fp32" (the default; what the
  // reference fixtures check) or "bf16": BEiT's token GEMMs and attention products and the DPT
  // decoder's convolutions in bfloat16 with float accumulation (layer norms, softmax, residuals
  // and the metric head stay float). bf16 needs BeitConfig::onednn_gemm and a CPU with
  // AVX512-BF16 (Bf16Supported()); otherwise throws bodyslam::Error.
  void SetPrecision(Precision precision);
  Precision precision() const { return precision_; }
  // True when SetPrecision(Precision::kBf16) can run here: LibTorch with oneDNN on an AVX512-BF16
  // CPU.
  static bool Bf16Supported();

  // Copies a state dict in by name. Strict: every model parameter/buffer must be present with its
  // exact shape and dtype, and every other key must be ignorable (IsIgnoredKey). Otherwise throws
  // bodyslam::Error naming `source` and listing the missing, unexpected and mismatched keys.
  void LoadStateDict(const checkpoint::NamedTensors& state, const std::string& source);
  // As LoadStateDict, but the tensors of `state` become the parameters (no copy of the weights;
  // the caller gives `state` up).
  void TakeStateDict(checkpoint::NamedTensors&& state, const std::string& source);
  // Reads `pt_file` (official trainer format: {"model": state_dict, ...}) and loads it, with the
  // checks of LoadStateDict. The tensors read become the parameters (no copy), so loading holds
  // one copy of the weights: peak memory is about the file's size. Call it while the model is
  // on the CPU (afterwards `->to(device)` as usual).
  void LoadCheckpoint(const std::filesystem::path& pt_file);

  // Names and shapes of everything LoadStateDict expects, in registration order.
  std::vector<std::pair<std::string, std::vector<int64_t>>> ExpectedKeys() const;

  // Fills every float parameter with seeded random values of a plausible scale (benchmarks only).
  void RandomizeParameters(uint64_t seed);

 private:
  torch::Tensor Prep(const torch::Tensor& x) const;
  // LoadStateDict's checks; then copies (adopt false) or takes over the tensors (adopt true).
  void Load(const checkpoint::NamedTensors& state, const std::string& source, bool adopt);

  ZoeConfig config_;
  Precision precision_ = Precision::kFp32;
  std::shared_ptr<Dpt> dpt_;
  std::shared_ptr<Conv> conv2_;
  std::shared_ptr<PatchTransformer> router_;
  std::shared_ptr<Linear> classifier0_, classifier2_;
  struct Head {
    std::shared_ptr<SeedBinRegressor> seed;
    std::vector<std::shared_ptr<Attractor>> attractors;
    std::shared_ptr<ConditionalLogBinomial> clb;
    BinConfig bins;
  };
  std::map<std::string, Head> heads_;
  std::shared_ptr<Mlp1x1> seed_projector_;
  std::vector<std::shared_ptr<Mlp1x1>> projectors_;
};
TORCH_MODULE(ZoeDepth);

// Official state-dict keys that are accepted and not used (see the file comment).
bool IsIgnoredKey(const std::string& key);

// The variant a ZoeDepth state dict was saved from, by its keys: the router
// (`patch_transformer.*`) means ZoeD_NK; otherwise the last attractor's outputs, one per
// attractor (softplus bins, ZoeD_N) or two (normed bins, ZoeD_K); the official last level has one
// attractor. Throws bodyslam::Error naming `source` for a state dict that is not ZoeDepth's (or
// whose last level is not 1 or 2 outputs wide).
Variant DetectVariant(const checkpoint::NamedTensors& state, const std::string& source);

}  // namespace bodyslam::zoe
