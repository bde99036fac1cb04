// ZoeDepth building blocks (internal to bodyslam::zoe). Every module registers its parameters
// and children under the names of the official PyTorch modules, so `named_parameters()` of the
// assembled model equals the official `state_dict()` keys (minus the ignored ones, see
// zoe_model.h) and loading a checkpoint is a name-by-name copy.
//
// Parameters are allocated uninitialised (torch::empty): they are always loaded from a
// checkpoint, or filled by RandomizeParameters() for benchmarks.
#pragma once

#include <torch/torch.h>

#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bodyslam/models/zoe/zoe_config.h"

namespace bodyslam::zoe {

// Named intermediate tensors (fixture names: "prep", "reassembled_1", ...), when requested.
using Trace = std::map<std::string, torch::Tensor>;
inline void Record(Trace* trace, const std::string& name, const torch::Tensor& t) {
  if (trace) (*trace)[name] = t.detach();
}

// torch::cat({a, b}, 1) in a's memory format (torch::cat falls back to NCHW when one input is a
// one-channel map, whose strides suggest no format: the channels-last fast path must not).
torch::Tensor CatChannels(const torch::Tensor& a, const torch::Tensor& b);

// F.interpolate(x, size=(h, w), mode="bilinear", align_corners=True), as the official code's heads
// and its BEiT backbone call it.
torch::Tensor BilinearAc(const torch::Tensor& x, int64_t h, int64_t w);

// An empty container module: gives a path component (`core`, `pretrained`, `0`, ...).
struct Holder : torch::nn::Module {};

// Registers `child` under `name` (the official state-dict key) and returns it.
template <typename T>
std::shared_ptr<T> Add(torch::nn::Module& parent, const std::string& name,
                       std::shared_ptr<T> child) {
  return parent.register_module(name, std::move(child));
}
// An empty module under `name`: a level of the official key path (`core.core.pretrained`).
inline std::shared_ptr<Holder> AddHolder(torch::nn::Module& parent, const std::string& name) {
  return Add(parent, name, std::make_shared<Holder>());
}

// A copy of a parameter in another dtype (the bfloat16 weights of the bf16 path), made on first
// use and remade when the parameter's storage or version changes (a later LoadStateDict).
class CastCache {
 public:
  // `t` itself when it already has `dtype`.
  const torch::Tensor& Get(const torch::Tensor& t, torch::ScalarType dtype);

 private:
  torch::Tensor cast_;
  const void* source_ = nullptr;
  int64_t version_ = -1;
};

// nn.Conv2d / nn.ConvTranspose2d / nn.Linear / nn.LayerNorm with the official parameter names.
// `compute_dtype` kBFloat16 (the bf16 path, set by ZoeDepthImpl::SetPrecision): the convolution
// runs in bfloat16 on float inputs (OneDnnApplies) and returns float.
struct Conv : torch::nn::Module {
  Conv(int64_t in, int64_t out, int64_t kernel, int64_t stride = 1, int64_t padding = 0,
       bool bias = true);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;
  int64_t stride, padding;
  torch::ScalarType compute_dtype = torch::kFloat;
  CastCache weight_cast, bias_cast;
};
// Always float: LibTorch 1.13's bfloat16 conv_transpose2d returns a wrong (1x1) output.
struct ConvTranspose : torch::nn::Module {
  ConvTranspose(int64_t in, int64_t out, int64_t kernel, int64_t stride);
  torch::Tensor forward(const torch::Tensor& x) const;
  torch::Tensor weight, bias;
  int64_t stride;
};
struct Linear : torch::nn::Module {
  Linear(int64_t in, int64_t out, bool bias = true);
  // OneDnnLinear when `onednn` and OneDnnApplies(x) (in compute_dtype), else torch::linear.
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor weight, bias;
  bool onednn = false;
  torch::ScalarType compute_dtype = torch::kFloat;
  CastCache weight_cast;
};

// True when the oneDNN GEMM path can run for `x`: CPU float32, no autograd recording, and
// LibTorch built with oneDNN.
bool OneDnnApplies(const torch::Tensor& x);
// x W^T + b for x (..., K) float, W (O, K), b (O) float or undefined: one oneDNN matmul over the
// rows (OneDnnMatmul), with x converted to W's dtype (float32 or bfloat16); returns float.
torch::Tensor OneDnnLinear(const torch::Tensor& x, const torch::Tensor& weight,
                           const torch::Tensor& bias);
struct LayerNorm : torch::nn::Module {
  LayerNorm(int64_t dim, double eps);
  torch::Tensor forward(const torch::Tensor& x) const;
  torch::Tensor weight, bias;
  int64_t dim;
  double eps;
};

// ---- BEiT (timm 0.6.13 Beit with MiDaS' arbitrary-window forward) -----------------------------

// timm gen_relative_position_index for a window of h x w patches: (h*w+1)^2 int64.
torch::Tensor RelativePositionIndex(int64_t h, int64_t w);

struct BeitAttention : torch::nn::Module {
  BeitAttention(const BeitConfig& c);
  // x: (B, 1+h*w, E) for a patch grid of grid_h x grid_w.
  torch::Tensor forward(const torch::Tensor& x, int64_t grid_h, int64_t grid_w);
  // MiDaS _get_rel_pos_bias: the pretrain table bilinearly resized to the grid, (1, heads, N, N).
  torch::Tensor RelPosBias(int64_t grid_h, int64_t grid_w);

