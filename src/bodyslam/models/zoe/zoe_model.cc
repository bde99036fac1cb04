// The assembled ZoeDepth model: construction with the official names, forward, infer, loading.
#include "bodyslam/models/zoe/zoe_model.h"

#include <set>

#include "bodyslam/core/error.h"
#include "bodyslam/models/zoe/layers.h"
#include "bodyslam/models/zoe/onednn_matmul.h"

namespace bodyslam::zoe {

namespace F = torch::nn::functional;

namespace {
bool StartsWith(const std::string& s, const std::string& p) { return s.rfind(p, 0) == 0; }
bool EndsWith(const std::string& s, const std::string& p) {
  return s.size() >= p.size() && s.compare(s.size() - p.size(), p.size(), p) == 0;
}
std::string ShapeText(at::IntArrayRef sizes) {
  std::string out = "[";
  for (size_t i = 0; i < sizes.size(); ++i) out += (i ? "," : "") + std::to_string(sizes[i]);
  return out + "]";
}
}  // namespace

bool IsIgnoredKey(const std::string& key) {
  const std::string beit = "core.core.pretrained.model.";
  if (!StartsWith(key, beit)) return false;
  return EndsWith(key, ".attn.relative_position_index") || StartsWith(key, beit + "fc_norm.") ||
         StartsWith(key, beit + "head.");
}

Variant DetectVariant(const checkpoint::NamedTensors& state, const std::string& source) {
  const torch::Tensor* last_attractor = nullptr;
  bool backbone = false, router = false;
  for (const auto& [key, t] : state) {
    backbone = backbone || key == "core.core.pretrained.model.patch_embed.proj.weight";
    router = router || StartsWith(key, "patch_transformer.");
    if (key == "attractors.3._net.2.weight") last_attractor = &t;
  }
  if (!backbone) {
    throw Error(Str(source,
                    ": not a ZoeDepth state dict (no core.core.pretrained.model.* BEiT "
                    "backbone; ",
                    state.size(), " entries",
                    state.empty() ? "" : ", the first is '" + state.front().first + "'", ")"));
  }
  if (router) return Variant::kNK;
  if (!last_attractor || last_attractor->dim() != 4) {
    throw Error(Str(source,
                    ": ZoeDepth state dict without attractors.3._net.2.weight (the metric "
                    "head is missing or not ZoeD_N/K/NK's)"));
  }
  // The last level has one attractor in the official models: 1 output (softplus) or 2 (normed).
  const int64_t out = last_attractor->size(0);
  if (out == 1) return Variant::kN;
  if (out == 2) return Variant::kK;
  throw Error(Str(source, ": cannot tell ZoeD_N from ZoeD_K: the last attractor layer has ", out,
                  " outputs (1 or 2 in the official models)"));
}

ZoeDepthImpl::ZoeDepthImpl(const ZoeConfig& config) : config_(config) {
  config_.Check();
  const auto& hc = config_.head;
  const bool normed = hc.bin_centers_type == BinCenters::kNormed;
  const int64_t btlnck = config_.dpt.features;          // MIDAS_SETTINGS[0]: layer4_rn channels
  const int64_t level_features = config_.dpt.features;  // r4..r1 channels
  const int64_t emb = hc.bin_embedding_dim;

  auto core = AddHolder(*this, "core");
  dpt_ = Add(*core, "core", std::make_shared<Dpt>(config_.beit, config_.dpt));
  conv2_ = Add(*this, "conv2", std::make_shared<Conv>(btlnck, btlnck, 1));
  if (hc.has_router) {
    router_ =
        Add(*this, "patch_transformer", std::make_shared<PatchTransformer>(btlnck, hc.router));
    auto mlp = AddHolder(*this, "mlp_classifier");
    classifier0_ = Add(
        *mlp, "0", std::make_shared<Linear>(hc.router.embedding_dim, hc.router.classifier_hidden));
    classifier2_ = Add(*mlp, "2",
                       std::make_shared<Linear>(hc.router.classifier_hidden,
                                                static_cast<int64_t>(hc.router.domains.size())));
  }
  // Keyed (ZoeD_NK: ModuleDict by head name) or plain (ZoeD_N/K) containers.
  std::shared_ptr<Holder> seeds = hc.has_router ? AddHolder(*this, "seed_bin_regressors") : nullptr;
  for (const auto& bins : hc.heads) {
    auto seed = std::make_shared<SeedBinRegressor>(btlnck, bins.n_bins, hc.seed_mlp_dim, normed,
                                                   bins.min_depth, bins.max_depth);
    heads_[bins.name].seed =
        seeds ? Add(*seeds, bins.name, seed) : Add(*this, "seed_bin_regressor", seed);
    heads_[bins.name].bins = bins;
  }
  seed_projector_ =
      Add(*this, "seed_projector", std::make_shared<Mlp1x1>(btlnck, hc.projector_mlp_dim, emb));
  auto projectors = AddHolder(*this, "projectors");
  for (int i = 0; i < 4; ++i) {
    projectors_.push_back(Add(*projectors, std::to_string(i),
                              std::make_shared<Mlp1x1>(level_features, hc.projector_mlp_dim, emb)));
  }
  auto attractors = AddHolder(*this, "attractors");
  for (const auto& bins : hc.heads) {
    auto parent = hc.has_router ? AddHolder(*attractors, bins.name) : attractors;
    for (int i = 0; i < 4; ++i) {
      heads_[bins.name].attractors.push_back(
          Add(*parent, std::to_string(i),
              std::make_shared<Attractor>(emb, hc.n_attractors[i], hc.attractor_mlp_dim, normed, hc,
                                          bins.min_depth, bins.max_depth)));
    }
  }
  const int64_t clb_in = config_.dpt.head_features_2 + (hc.use_rel_depth ? 1 : 0);
  std::shared_ptr<Holder> clbs =
      hc.has_router ? AddHolder(*this, "conditional_log_binomial") : nullptr;
  for (const auto& bins : hc.heads) {
    auto clb = std::make_shared<ConditionalLogBinomial>(
        clb_in, emb, bins.n_bins, hc.clb_bottleneck_factor, hc.min_temp, hc.max_temp);
    heads_[bins.name].clb =
        clbs ? Add(*clbs, bins.name, clb) : Add(*this, "conditional_log_binomial", clb);
  }
}

bool ZoeDepthImpl::Bf16Supported() { return OneDnnAvailable() && CpuHasAvx512Bf16(); }

void ZoeDepthImpl::SetPrecision(Precision precision) {
  if (precision == Precision::kBf16 && !Bf16Supported())
    throw Error("ZoeDepth: bf16 needs LibTorch with oneDNN and a CPU with AVX512-BF16");
  if (precision == Precision::kBf16 && !config_.beit.onednn_gemm)
    throw Error("ZoeDepth: bf16 runs on the oneDNN path (BeitConfig::onednn_gemm)");
  const auto dtype = precision == Precision::kBf16 ? torch::kBFloat16 : torch::kFloat;
  // The backbone and the DPT decoder (everything under core.core); the metric head stays float,
  // and so do the two transposed convolutions (layers.h).
  for (const auto& m : dpt_->modules(/*include_self=*/true)) {
    if (auto* block = m->as<BeitBlock>()) block->gemm_dtype = dtype;
    if (auto* linear = m->as<Linear>()) linear->compute_dtype = dtype;
    if (auto* conv = m->as<Conv>()) conv->compute_dtype = dtype;
  }
  precision_ = precision;
}

torch::Tensor ZoeDepthImpl::Prep(const torch::Tensor& x) const {
  const auto size =
      ResizeSize(config_.prep, static_cast<int>(x.size(2)), static_cast<int>(x.size(3)));
  auto y = BilinearAc(x, size[0], size[1]);
  const auto opts = torch::TensorOptions().dtype(y.dtype()).device(y.device());
  const auto mean =
      torch::tensor({config_.prep.mean[0], config_.prep.mean[1], config_.prep.mean[2]}).to(opts);
  const auto stdv =
      torch::tensor({config_.prep.std[0], config_.prep.std[1], config_.prep.std[2]}).to(opts);
  return (y - mean.view({1, 3, 1, 1})) / stdv.view({1, 3, 1, 1});
}

ZoeOutput ZoeDepthImpl::Forward(const torch::Tensor& x_in, Trace* trace) {
  TORCH_CHECK(x_in.dim() == 4 && x_in.size(1) == 3, "ZoeDepth expects (B, 3, H, W), got ",
              x_in.sizes());
  const auto& hc = config_.head;
  const bool normed = hc.bin_centers_type == BinCenters::kNormed;
  const auto x = Prep(x_in);
  Record(trace, "prep", x);
  const DptOutputs d = dpt_->forward(x, trace);
  const auto x0 = conv2_->forward(d.l4_rn);
  Record(trace, "conv2", x0);

  ZoeOutput out;
  out.rel_depth = d.rel_depth;
  if (router_) {
    const auto tokens = router_->forward(x0);
    Record(trace, "patch_transformer_out", tokens);
    out.domain_logits = classifier2_->forward(torch::relu(classifier0_->forward(tokens[0])));
    Record(trace, "domain_logits", out.domain_logits);
    const auto vote = torch::softmax(out.domain_logits.sum(0, true), -1);
    out.domain = hc.router.domains.at(vote.argmax(-1).item<int64_t>());
  }
  const Head& head = heads_.at(out.domain);

  auto [seed_first, seed_centers] = head.seed->forward(x0);
  Record(trace, "seed_bin_centers", seed_centers);
  if (normed) Record(trace, "seed_bin_widths_normed", seed_first);
  auto b_prev =
      normed ? (seed_centers - head.bins.min_depth) / (head.bins.max_depth - head.bins.min_depth)
             : seed_centers;
  auto prev_embedding = seed_projector_->forward(x0);
  Record(trace, "seed_projector", prev_embedding);
  torch::Tensor embedding, centers;
  for (int i = 0; i < 4; ++i) {
    embedding = projectors_[i]->forward(d.r[i]);
    Record(trace, "projector_" + std::to_string(i), embedding);
    auto [b, c] = head.attractors[i]->forward(embedding, b_prev, prev_embedding);
    Record(trace, "attractor_" + std::to_string(i) + "_centers", c);
    if (normed) Record(trace, "attractor_" + std::to_string(i) + "_b", b);
    b_prev = b;
    centers = c;
    prev_embedding = embedding;
  }

  auto last = d.out_conv;
  const int64_t h = last.size(2), w = last.size(3);
  if (hc.use_rel_depth) {
    auto rel = d.rel_depth;
    if (hc.inverse_midas) {
      rel = 1.0 / (rel + 1e-6);
      rel = (rel - rel.min()) / (rel.max() - rel.min());
    }
    last = CatChannels(last, BilinearAc(rel.unsqueeze(1), h, w));  // in last's memory format
  }
  embedding = BilinearAc(embedding, h, w);
  const auto probs = head.clb->forward(last, embedding, trace);
  centers = BilinearAc(centers, probs.size(2), probs.size(3));
  out.metric_depth = torch::sum(probs * centers, 1, true);
  Record(trace, "metric_depth", out.metric_depth);
  return out;
}

torch::Tensor ZoeDepthImpl::Infer(const torch::Tensor& x, bool with_flip_aug, bool pad_input,
                                  std::vector<std::string>* domains) {
  auto pass = [&](const torch::Tensor& in) {
    InferConfig ic = config_.infer;
    ic.pad_input = pad_input;
    const auto pad = InferPadding(ic, static_cast<int>(in.size(2)), static_cast<int>(in.size(3)));
    auto padded = in;
    if (pad_input && (pad[0] > 0 || pad[1] > 0)) {
      // F.pad(x, [pad_w, pad_w, pad_h, pad_h], mode="reflect").
      padded =
          F::pad(in, F::PadFuncOptions({pad[1], pad[1], pad[0], pad[0]}).mode(torch::kReflect));
    }
    const ZoeOutput o = Forward(padded);
    if (domains) domains->push_back(o.domain);
    auto depth = o.metric_depth;
    if (depth.size(2) != padded.size(2) || depth.size(3) != padded.size(3)) {
      depth = F::interpolate(depth, F::InterpolateFuncOptions()
                                        .size(std::vector<int64_t>{padded.size(2), padded.size(3)})
                                        .mode(torch::kBicubic)
                                        .align_corners(false));
    }
    if (pad_input && pad[0] > 0) depth = depth.slice(2, pad[0], depth.size(2) - pad[0]);
    if (pad_input && pad[1] > 0) depth = depth.slice(3, pad[1], depth.size(3) - pad[1]);
    return depth;
  };
  const auto out = pass(x);
  if (!with_flip_aug) return out;
  const auto out_flip = pass(torch::flip(x, {3}));
  return (out + torch::flip(out_flip, {3})) / 2;
}

void ZoeDepthImpl::LoadStateDict(const checkpoint::NamedTensors& state, const std::string& source) {
  Load(state, source, /*adopt=*/false);
}

void ZoeDepthImpl::TakeStateDict(checkpoint::NamedTensors&& state, const std::string& source) {
  const checkpoint::NamedTensors taken = std::move(state);
  Load(taken, source, /*adopt=*/true);
}

void ZoeDepthImpl::LoadCheckpoint(const std::filesystem::path& pt_file) {
  // The state dict read here is used by nothing else, so its tensors become the parameters (no
  // second copy of the weights: the model's own, never-touched allocations are released).
  Load(checkpoint::ReadStateDict(pt_file, "model"), pt_file.string(), /*adopt=*/true);
}

void ZoeDepthImpl::Load(const checkpoint::NamedTensors& state, const std::string& source,
                        bool adopt) {
  std::map<std::string, torch::Tensor> targets;
  for (const auto& item : named_parameters(true)) targets[item.key()] = item.value();
  for (const auto& item : named_buffers(true)) targets[item.key()] = item.value();
  std::vector<std::string> unexpected, mismatched, missing;
  std::set<std::string> seen;
  for (const auto& [key, t] : state) {
    const auto it = targets.find(key);
    if (it == targets.end()) {
      if (!IsIgnoredKey(key)) unexpected.push_back(key);
      continue;
    }
    seen.insert(key);
    if (it->second.sizes() != t.sizes() || it->second.scalar_type() != t.scalar_type()) {
      mismatched.push_back(Str(key, " (checkpoint ", ShapeText(t.sizes()), " ", t.scalar_type(),
                               ", model ", ShapeText(it->second.sizes()), " ",
                               it->second.scalar_type(), ")"));
    }
  }
  for (const auto& [key, t] : targets) {
    if (!seen.count(key)) missing.push_back(key);
  }
  if (!unexpected.empty() || !mismatched.empty() || !missing.empty()) {
    auto list = [](const std::vector<std::string>& keys) {
      std::string out;
      const size_t shown = std::min<size_t>(keys.size(), 8);
      for (size_t i = 0; i < shown; ++i) out += "\n    " + keys[i];
      if (keys.size() > shown) out += Str("\n    ... and ", keys.size() - shown, " more");
      return out;
    };
    std::string msg = Str(source, ": state dict does not fit the ", VariantName(config_.variant),
                          " model built from the config");
    if (!missing.empty()) msg += Str("\n  ", missing.size(), " missing:", list(missing));
    if (!unexpected.empty())
      msg += Str("\n  ", unexpected.size(), " unexpected:", list(unexpected));
    if (!mismatched.empty())
      msg += Str("\n  ", mismatched.size(), " with the wrong shape or dtype:", list(mismatched));
    throw Error(msg);
  }
  torch::NoGradGuard no_grad;
  for (const auto& [key, t] : state) {
    const auto it = targets.find(key);
    if (it == targets.end()) continue;
    auto& target = it->second;
    // A tensor that is the whole of its own storage is taken over: set_data swaps the storage
    // under the registered tensor (every holder of it sees the new values). Views into a larger
    // storage are copied, so they do not keep that storage alive.
    const bool whole_storage = t.is_contiguous() && t.storage_offset() == 0 &&
                               t.storage().nbytes() == t.numel() * t.element_size();
    if (adopt && whole_storage && target.device() == t.device()) {
      target.set_data(t);
    } else {
      target.copy_(t);
    }
  }
}

std::vector<std::pair<std::string, std::vector<int64_t>>> ZoeDepthImpl::ExpectedKeys() const {
  std::vector<std::pair<std::string, std::vector<int64_t>>> out;
  for (const auto& item : named_parameters(true))
    out.emplace_back(item.key(), item.value().sizes().vec());
  for (const auto& item : named_buffers(true))
    out.emplace_back(item.key(), item.value().sizes().vec());
  return out;
}

void ZoeDepthImpl::RandomizeParameters(uint64_t seed) {
  torch::NoGradGuard no_grad;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(seed);
  for (auto& item : named_parameters(true)) {
    const std::string& name = item.key();
    auto& p = item.value();
    torch::Tensor v;
    const auto opts = torch::TensorOptions().dtype(p.dtype());
    if (EndsWith(name, "gamma_1") || EndsWith(name, "gamma_2")) {
      v = torch::empty(p.sizes(), opts).uniform_(0.1, 0.5, gen);
    } else if (EndsWith(name, "relative_position_bias_table")) {
      v = torch::empty(p.sizes(), opts).normal_(0, 1, gen);
    } else if (p.dim() >= 2) {
      v = torch::empty(p.sizes(), opts).normal_(0, 1, gen) /
          std::sqrt(static_cast<double>(p.numel() / p.size(0)));
    } else if (name.find("norm") != std::string::npos && EndsWith(name, "weight")) {
      v = 1 + 0.1 * torch::empty(p.sizes(), opts).normal_(0, 1, gen);
    } else {
      v = 0.1 * torch::empty(p.sizes(), opts).normal_(0, 1, gen);
    }
    p.copy_(v);
  }
}

}  // namespace bodyslam::zoe
