// ZoeDepth's metric head: seed bin regressor, projectors, attractors, conditional log-binomial,
// and ZoeD_NK's transformer router.
#include <cmath>

#include "bodyslam/models/zoe/layers.h"

namespace bodyslam::zoe {

namespace F = torch::nn::functional;

Mlp1x1::Mlp1x1(int64_t in, int64_t hidden, int64_t out) {
  auto net = Add(*this, "_net", std::make_shared<Holder>());
  c0 = Add(*net, "0", std::make_shared<Conv>(in, hidden, 1));
  c2 = Add(*net, "2", std::make_shared<Conv>(hidden, out, 1));
}
torch::Tensor Mlp1x1::forward(const torch::Tensor& x) const {
  return c2->forward(torch::relu(c0->forward(x)));
}

// ---- seed bins ------------------------------------------------------------------------------

SeedBinRegressor::SeedBinRegressor(int64_t in, int64_t n_bins, int64_t mlp_dim, bool normed_,
                                   double min_d, double max_d)
    : Mlp1x1(in, mlp_dim, n_bins), normed(normed_), min_depth(min_d), max_depth(max_d) {}

std::pair<torch::Tensor, torch::Tensor> SeedBinRegressor::forward(const torch::Tensor& x) const {
  if (!normed) {  // SeedBinRegressorUnnormed: softplus centres
    auto centers = torch::softplus(Net(x));
    return {centers, centers};
  }
  // SeedBinRegressor: ReLU widths + 1e-3, normalised, scaled to the depth range, edges by cumsum.
  constexpr double kEps = 1e-3;
  auto b = torch::relu(Net(x)) + kEps;
  auto widths_normed = b / b.sum(1, true);
  auto widths = (max_depth - min_depth) * widths_normed;
  widths =
      F::pad(widths, F::PadFuncOptions({0, 0, 0, 0, 1, 0}).mode(torch::kConstant).value(min_depth));
  auto edges = torch::cumsum(widths, 1);
  const int64_t n = edges.size(1);
  auto centers = 0.5 * (edges.slice(1, 0, n - 1) + edges.slice(1, 1, n));
  return {widths_normed, centers};
}

// ---- attractors -----------------------------------------------------------------------------

Attractor::Attractor(int64_t in, int64_t n_attractors_, int64_t mlp_dim, bool normed_,
                     const MetricHeadConfig& c, double min_d, double max_d)
    : Mlp1x1(in, mlp_dim, normed_ ? 2 * n_attractors_ : n_attractors_),
      n_attractors(n_attractors_),
      normed(normed_),
      memory_efficient(c.memory_efficient),
      kind_mean(c.attractor_kind == AttractorKind::kMean),
      type_inv(c.attractor_type == AttractorType::kInv),
      alpha(c.attractor_alpha),
      gamma(c.attractor_gamma),
      min_depth(min_d),
      max_depth(max_d) {
  // The normed layer predicts two values per attractor (a linear-norm pair, of which only the
  // first is used), hence 2 * n_attractors outputs.
}

std::pair<torch::Tensor, torch::Tensor> Attractor::forward(
    const torch::Tensor& x_in, const torch::Tensor& b_prev_in,
    const torch::Tensor& prev_b_embedding) const {
  auto x = x_in + BilinearAc(prev_b_embedding, x_in.size(2), x_in.size(3));
  auto a = Net(x);
  torch::Tensor points;  // (n, n_attractors, h, w)
  if (normed) {
    constexpr double kEps = 1e-3;
    a = torch::relu(a) + kEps;
    // As the official code: the normalised pair is computed and discarded; A[:, :, 0] is used.
    points = a.view({a.size(0), n_attractors, 2, a.size(2), a.size(3)}).select(2, 0);
  } else {
    points = torch::softplus(a);
  }
  const int64_t h = points.size(2), w = points.size(3);
  const auto b_centers = BilinearAc(b_prev_in, h, w);
  auto dist = [&](const torch::Tensor& dx) {
    if (type_inv) return dx.div(1 + alpha * dx.pow(gamma));
    return torch::exp(-alpha * torch::abs(dx).pow(gamma)) * dx;
  };
  torch::Tensor delta;
  if (!memory_efficient) {
    const auto d = dist(points.unsqueeze(2) - b_centers.unsqueeze(1));  // n, na, nbins, h, w
    delta = kind_mean ? d.mean(1) : d.sum(1);
  } else {
    delta = torch::zeros_like(b_centers);
    for (int64_t i = 0; i < n_attractors; ++i)
      delta += dist(points.select(1, i).unsqueeze(1) - b_centers);
    if (kind_mean) delta = delta / n_attractors;
  }
  auto b_new = b_centers + delta;
  if (!normed) return {b_new, b_new};
  auto centers = (max_depth - min_depth) * b_new + min_depth;
  centers = std::get<0>(torch::sort(centers, 1));
  centers = torch::clip(centers, min_depth, max_depth);
  return {b_new, centers};
}

// ---- conditional log-binomial ---------------------------------------------------------------

ConditionalLogBinomial::ConditionalLogBinomial(int64_t in, int64_t condition_dim,
                                               int64_t n_classes_, int64_t bottleneck_factor,
                                               double min_t, double max_t)
    : n_classes(n_classes_), min_temp(min_t), max_temp(max_t) {
  transform = Add(*this, "log_binomial_transform", std::make_shared<Holder>());
  k_idx = transform->register_buffer("k_idx",
                                     torch::arange(n_classes, torch::kLong).view({1, -1, 1, 1}));
  K_minus_1 = transform->register_buffer(
      "K_minus_1", torch::full({1, 1, 1, 1}, static_cast<float>(n_classes - 1)));
  auto mlp = Add(*this, "mlp", std::make_shared<Holder>());
  const int64_t bottleneck = (in + condition_dim) / bottleneck_factor;
  m0 = Add(*mlp, "0", std::make_shared<Conv>(in + condition_dim, bottleneck, 1));
  m2 = Add(*mlp, "2", std::make_shared<Conv>(bottleneck, 4, 1));
}

torch::Tensor ConditionalLogBinomial::forward(const torch::Tensor& x, const torch::Tensor& cond,
                                              Trace* trace) const {
  constexpr double kPEps = 1e-4;
  const auto xc = CatChannels(x, cond);  // in x's memory format (channels-last on the fast path)
  const auto pt = torch::softplus(m2->forward(torch::gelu(m0->forward(xc))));
  auto p = pt.slice(1, 0, 2) + kPEps;
  p = p.select(1, 0) / (p.select(1, 0) + p.select(1, 1));
  auto t = pt.slice(1, 2, 4) + kPEps;
  t = t.select(1, 0) / (t.select(1, 0) + t.select(1, 1));
  t = t.unsqueeze(1);
  t = (max_temp - min_temp) * t + min_temp;
  Record(trace, "clb_p", p);
  Record(trace, "clb_t", t);

  // LogBinomial.forward with ZoeDepth's Stirling log_binom (not lgamma), float32 like the original.
  constexpr double kClampEps = 1e-4, kBinomEps = 1e-7;
  auto px = p.unsqueeze(1);
  const auto one_minus = torch::clamp(1 - px, kClampEps, 1);
  px = torch::clamp(px, kClampEps, 1);
  const auto n = K_minus_1 + kBinomEps;
  const auto k = k_idx + kBinomEps;
  const auto log_binom =
      n * torch::log(n) - k * torch::log(k) - (n - k) * torch::log(n - k + kBinomEps);
  const auto y =
      log_binom + k_idx * torch::log(px) + (n_classes - 1 - k_idx) * torch::log(one_minus);
  return torch::softmax(y / t, 1);
}

// ---- router ---------------------------------------------------------------------------------

EncoderLayer::EncoderLayer(const RouterConfig& c) : num_heads(c.num_heads) {
  const int64_t e = c.embedding_dim;
  self_attn = Add(*this, "self_attn", std::make_shared<Holder>());
  in_proj_weight = self_attn->register_parameter("in_proj_weight", torch::empty({3 * e, e}));
  in_proj_bias = self_attn->register_parameter("in_proj_bias", torch::empty({3 * e}));
  out_proj = Add(*self_attn, "out_proj", std::make_shared<Linear>(e, e));
  linear1 = Add(*this, "linear1", std::make_shared<Linear>(e, c.dim_feedforward));
  linear2 = Add(*this, "linear2", std::make_shared<Linear>(c.dim_feedforward, e));
  norm1 = Add(*this, "norm1", std::make_shared<LayerNorm>(e, c.layer_norm_eps));
  norm2 = Add(*this, "norm2", std::make_shared<LayerNorm>(e, c.layer_norm_eps));
}

torch::Tensor EncoderLayer::forward(const torch::Tensor& x) const {
  // nn.TransformerEncoderLayer, post-norm, eval (no dropout): x = norm1(x + SA(x)); x = norm2(x +
  // FF(x)).
  const int64_t s = x.size(0), n = x.size(1), e = x.size(2);
  const int64_t hd = e / num_heads;
  auto qkv = torch::linear(x, in_proj_weight, in_proj_bias).chunk(3, -1);
  // (S, N, E) -> (N*heads, S, hd) as nn.MultiheadAttention does.
  auto heads = [&](const torch::Tensor& t) {
    return t.contiguous().view({s, n * num_heads, hd}).transpose(0, 1);
  };
  auto q = heads(qkv[0]) * std::pow(static_cast<double>(hd), -0.5);
  auto k = heads(qkv[1]);
  auto v = heads(qkv[2]);
  auto attn = torch::softmax(torch::bmm(q, k.transpose(1, 2)), -1);
  auto o = torch::bmm(attn, v).transpose(0, 1).contiguous().view({s, n, e});
  o = out_proj->forward(o);
  auto y = norm1->forward(x + o);
  auto ff = linear2->forward(torch::relu(linear1->forward(y)));
  return norm2->forward(y + ff);
}

PatchTransformer::PatchTransformer(int64_t in_channels, const RouterConfig& c) {
  auto encoder = Add(*this, "transformer_encoder", std::make_shared<Holder>());
  auto layers_holder = Add(*encoder, "layers", std::make_shared<Holder>());
  for (int i = 0; i < c.num_layers; ++i) {
    layers.push_back(Add(*layers_holder, std::to_string(i), std::make_shared<EncoderLayer>(c)));
  }
  embedding =
      Add(*this, "embedding_convPxP",
          std::make_shared<Conv>(in_channels, c.embedding_dim, c.patch_size, c.patch_size, 0));
}

torch::Tensor PatchTransformer::forward(const torch::Tensor& x) const {
  auto emb = embedding->forward(x).flatten(2);   // n, E, s
  emb = F::pad(emb, F::PadFuncOptions({1, 0}));  // zero class token first
  emb = emb.permute({2, 0, 1});                  // S, N, E
  const int64_t s = emb.size(0), n = emb.size(1), e = emb.size(2);
  // positional_encoding_1d: cat(sin(pos * div), cos(pos * div)), float32 as the original.
  const auto opts = torch::TensorOptions().dtype(torch::kFloat).device(x.device());
  const auto position = torch::arange(0, s, opts).unsqueeze(1);
  const auto index = torch::arange(0, e, 2, opts).unsqueeze(0);
  const auto div = torch::exp(index * (-torch::log(torch::tensor(10000.0f, opts)) / e));
  auto pe = position * div;
  pe = torch::cat({torch::sin(pe), torch::cos(pe)}, 1).unsqueeze(1).repeat({1, n, 1});
  auto out = emb + pe;
  for (const auto& layer : layers) out = layer->forward(out);
  return out;
}

}  // namespace bodyslam::zoe