  // The resized table gathered for the grid: (n, n, heads), n = 1 + grid_h * grid_w.
  torch::Tensor RelPosBiasIJH(int64_t grid_h, int64_t grid_w);
  // RelPosBias as (heads, n, n) float written into `out` (contiguous): the fast path's
  // attention-bias operand. The resized table is kept while the grid and the table are unchanged.
  void RelPosBiasInto(int64_t grid_h, int64_t grid_w, const torch::Tensor& out);
  // RelativePositionIndex for the grid, cached.
  const torch::Tensor& Index(int64_t grid_h, int64_t grid_w);

  int64_t num_heads, head_dim;
  double scale;
  bool onednn;
  std::array<int, 2> window;
  torch::Tensor q_bias, v_bias, relative_position_bias_table;
  std::shared_ptr<Linear> qkv, proj;
  std::map<std::pair<int64_t, int64_t>, torch::Tensor> index_cache;
  torch::Tensor table_t_cache;  // the resized table, (heads, rows) float
  std::array<int64_t, 2> table_t_grid = {0, 0};
  const void* table_t_source = nullptr;  // the table's storage and version it was made from
  int64_t table_t_version = -1;
};

struct BeitBlock : torch::nn::Module {
  BeitBlock(const BeitConfig& c);
  // FastForward when the attention's `onednn` is set and OneDnnApplies(x), else the reference ops.
  torch::Tensor forward(const torch::Tensor& x, int64_t grid_h, int64_t grid_w);
  // The inference path: every product on oneDNN (OneDnnMatmul) in `gemm_dtype`, epilogues fused
  // (qkv bias; scale + relative-position bias; proj bias, layer scale and residual; fc1 bias +
  // GELU; fc2 bias, layer scale and residual), q/k/v read in place from the fused qkv output.
  // Layer norms and the softmax in float. x: (B, 1+h*w, E) float.
  torch::Tensor FastForward(const torch::Tensor& x, int64_t grid_h, int64_t grid_w);
  torch::ScalarType gemm_dtype = torch::kFloat;  // kBFloat16: the bf16 path
  CastCache qkv_cast, proj_cast, fc1_cast, fc2_cast;
  torch::Tensor gamma_1, gamma_2;
  std::shared_ptr<LayerNorm> norm1, norm2;
  std::shared_ptr<BeitAttention> attn;
  std::shared_ptr<Holder> mlp;
  std::shared_ptr<Linear> fc1, fc2;
};

struct Beit : torch::nn::Module {
  Beit(const BeitConfig& c);
  // x: (B, 3, H, W), H and W multiples of the patch size. Returns the raw token outputs of the
  // four hooked blocks, (B, 1+h*w, E) each.
  std::array<torch::Tensor, 4> forward(const torch::Tensor& x);
  BeitConfig config;
  torch::Tensor cls_token;
  std::shared_ptr<Conv> patch_proj;
  std::vector<std::shared_ptr<BeitBlock>> blocks;
};

// ---- MiDaS DPT ------------------------------------------------------------------------------

// act_postprocessN: ProjectReadout (index 0), 1x1 conv (3), resample (4: ConvT k4s4, ConvT k2s2,
// none, conv k3s2p1 for N = 1..4).
struct Reassemble : torch::nn::Module {
  Reassemble(int stage, int64_t vit_features, int64_t features, bool onednn_gemm);
  torch::Tensor forward(const torch::Tensor& tokens, int64_t grid_h, int64_t grid_w) const;
  int stage;
  std::shared_ptr<Linear> readout;
  std::shared_ptr<Conv> project, down;
  std::shared_ptr<ConvTranspose> up;
};

struct ResidualConvUnit : torch::nn::Module {
  explicit ResidualConvUnit(int64_t features);
  torch::Tensor forward(const torch::Tensor& x) const;
  std::shared_ptr<Conv> conv1, conv2;
};

struct FusionBlock : torch::nn::Module {
  explicit FusionBlock(int64_t features);
  // out = RCU2(x0 [+ RCU1(x1)]), resized to `size` (or x2), then 1x1 out_conv.
  torch::Tensor forward(const torch::Tensor& x0, const std::optional<torch::Tensor>& x1,
                        const std::optional<std::array<int64_t, 2>>& size) const;
  std::shared_ptr<ResidualConvUnit> rcu1, rcu2;
  std::shared_ptr<Conv> out_conv;
};

// DPTDepthModel + ZoeDepth's MidasCore hooks. Registered as `core.core`.
struct DptOutputs {
  torch::Tensor rel_depth;         // (B, h, w)
  torch::Tensor out_conv;          // output_conv[3] (B, head_features_2, h, w)
  torch::Tensor l4_rn;             // scratch.layer4_rn output
  std::array<torch::Tensor, 4> r;  // refinenet4, refinenet3, refinenet2, refinenet1
};
struct Dpt : torch::nn::Module {
  Dpt(const BeitConfig& beit, const DptConfig& dpt);
  DptOutputs forward(const torch::Tensor& x, Trace* trace);
  BeitConfig beit_config;
  std::shared_ptr<Beit> beit;
  std::array<std::shared_ptr<Reassemble>, 4> reassemble;
  std::array<std::shared_ptr<Conv>, 4> layer_rn;
  std::array<std::shared_ptr<FusionBlock>, 4> refinenet;  // refinenet1..4
  std::shared_ptr<Conv> head0, head2, head4;
  bool non_negative;
};

// ---- ZoeDepth metric head -------------------------------------------------------------------

// Conv1x1 -> ReLU -> Conv1x1 [-> act], under `_net.0` / `_net.2`.
struct Mlp1x1 : torch::nn::Module {
  Mlp1x1(int64_t in, int64_t hidden, int64_t out);
  torch::Tensor forward(const torch::Tensor& x) const;  // without the final activation
  torch::Tensor Net(const torch::Tensor& x) const { return Mlp1x1::forward(x); }
  std::shared_ptr<Conv> c0, c2;
};

struct SeedBinRegressor : Mlp1x1 {
  SeedBinRegressor(int64_t in, int64_t n_bins, int64_t mlp_dim, bool normed, double min_depth,
                   double max_depth);
  // Returns (first output, bin centres): normed: (widths_normed, centres); softplus: (centres,
  // centres).
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x) const;
  bool normed;
  double min_depth, max_depth;
};

