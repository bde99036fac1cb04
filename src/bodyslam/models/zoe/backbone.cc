// Primitive layers, the BEiT backbone and the MiDaS DPT decoder.
#include <ATen/Parallel.h>

#include <cmath>

#include "bodyslam/models/zoe/layers.h"
#include "bodyslam/models/zoe/onednn_matmul.h"

namespace bodyslam::zoe {

namespace F = torch::nn::functional;

namespace {
torch::Tensor Bilinear(const torch::Tensor& x, std::vector<int64_t> size, bool align_corners) {
  return F::interpolate(
      x,
      F::InterpolateFuncOptions().size(size).mode(torch::kBilinear).align_corners(align_corners));
}
}  // namespace

// ---- primitives -------------------------------------------------------------------------------

torch::Tensor BilinearAc(const torch::Tensor& x, int64_t h, int64_t w) {
  return F::interpolate(x, F::InterpolateFuncOptions()
                               .size(std::vector<int64_t>{h, w})
                               .mode(torch::kBilinear)
                               .align_corners(true));
}

torch::Tensor CatChannels(const torch::Tensor& a, const torch::Tensor& b) {
  TORCH_CHECK(a.dim() == 4 && b.dim() == 4, "CatChannels: (B, C, H, W) tensors");
  auto sizes = a.sizes().vec();
  sizes[1] += b.size(1);
  auto out = torch::empty(sizes, a.options().memory_format(a.suggest_memory_format()));
  out.narrow(1, 0, a.size(1)).copy_(a);
  out.narrow(1, a.size(1), b.size(1)).copy_(b);
  return out;
}

const torch::Tensor& CastCache::Get(const torch::Tensor& t, torch::ScalarType dtype) {
  if (!t.defined() || t.scalar_type() == dtype) return t;
  const int64_t version = t.is_inference() ? 0 : static_cast<int64_t>(t._version());
  if (!cast_.defined() || source_ != t.data_ptr() || version_ != version ||
      cast_.scalar_type() != dtype) {
    cast_ = t.detach().to(dtype).contiguous();
    source_ = t.data_ptr();
    version_ = version;
  }
  return cast_;
}

Conv::Conv(int64_t in, int64_t out, int64_t kernel, int64_t stride_, int64_t padding_,
           bool has_bias)
    : stride(stride_), padding(padding_) {
  weight = register_parameter("weight", torch::empty({out, in, kernel, kernel}));
  if (has_bias) bias = register_parameter("bias", torch::empty({out}));
}
torch::Tensor Conv::forward(const torch::Tensor& x) {
  if (compute_dtype != torch::kFloat && OneDnnApplies(x)) {
    return torch::conv2d(x.to(compute_dtype), weight_cast.Get(weight, compute_dtype),
                         bias_cast.Get(bias, compute_dtype), {stride, stride}, {padding, padding})
        .to(torch::kFloat);
  }
  return torch::conv2d(x, weight, bias, {stride, stride}, {padding, padding});
}

ConvTranspose::ConvTranspose(int64_t in, int64_t out, int64_t kernel, int64_t stride_)
    : stride(stride_) {
  weight = register_parameter("weight", torch::empty({in, out, kernel, kernel}));
  bias = register_parameter("bias", torch::empty({out}));
}
torch::Tensor ConvTranspose::forward(const torch::Tensor& x) const {
  return torch::conv_transpose2d(x, weight, bias, {stride, stride});
}

Linear::Linear(int64_t in, int64_t out, bool has_bias) {
  weight = register_parameter("weight", torch::empty({out, in}));
  if (has_bias) bias = register_parameter("bias", torch::empty({out}));
}
torch::Tensor Linear::forward(const torch::Tensor& x) {
  if (onednn && OneDnnApplies(x)) {
    return OneDnnLinear(x, weight_cast.Get(weight, compute_dtype), bias);
  }
  return torch::linear(x, weight, bias);
}

bool OneDnnApplies(const torch::Tensor& x) {
  return OneDnnAvailable() && x.device().is_cpu() && x.scalar_type() == torch::kFloat &&
         !(torch::GradMode::is_enabled() && x.requires_grad());
}

torch::Tensor OneDnnLinear(const torch::Tensor& x, const torch::Tensor& weight,
                           const torch::Tensor& bias) {
  const int64_t k = x.size(-1), o = weight.size(0);
  const auto rows = x.reshape({-1, k}).to(weight.scalar_type());
  auto y = torch::empty({rows.size(0), o}, x.options().dtype(torch::kFloat));
  MatmulEpilogue epilogue;
  epilogue.bias = bias;
  OneDnnMatmul(rows, weight.t(), y, epilogue);
  auto sizes = x.sizes().vec();
  sizes.back() = o;
  return y.view(sizes);
}

LayerNorm::LayerNorm(int64_t dim_, double eps_) : dim(dim_), eps(eps_) {
  weight = register_parameter("weight", torch::empty({dim}));
  bias = register_parameter("bias", torch::empty({dim}));
}
torch::Tensor LayerNorm::forward(const torch::Tensor& x) const {
  return torch::layer_norm(x, {dim}, weight, bias, eps);
}

// ---- BEiT ---------------------------------------------------------------------------------------

torch::Tensor RelativePositionIndex(int64_t h, int64_t w) {
  const int64_t n = h * w;
  const int64_t num_relative_distance = (2 * h - 1) * (2 * w - 1) + 3;
  auto index = torch::zeros({n + 1, n + 1}, torch::kLong);
  auto a = index.accessor<int64_t, 2>();
  for (int64_t i = 0; i < n; ++i) {
    for (int64_t j = 0; j < n; ++j) {
      const int64_t dy = i / w - j / w + h - 1;
      const int64_t dx = i % w - j % w + w - 1;
      a[i + 1][j + 1] = dy * (2 * w - 1) + dx;
    }
  }
  for (int64_t j = 0; j <= n; ++j) a[0][j] = num_relative_distance - 3;  // cls -> token
  for (int64_t i = 0; i <= n; ++i) a[i][0] = num_relative_distance - 2;  // token -> cls
  a[0][0] = num_relative_distance - 1;                                   // cls -> cls
  return index;
}

BeitAttention::BeitAttention(const BeitConfig& c)
    : num_heads(c.num_heads),
      head_dim(c.embed_dim / c.num_heads),
      onednn(c.onednn_gemm),
      window(c.pretrain_window) {
  scale = std::pow(static_cast<double>(head_dim), -0.5);
  const int64_t e = c.embed_dim;
  q_bias = register_parameter("q_bias", torch::empty({e}));
  v_bias = register_parameter("v_bias", torch::empty({e}));
  const int64_t rows = (2 * window[0] - 1) * (2 * window[1] - 1) + 3;
  relative_position_bias_table =
      register_parameter("relative_position_bias_table", torch::empty({rows, num_heads}));
  qkv = Add(*this, "qkv", std::make_shared<Linear>(e, 3 * e, false));
  proj = Add(*this, "proj", std::make_shared<Linear>(e, e));
  proj->onednn = onednn;
}

torch::Tensor BeitAttention::RelPosBias(int64_t grid_h, int64_t grid_w) {
  return RelPosBiasIJH(grid_h, grid_w).permute({2, 0, 1}).contiguous().unsqueeze(0);
}

torch::Tensor BeitAttention::RelPosBiasIJH(int64_t grid_h, int64_t grid_w) {
  const int64_t old_h = 2 * window[0] - 1, old_w = 2 * window[1] - 1;
  const int64_t new_h = 2 * grid_h - 1, new_w = 2 * grid_w - 1;
  const int64_t old_sub = old_h * old_w;
  const auto& table = relative_position_bias_table;
  // As MiDaS: reshape(1, old_width, old_height, -1) (the pretrain windows are square), resize the
  // (2h-1) x (2w-1) sub-table bilinearly (align_corners=False), append the 3 cls rows.
  auto sub = table.slice(0, 0, old_sub).reshape({1, old_w, old_h, -1}).permute({0, 3, 1, 2});
  sub = Bilinear(sub, {new_h, new_w}, false);
  sub = sub.permute({0, 2, 3, 1}).reshape({new_h * new_w, -1});
  const auto new_table = torch::cat({sub, table.slice(0, old_sub)});
  const int64_t n = grid_h * grid_w + 1;
  return new_table.index_select(0, Index(grid_h, grid_w).view(-1)).view({n, n, -1});
}

const torch::Tensor& BeitAttention::Index(int64_t grid_h, int64_t grid_w) {
  const auto& table = relative_position_bias_table;
  auto& index = index_cache[{grid_h, grid_w}];
  if (!index.defined() || index.device() != table.device()) {
    index = RelativePositionIndex(grid_h, grid_w).to(table.device());
  }
  return index;
}

void BeitAttention::RelPosBiasInto(int64_t grid_h, int64_t grid_w, const torch::Tensor& out) {
  const auto& table = relative_position_bias_table;
  const int64_t version = table.is_inference() ? 0 : static_cast<int64_t>(table._version());
  if (!table_t_cache.defined() || table_t_grid[0] != grid_h || table_t_grid[1] != grid_w ||
      table_t_source != table.data_ptr() || table_t_version != version) {
    // The resized table (rows, heads) as (heads, rows): each head's row is a few kB (in cache).
    const int64_t old_h = 2 * window[0] - 1, old_w = 2 * window[1] - 1;
    const int64_t new_h = 2 * grid_h - 1, new_w = 2 * grid_w - 1;
    auto sub =
        table.slice(0, 0, old_h * old_w).reshape({1, old_w, old_h, -1}).permute({0, 3, 1, 2});
    sub = Bilinear(sub, {new_h, new_w}, false);
    sub = sub.permute({0, 2, 3, 1}).reshape({new_h * new_w, -1});
    table_t_cache =
        torch::cat({sub, table.slice(0, old_h * old_w)}).t().to(torch::kFloat).contiguous();
    table_t_grid = {grid_h, grid_w};
    table_t_source = table.data_ptr();
    table_t_version = version;
  }
  const int64_t n = grid_h * grid_w + 1, heads = num_heads, rows = table_t_cache.size(1);
  TORCH_CHECK(
      out.is_contiguous() && out.numel() == heads * n * n && out.scalar_type() == torch::kFloat,
      "RelPosBiasInto: a contiguous float (heads, n, n) output");
  const auto& index = Index(grid_h, grid_w);
  const float* tab = table_t_cache.data_ptr<float>();
  const int64_t* idx = index.data_ptr<int64_t>();
  float* dst = out.data_ptr<float>();
  // out[h][i][j] = table[index[i][j]][h]: index_select + permute of the reference, in one pass.
  at::parallel_for(0, heads * n, 16, [&](int64_t begin, int64_t end) {
    for (int64_t r = begin; r < end; ++r) {
      const float* t = tab + (r / n) * rows;
      const int64_t* ix = idx + (r % n) * n;
      float* o = dst + r * n;
      for (int64_t j = 0; j < n; ++j) o[j] = t[ix[j]];
    }
  });
}

torch::Tensor BeitAttention::forward(const torch::Tensor& x, int64_t grid_h, int64_t grid_w) {
  const int64_t b = x.size(0), n = x.size(1);
  const auto qkv_bias = torch::cat({q_bias, torch::zeros_like(v_bias), v_bias});
  auto t = torch::linear(x, qkv->weight, qkv_bias)
               .reshape({b, n, 3, num_heads, -1})
               .permute({2, 0, 3, 1, 4});
  auto q = t[0] * scale;
  auto k = t[1];
  auto v = t[2];
  auto attn = torch::matmul(q, k.transpose(-2, -1)) + RelPosBias(grid_h, grid_w);
  attn = attn.softmax(-1);
  auto out = torch::matmul(attn, v).transpose(1, 2).reshape({b, n, -1});
  return proj->forward(out);
}

BeitBlock::BeitBlock(const BeitConfig& c) {
  const int64_t e = c.embed_dim;
  gamma_1 = register_parameter("gamma_1", torch::empty({e}));
  gamma_2 = register_parameter("gamma_2", torch::empty({e}));
  norm1 = Add(*this, "norm1", std::make_shared<LayerNorm>(e, c.layer_norm_eps));
  attn = Add(*this, "attn", std::make_shared<BeitAttention>(c));
  norm2 = Add(*this, "norm2", std::make_shared<LayerNorm>(e, c.layer_norm_eps));
  mlp = AddHolder(*this, "mlp");
  fc1 = Add(*mlp, "fc1", std::make_shared<Linear>(e, c.mlp_hidden));
  fc2 = Add(*mlp, "fc2", std::make_shared<Linear>(c.mlp_hidden, e));
  fc1->onednn = fc2->onednn = c.onednn_gemm;
}

torch::Tensor BeitBlock::forward(const torch::Tensor& x, int64_t grid_h, int64_t grid_w) {
  if (attn->onednn && OneDnnApplies(x)) return FastForward(x, grid_h, grid_w);
  auto y = x + gamma_1 * attn->forward(norm1->forward(x), grid_h, grid_w);
  return y + gamma_2 * fc2->forward(torch::gelu(fc1->forward(norm2->forward(y))));
}

namespace {
// The calling thread's attention buffers ((heads, n, n) logits in float, for the bf16 path the
// probabilities in bfloat16, and the relative-position bias), kept between blocks and calls: at
// BEiT-L's 769 tokens one is 38 MB, above glibc's largest mmap threshold, so a fresh one per block
// would page-fault in.
torch::Tensor& AttentionBuffer(int slot, int64_t numel, torch::ScalarType dtype) {
  thread_local std::array<torch::Tensor, 3> buffers;
  auto& b = buffers.at(static_cast<size_t>(slot));
  if (!b.defined() || b.numel() < numel || b.scalar_type() != dtype)
    b = torch::empty({numel}, torch::TensorOptions().dtype(dtype));
  return b;
}
}  // namespace

torch::Tensor BeitBlock::FastForward(const torch::Tensor& x_in, int64_t grid_h, int64_t grid_w) {
  const int64_t b = x_in.size(0), n = x_in.size(1), e = x_in.size(2);
  const int64_t h = attn->num_heads, d = attn->head_dim;
  const auto dt = gemm_dtype;
  const auto f32 = x_in.options().dtype(torch::kFloat);
  const auto low = x_in.options().dtype(dt);
  const auto x = x_in.contiguous().view({b * n, e});

  // qkv = LN1(x) [Wq | Wk | Wv]^T + [q_bias | 0 | v_bias], stored in the GEMM dtype.
  const auto ln1 = norm1->forward(x).to(dt);
  const auto qkv_out = torch::empty({b * n, 3 * e}, low);
  MatmulEpilogue qkv_epi;
  qkv_epi.bias = torch::cat({attn->q_bias, torch::zeros_like(attn->v_bias), attn->v_bias});
  OneDnnMatmul(ln1, qkv_cast.Get(attn->qkv->weight, dt).t(), qkv_out, qkv_epi);

  // Per image and head: softmax(scale q k^T + bias) v, heads written side by side into (n, E).
  // The relative-position bias (h, n, n), gathered per call into a reused buffer (cached per
  // block it would hold 24 x 38 MB at 384x512).
  const auto rel_bias =
      AttentionBuffer(2, h * n * n, torch::kFloat).narrow(0, 0, h * n * n).view({h, n, n});
  attn->RelPosBiasInto(grid_h, grid_w, rel_bias);
  const auto heads_out = torch::empty({b * n, e}, low);
  auto logits =
      AttentionBuffer(0, h * n * n, torch::kFloat).narrow(0, 0, h * n * n).view({h, n, n});
  torch::Tensor probs = logits;
  if (dt != torch::kFloat)
    probs = AttentionBuffer(1, h * n * n, dt).narrow(0, 0, h * n * n).view({h, n, n});
  const auto parts = qkv_out.view({b, n, 3, h, d});
  const auto heads = heads_out.view({b, n, h, d});
  MatmulEpilogue logit_epi;
  logit_epi.alpha = attn->scale;
  logit_epi.add = rel_bias;
  for (int64_t i = 0; i < b; ++i) {
    const auto q = parts[i].select(1, 0).permute({1, 0, 2});   // (h, n, d)
    const auto kt = parts[i].select(1, 1).permute({1, 2, 0});  // (h, d, n)
    const auto v = parts[i].select(1, 2).permute({1, 0, 2});   // (h, n, d)
    OneDnnMatmul(q, kt, logits, logit_epi);
    OneDnnSoftmax(logits, probs);  // in place (float) or into the bf16 buffer
    OneDnnMatmul(probs, v, heads[i].permute({1, 0, 2}));
  }

  // y = x + gamma_1 * (heads Wp^T + bp).
  const auto y = torch::empty({b * n, e}, f32);
  MatmulEpilogue proj_epi;
  proj_epi.bias = attn->proj->bias;
  proj_epi.column_scale = gamma_1;
  proj_epi.add = x;
  OneDnnMatmul(heads_out, proj_cast.Get(attn->proj->weight, dt).t(), y, proj_epi);

  // out = y + gamma_2 * fc2(gelu(fc1(LN2(y)))).
  const auto ln2 = norm2->forward(y).to(dt);
  const auto hidden = torch::empty({b * n, fc1->weight.size(0)}, low);
  MatmulEpilogue fc1_epi;
  fc1_epi.bias = fc1->bias;
  fc1_epi.gelu = true;
  OneDnnMatmul(ln2, fc1_cast.Get(fc1->weight, dt).t(), hidden, fc1_epi);
  const auto out = torch::empty({b * n, e}, f32);
  MatmulEpilogue fc2_epi;
  fc2_epi.bias = fc2->bias;
  fc2_epi.column_scale = gamma_2;
  fc2_epi.add = y;
  OneDnnMatmul(hidden, fc2_cast.Get(fc2->weight, dt).t(), out, fc2_epi);
  return out.view({b, n, e});
}

Beit::Beit(const BeitConfig& c) : config(c) {
  cls_token = register_parameter("cls_token", torch::empty({1, 1, c.embed_dim}));
  auto patch_embed = AddHolder(*this, "patch_embed");
  patch_proj = Add(*patch_embed, "proj",
                   std::make_shared<Conv>(c.in_chans, c.embed_dim, c.patch_size, c.patch_size));
  auto blocks_holder = AddHolder(*this, "blocks");
  for (int i = 0; i < c.depth; ++i) {
    blocks.push_back(Add(*blocks_holder, std::to_string(i), std::make_shared<BeitBlock>(c)));
  }
}

std::array<torch::Tensor, 4> Beit::forward(const torch::Tensor& x) {
  // MiDaS: the window is the input size // 16 (patch size), whatever the pretrain size.
  const int64_t grid_h = x.size(2) / config.patch_size, grid_w = x.size(3) / config.patch_size;
  auto t = patch_proj->forward(x).flatten(2).transpose(1, 2);
  t = torch::cat({cls_token.expand({t.size(0), -1, -1}), t}, 1);
  std::array<torch::Tensor, 4> hooked;
  const int last = *std::max_element(config.hooks.begin(), config.hooks.end());
  for (int i = 0; i <= last; ++i) {
    t = blocks[i]->forward(t, grid_h, grid_w);
    for (int k = 0; k < 4; ++k) {
      if (config.hooks[k] == i) hooked[k] = t;
    }
  }
  return hooked;
}

// ---- DPT
// ------------------------------------------------------------------------------------------

Reassemble::Reassemble(int stage_, int64_t vit_features, int64_t features, bool onednn_gemm)
    : stage(stage_) {
  auto readout_holder = AddHolder(*this, "0");
  auto project_holder = AddHolder(*readout_holder, "project");
  readout = Add(*project_holder, "0", std::make_shared<Linear>(2 * vit_features, vit_features));
  readout->onednn = onednn_gemm;
  project = Add(*this, "3", std::make_shared<Conv>(vit_features, features, 1));
  if (stage == 1) up = Add(*this, "4", std::make_shared<ConvTranspose>(features, features, 4, 4));
  if (stage == 2) up = Add(*this, "4", std::make_shared<ConvTranspose>(features, features, 2, 2));
  if (stage == 4) down = Add(*this, "4", std::make_shared<Conv>(features, features, 3, 2, 1));
}

torch::Tensor Reassemble::forward(const torch::Tensor& tokens, int64_t grid_h,
                                  int64_t grid_w) const {
  // ProjectReadout: cat(patch tokens, cls token expanded) -> Linear(2E, E) -> exact GELU.
  const auto patches = tokens.slice(1, 1);
  const auto cls = tokens.select(1, 0).unsqueeze(1).expand_as(patches);
  auto y = torch::gelu(readout->forward(torch::cat({patches, cls}, -1)));  // (B, h*w, E)
  // Token rows are an NHWC image already: a channels-last (B, E, h, w) view, no copy. The decoder
  // and the metric head then run channels-last (oneDNN's convolutions without the NCHW <->
  // blocked reorders of every activation; LibTorch's element-wise ops keep the format).
  y = y.view({y.size(0), grid_h, grid_w, y.size(2)}).permute({0, 3, 1, 2});
  y = project->forward(y);
  // (LibTorch's transposed convolution returns NCHW: back to channels-last, one copy.)
  if (up) y = up->forward(y).contiguous(torch::MemoryFormat::ChannelsLast);
  if (down) y = down->forward(y);
  return y;
}

ResidualConvUnit::ResidualConvUnit(int64_t features) {
  conv1 = Add(*this, "conv1", std::make_shared<Conv>(features, features, 3, 1, 1));
  conv2 = Add(*this, "conv2", std::make_shared<Conv>(features, features, 3, 1, 1));
}
torch::Tensor ResidualConvUnit::forward(const torch::Tensor& x) const {
  auto out = conv1->forward(torch::relu(x));
  out = conv2->forward(torch::relu(out));
  return out + x;
}

FusionBlock::FusionBlock(int64_t features) {
  out_conv = Add(*this, "out_conv", std::make_shared<Conv>(features, features, 1));
  rcu1 = Add(*this, "resConfUnit1", std::make_shared<ResidualConvUnit>(features));
  rcu2 = Add(*this, "resConfUnit2", std::make_shared<ResidualConvUnit>(features));
}
torch::Tensor FusionBlock::forward(const torch::Tensor& x0, const std::optional<torch::Tensor>& x1,
                                   const std::optional<std::array<int64_t, 2>>& size) const {
  auto out = x0;
  if (x1) out = out + rcu1->forward(*x1);
  out = rcu2->forward(out);
  // With align_corners=True the scale_factor 2 path only fixes the output size (floor(2 * in)).
  const std::vector<int64_t> target = size ? std::vector<int64_t>{(*size)[0], (*size)[1]}
                                           : std::vector<int64_t>{2 * out.size(2), 2 * out.size(3)};
  out = Bilinear(out, target, true);
  return out_conv->forward(out);
}

Dpt::Dpt(const BeitConfig& bc, const DptConfig& dc)
    : beit_config(bc), non_negative(dc.non_negative) {
  auto pretrained = AddHolder(*this, "pretrained");
  beit = Add(*pretrained, "model", std::make_shared<Beit>(bc));
  for (int i = 0; i < 4; ++i) {
    reassemble[i] = Add(*pretrained, "act_postprocess" + std::to_string(i + 1),
                        std::make_shared<Reassemble>(i + 1, bc.embed_dim, dc.reassemble_features[i],
                                                     bc.onednn_gemm));
  }
  auto scratch = AddHolder(*this, "scratch");
  for (int i = 0; i < 4; ++i) {
    layer_rn[i] =
        Add(*scratch, "layer" + std::to_string(i + 1) + "_rn",
            std::make_shared<Conv>(dc.reassemble_features[i], dc.features, 3, 1, 1, false));
  }
  for (int i = 0; i < 4; ++i) {
    refinenet[i] = Add(*scratch, "refinenet" + std::to_string(i + 1),
                       std::make_shared<FusionBlock>(dc.features));
  }
  auto output_conv = AddHolder(*scratch, "output_conv");
  head0 = Add(*output_conv, "0", std::make_shared<Conv>(dc.features, dc.features / 2, 3, 1, 1));
  head2 =
      Add(*output_conv, "2", std::make_shared<Conv>(dc.features / 2, dc.head_features_2, 3, 1, 1));
  head4 = Add(*output_conv, "4", std::make_shared<Conv>(dc.head_features_2, 1, 1));
}

DptOutputs Dpt::forward(const torch::Tensor& x, Trace* trace) {
  const int64_t grid_h = x.size(2) / beit_config.patch_size,
                grid_w = x.size(3) / beit_config.patch_size;
  const auto tokens = beit->forward(x);
  std::array<torch::Tensor, 4> rn;
  for (int i = 0; i < 4; ++i) {
    char name[32];
    std::snprintf(name, sizeof(name), "beit_tokens_block%02d", beit_config.hooks[i]);
    Record(trace, name, tokens[i]);
    const auto layer = reassemble[i]->forward(tokens[i], grid_h, grid_w);
    Record(trace, "reassembled_" + std::to_string(i + 1), layer);
    rn[i] = layer_rn[i]->forward(layer);
    Record(trace, "layer" + std::to_string(i + 1) + "_rn", rn[i]);
  }
  auto size_of = [](const torch::Tensor& t) {
    return std::array<int64_t, 2>{t.size(2), t.size(3)};
  };
  DptOutputs out;
  out.l4_rn = rn[3];
  const auto path4 = refinenet[3]->forward(rn[3], std::nullopt, size_of(rn[2]));
  const auto path3 = refinenet[2]->forward(path4, rn[2], size_of(rn[1]));
  const auto path2 = refinenet[1]->forward(path3, rn[1], size_of(rn[0]));
  const auto path1 = refinenet[0]->forward(path2, rn[0], std::nullopt);
  out.r = {path4, path3, path2, path1};
  for (int i = 0; i < 4; ++i) Record(trace, "refinenet" + std::to_string(4 - i), out.r[i]);
  auto h = head0->forward(path1);
  h = Bilinear(h, {2 * h.size(2), 2 * h.size(3)}, true);
  out.out_conv = torch::relu(head2->forward(h));
  Record(trace, "head_out_conv", out.out_conv);
  auto depth = head4->forward(out.out_conv);
  if (non_negative) depth = torch::relu(depth);
  out.rel_depth = depth.squeeze(1);
  Record(trace, "rel_depth", out.rel_depth);
  return out;
}

}  // namespace bodyslam::zoe
