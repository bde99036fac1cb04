// Every size and option of a ZoeDepth model (ZoeD_N, ZoeD_K, ZoeD_NK), so the official full-size
// models and the tiny reference fixtures are built by one code path. No torch here.
#pragma once

#include <array>
#include <filesystem>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"

namespace bodyslam::zoe {

enum class Variant { kN, kK, kNK };

// The official config's string modes, by the names its JSON uses.
enum class ResizeMethod { kMinimal, kLowerBound, kUpperBound };
inline constexpr EnumName<ResizeMethod> kResizeMethodNames[] = {
    {"minimal", ResizeMethod::kMinimal},
    {"lower_bound", ResizeMethod::kLowerBound},
    {"upper_bound", ResizeMethod::kUpperBound}};
enum class BinCenters { kSoftplus, kNormed };
inline constexpr EnumName<BinCenters> kBinCentersNames[] = {{"softplus", BinCenters::kSoftplus},
                                                            {"normed", BinCenters::kNormed}};
enum class AttractorKind { kMean, kSum };
inline constexpr EnumName<AttractorKind> kAttractorKindNames[] = {{"mean", AttractorKind::kMean},
                                                                  {"sum", AttractorKind::kSum}};
enum class AttractorType { kInv, kExp };
inline constexpr EnumName<AttractorType> kAttractorTypeNames[] = {{"inv", AttractorType::kInv},
                                                                  {"exp", AttractorType::kExp}};
// The short names (N, K, NK) that configs and the peer use; VariantName gives "ZoeD_N".
inline constexpr EnumName<Variant> kVariantNames[] = {
    {"N", Variant::kN}, {"K", Variant::kK}, {"NK", Variant::kNK}};

// timm 0.6.13 `Beit` as MiDaS' beitl16_384 backbone uses it (rel-pos bias per block, q/v bias,
// layer scale, no absolute position embedding).
struct BeitConfig {
  int patch_size = 16;
  int in_chans = 3;
  int embed_dim = 1024;
  int depth = 24;
  int num_heads = 16;
  int mlp_hidden = 4096;
  double layer_norm_eps = 1e-6;
  // Patch grid of the pretraining image (the rel-pos tables are sized for it): 384 / 16.
  std::array<int, 2> pretrain_window = {24, 24};
  // Blocks whose outputs feed the DPT reassemble stages.
  std::array<int, 4> hooks = {5, 11, 17, 23};
  // Kernel choice, not a size: run the token GEMMs (qkv/proj/MLP/readout linears and the two
  // attention products) as oneDNN 1x1 convolutions on channels-last views when inference runs
  // on the CPU in float32 (LibTorch's plain matmul goes to the system BLAS, which is much slower
  // here). false: torch::linear / torch::matmul.
  bool onednn_gemm = true;
};

// MiDaS DPTDepthModel decoder and head.
struct DptConfig {
  std::array<int, 4> reassemble_features = {256, 512, 1024, 1024};
  int features = 256;        // fusion width (head_features_1)
  int head_features_2 = 32;  // channels of the head's `out_conv` (ZoeDepth's N_MIDAS_OUT)
  bool non_negative = true;
};

// ZoeDepth's PrepForMidas: resize to a multiple of 32 near `net_hw`, then normalise.
struct PrepConfig {
  std::array<int, 2> net_hw = {384, 512};
  bool keep_aspect_ratio = true;  // true: the hub's "infer" config; false: "eval" (fixed size)
  int ensure_multiple_of = 32;
  ResizeMethod resize_method = ResizeMethod::kMinimal;
  std::array<double, 3> mean = {0.5, 0.5, 0.5};
  std::array<double, 3> std = {0.5, 0.5, 0.5};
};

// One metric head's bins (ZoeD_NK has two: nyu, kitti).
struct BinConfig {
  std::string name;  // "" for the single head of ZoeD_N/ZoeD_K (unkeyed module names)
  int n_bins = 64;
  double min_depth = 1e-3;
  double max_depth = 10.0;
};

// The transformer router of ZoeD_NK (PatchTransformerEncoder + MLP classifier).
struct RouterConfig {
  int patch_size = 1;
  int embedding_dim = 128;
  int num_heads = 4;
  int dim_feedforward = 1024;
  int num_layers = 4;
  double layer_norm_eps = 1e-5;
  int classifier_hidden = 128;
  std::vector<std::string> domains = {"nyu", "kitti"};  // order of the logits
};

struct MetricHeadConfig {
  BinCenters bin_centers_type = BinCenters::kSoftplus;
  int bin_embedding_dim = 128;
  std::vector<BinConfig> heads = {BinConfig{}};
  int seed_mlp_dim = 256;
  int projector_mlp_dim = 128;
  int attractor_mlp_dim = 128;
  // Attractors per decoder level as the layers are actually built (ZoeD_NK: 16 at every level).
  std::vector<int> n_attractors = {16, 8, 4, 1};
  AttractorKind attractor_kind = AttractorKind::kMean;
  AttractorType attractor_type = AttractorType::kInv;
  // The official AttractorLayer(s) call inv/exp_attractor without alpha and gamma, so the
  // function defaults (300, 2) apply whatever the config says (`attractor_alpha: 1000`).
  double attractor_alpha = 300.0;
  int attractor_gamma = 2;
  bool memory_efficient = false;  // loop-and-divide instead of torch.mean (ZoeD_NK)
  int clb_bottleneck_factor = 2;
  double min_temp = 0.0212;
  double max_temp = 50.0;
  bool use_rel_depth = true;  // concatenate relative depth to the CLB input (ZoeD_N/K)
  bool inverse_midas = false;
  bool has_router = false;  // ZoeD_NK
  RouterConfig router;
};

// DepthModel.infer(): reflect padding, flip averaging, bicubic upsampling.
struct InferConfig {
  bool pad_input = true;
  double fh = 3.0;
  double fw = 3.0;
  bool with_flip_aug = true;
};

struct ZoeConfig {
  Variant variant = Variant::kN;
  BeitConfig beit;
  DptConfig dpt;
  PrepConfig prep;
  MetricHeadConfig head;
  InferConfig infer;

  // The official hub models, `hubconf.ZoeD_N/K/NK(pretrained=False, config_mode='infer')`, but
  // with ZoeD_K's max_depth 80 (the hub's infer default of 10 is a known ZoeDepth bug).
  static ZoeConfig Official(Variant variant);
  // Throws ConfigError naming the field when sizes are inconsistent.
  void Check() const;
};

std::string VariantName(Variant v);

// Reads a reference fixture's config.json (schema_version 2, see fixtures/zoe/PROVENANCE.md).
// Error naming the file and the missing field on failure.
ZoeConfig ZoeConfigFromFixtureJson(const std::filesystem::path& config_json);

// The official Resize(..., ensure_multiple_of, resize_method).get_size for an input of
// `in_h` x `in_w`: returns {h, w}. Rounds half to even as np.round does.
std::array<int, 2> ResizeSize(const PrepConfig& prep, int in_h, int in_w);

// The per-side pad of DepthModel._infer_with_pad_aug: {pad_h, pad_w} = int(sqrt(dim/2) * f).
std::array<int, 2> InferPadding(const InferConfig& infer, int in_h, int in_w);

}  // namespace bodyslam::zoe