struct Attractor : Mlp1x1 {
  Attractor(int64_t in, int64_t n_attractors, int64_t mlp_dim, bool normed,
            const MetricHeadConfig& c, double min_depth, double max_depth);
  // Returns (b_new_centers, B_centers) as AttractorLayer(Unnormed).forward(x, b_prev, prev_emb).
  std::pair<torch::Tensor, torch::Tensor> forward(const torch::Tensor& x,
                                                  const torch::Tensor& b_prev,
                                                  const torch::Tensor& prev_b_embedding) const;
  int64_t n_attractors;
  bool normed, memory_efficient, kind_mean, type_inv;
  double alpha;
  int gamma;
  double min_depth, max_depth;
};

struct ConditionalLogBinomial : torch::nn::Module {
  ConditionalLogBinomial(int64_t in, int64_t condition_dim, int64_t n_classes,
                         int64_t bottleneck_factor, double min_temp, double max_temp);
  // Returns the bin probabilities (B, K, h, w); records clb_p (B,h,w) and clb_t (B,1,h,w).
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& cond, Trace* trace) const;
  std::shared_ptr<Holder> transform;  // log_binomial_transform: buffers k_idx, K_minus_1
  torch::Tensor k_idx, K_minus_1;
  std::shared_ptr<Conv> m0, m2;
  int64_t n_classes;
  double min_temp, max_temp;
};

// ZoeD_NK's router: PatchTransformerEncoder (post-norm nn.TransformerEncoder, S,N,E layout).
struct EncoderLayer : torch::nn::Module {
  EncoderLayer(const RouterConfig& c);
  torch::Tensor forward(const torch::Tensor& x) const;  // (S, N, E)
  std::shared_ptr<Holder> self_attn;
  torch::Tensor in_proj_weight, in_proj_bias;
  std::shared_ptr<Linear> out_proj, linear1, linear2;
  std::shared_ptr<LayerNorm> norm1, norm2;
  int64_t num_heads;
};
struct PatchTransformer : torch::nn::Module {
  PatchTransformer(int64_t in_channels, const RouterConfig& c);
  torch::Tensor forward(const torch::Tensor& x) const;  // (N,C,H,W) -> (S, N, E), S = 1 + h*w
  std::vector<std::shared_ptr<EncoderLayer>> layers;
  std::shared_ptr<Conv> embedding;
};

}  // namespace bodyslam::zoe
