#include "bodyslam/models/zoe/zoe_config.h"

#include <cmath>
#include <fstream>
#include <nlohmann/json.hpp>

#include "bodyslam/core/error.h"

namespace bodyslam::zoe {

std::string VariantName(Variant v) {
  switch (v) {
    case Variant::kN:
      return "ZoeD_N";
    case Variant::kK:
      return "ZoeD_K";
    case Variant::kNK:
      return "ZoeD_NK";
  }
  return "?";
}

ZoeConfig ZoeConfig::Official(Variant variant) {
  ZoeConfig c;
  c.variant = variant;
  switch (variant) {
    case Variant::kN:
      c.prep.net_hw = {384, 512};
      c.head.heads = {BinConfig{"", 64, 1e-3, 10.0}};
      break;
    case Variant::kK:
      c.prep.net_hw = {384, 768};
      c.head.bin_centers_type = BinCenters::kNormed;
      c.head.heads = {BinConfig{"", 64, 1e-3, 80.0}};
      break;
    case Variant::kNK:
      c.prep.net_hw = {384, 512};
      c.head.heads = {BinConfig{"nyu", 64, 1e-3, 10.0}, BinConfig{"kitti", 64, 1e-3, 80.0}};
      // ZoeDepthNK derives the MLP widths from bin_embedding_dim and passes n_attractors[i] as
      // the layers' n_bins, leaving 16 attractors at every level.
      c.head.seed_mlp_dim = c.head.bin_embedding_dim / 2;
      c.head.projector_mlp_dim = c.head.bin_embedding_dim / 2;
      c.head.attractor_mlp_dim = c.head.bin_embedding_dim;
      c.head.n_attractors = {16, 16, 16, 16};
      c.head.memory_efficient = true;
      c.head.clb_bottleneck_factor = 4;
      c.head.use_rel_depth = false;
      c.head.has_router = true;
      break;
  }
  return c;
}

void ZoeConfig::Check() const {
  CheckOption(beit.embed_dim % beit.num_heads == 0, "beit.embed_dim",
              "must be a multiple of beit.num_heads");
  for (int h : beit.hooks)
    CheckOption(h >= 0 && h < beit.depth, "beit.hooks", "must index blocks of beit.depth");
  CheckOption(prep.ensure_multiple_of > 0, "prep.ensure_multiple_of", "must be positive");
  CheckOption(head.n_attractors.size() == 4, "metric_head.n_attractors",
              "needs one entry per decoder level (4)");
  CheckOption(!head.heads.empty(), "metric_head.heads", "needs at least one head");
  CheckOption(head.has_router == (head.heads.size() > 1), "metric_head.heads",
              "several heads need the router (and only they)");
  if (head.has_router) {
    for (const auto& d : head.router.domains) {
      bool found = false;
      for (const auto& h : head.heads) found = found || h.name == d;
      CheckOption(found, "metric_head.router.domains", "names a head that does not exist: " + d);
    }
  }
}

namespace {

using nlohmann::json;

// A field of the fixture json with a message naming the file and the path when absent.
class Reader {
 public:
  Reader(std::string file, const json& root) : file_(std::move(file)), root_(root) {}
  const json& At(const std::string& path) const {
    const json* node = &root_;
    size_t start = 0;
    while (start <= path.size()) {
      const size_t dot = path.find('.', start);
      const std::string key =
          path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
      if (!node->is_object() || !node->contains(key)) {
        throw Error(Str(file_, ": missing field '", path, "'"));
      }
      node = &(*node)[key];
      if (dot == std::string::npos) break;
      start = dot + 1;
    }
    return *node;
  }
  bool Has(const std::string& path) const {
    try {
      At(path);
      return true;
    } catch (const Error&) {
      return false;
    }
  }
  template <typename T>
  T Get(const std::string& path) const {
    try {
      return At(path).get<T>();
    } catch (const json::exception& e) {
      throw Error(Str(file_, ": field '", path, "' has the wrong type (", e.what(), ")"));
    }
  }
  // A string mode read by the names of its table; an Error naming the file, the field and the
  // allowed names otherwise.
  template <typename E, size_t N>
  E Mode(const std::string& path, const EnumName<E> (&names)[N]) const {
    try {
      return ValueOf(Get<std::string>(path), names, path.c_str());
    } catch (const ConfigError& e) {
      throw Error(Str(file_, ": ", e.what()));
    }
  }

 private:
  std::string file_;
  const json& root_;
};

template <size_t N>
std::array<int, N> IntArray(const Reader& r, const std::string& path) {
  const auto v = r.Get<std::vector<int>>(path);
  if (v.size() != N) throw Error(Str("field '", path, "' needs ", N, " entries"));
  std::array<int, N> out{};
  for (size_t i = 0; i < N; ++i) out[i] = v[i];
  return out;
}

}  // namespace

ZoeConfig ZoeConfigFromFixtureJson(const std::filesystem::path& config_json) {
  const std::string file = config_json.string();
  std::ifstream in(config_json);
  if (!in) throw Error(Str(file, ": cannot open"));
  json root;
  try {
    in >> root;
  } catch (const json::exception& e) {
    throw Error(Str(file, ": not valid json (", e.what(), ")"));
  }
  const Reader r(file, root);
  const std::string variant = r.Get<std::string>("variant");
  ZoeConfig c;
  if (variant == "ZoeD_N")
    c.variant = Variant::kN;
  else if (variant == "ZoeD_K")
    c.variant = Variant::kK;
  else if (variant == "ZoeD_NK")
    c.variant = Variant::kNK;
  else
    throw Error(Str(file, ": unknown variant '", variant, "'"));

  c.beit.patch_size = r.Get<int>("beit.patch_size");
  c.beit.in_chans = r.Get<int>("beit.in_chans");
  c.beit.embed_dim = r.Get<int>("beit.embed_dim");
  c.beit.depth = r.Get<int>("beit.depth");
  c.beit.num_heads = r.Get<int>("beit.num_heads");
  c.beit.mlp_hidden = r.Get<int>("beit.mlp_hidden");
  c.beit.layer_norm_eps = r.Get<double>("beit.layer_norm_eps");
  c.beit.pretrain_window = IntArray<2>(r, "beit.pretrain_window");
  c.beit.hooks = IntArray<4>(r, "beit.hooks");

  c.dpt.reassemble_features = IntArray<4>(r, "dpt.reassemble_features");
  c.dpt.features = r.Get<int>("dpt.head_features_1");
  c.dpt.head_features_2 = r.Get<int>("dpt.head_features_2");
  c.dpt.non_negative = r.Get<bool>("dpt.non_negative");
  if (r.Get<int>("dpt.features") != c.dpt.features) {
    throw Error(Str(file, ": dpt.features != dpt.head_features_1 is not supported"));
  }

  c.prep.net_hw = IntArray<2>(r, "midas_core.prep.net_hw");
  c.prep.keep_aspect_ratio = r.Get<bool>("midas_core.prep.keep_aspect_ratio");
  c.prep.ensure_multiple_of = r.Get<int>("midas_core.prep.ensure_multiple_of");
  c.prep.resize_method = r.Mode("midas_core.prep.resize_method", kResizeMethodNames);
  const auto mean = r.Get<std::vector<double>>("midas_core.prep.normalize_mean");
  const auto stdv = r.Get<std::vector<double>>("midas_core.prep.normalize_std");
  if (mean.size() != 3 || stdv.size() != 3)
    throw Error(Str(file, ": normalize_mean/std need 3 entries"));
  for (int i = 0; i < 3; ++i) {
    c.prep.mean[i] = mean[i];
    c.prep.std[i] = stdv[i];
  }
  const auto channels = r.Get<std::vector<int>>("midas_core.output_channels");
  for (int ch : channels) {
    if (ch != c.dpt.features)
      throw Error(Str(file, ": midas_core.output_channels must all equal dpt.features"));
  }

  auto& h = c.head;
  h.bin_centers_type = r.Mode("metric_head.bin_centers_type", kBinCentersNames);
  h.bin_embedding_dim = r.Get<int>("metric_head.bin_embedding_dim");
  h.seed_mlp_dim = r.Get<int>("metric_head.seed_mlp_dim");
  h.projector_mlp_dim = r.Get<int>("metric_head.projector_mlp_dim");
  h.attractor_mlp_dim = r.Get<int>("metric_head.attractor_mlp_dim");
  h.n_attractors = r.Get<std::vector<int>>("metric_head.attractor_n_attractors");
  h.attractor_kind = r.Mode("metric_head.attractor_kind", kAttractorKindNames);
  h.attractor_type = r.Mode("metric_head.attractor_type", kAttractorTypeNames);
  // metric_head.attractor_alpha/gamma are not read: the official layers ignore them (header).
  h.memory_efficient = r.Get<bool>("metric_head.memory_efficient_effective");
  h.clb_bottleneck_factor = r.Get<int>("metric_head.clb_bottleneck_factor");
  h.min_temp = r.Get<double>("metric_head.min_temp");
  h.max_temp = r.Get<double>("metric_head.max_temp");
  if (r.Get<int>("metric_head.N_MIDAS_OUT") != c.dpt.head_features_2) {
    throw Error(Str(file, ": metric_head.N_MIDAS_OUT must equal dpt.head_features_2"));
  }
  h.has_router = c.variant == Variant::kNK;
  if (h.has_router) {
    h.heads.clear();
    for (const auto& b : r.At("metric_head.bin_conf")) {
      h.heads.push_back(BinConfig{b.at("name").get<std::string>(), b.at("n_bins").get<int>(),
                                  b.at("min_depth").get<double>(),
                                  b.at("max_depth").get<double>()});
    }
    h.use_rel_depth = r.Get<bool>("metric_head.rel_depth_used");
    h.inverse_midas = false;
    auto& rt = h.router;
    rt.patch_size = r.Get<int>("metric_head.router.patch_size");
    rt.embedding_dim = r.Get<int>("metric_head.router.embedding_dim");
    rt.num_heads = r.Get<int>("metric_head.router.num_heads");
    rt.dim_feedforward = r.Get<int>("metric_head.router.dim_feedforward");
    rt.num_layers = r.Get<int>("metric_head.router.num_layers");
    rt.layer_norm_eps = r.Get<double>("metric_head.router.layer_norm_eps");
    rt.domains = r.Get<std::vector<std::string>>("metric_head.router.domains");
    rt.classifier_hidden =
        r.At("metric_head.router.classifier_layers")[0].at("out_features").get<int>();
    if (r.Get<bool>("metric_head.router.norm_first"))
      throw Error(Str(file, ": pre-norm router not supported"));
  } else {
    h.heads = {BinConfig{"", r.Get<int>("metric_head.n_bins"),
                         r.Get<double>("metric_head.min_depth"),
                         r.Get<double>("metric_head.max_depth")}};
    h.use_rel_depth = true;
    h.inverse_midas = r.Get<bool>("metric_head.inverse_midas");
  }

  c.infer.pad_input = r.Get<bool>("infer.pad_input");
  c.infer.fh = r.Get<double>("infer.fh");
  c.infer.fw = r.Get<double>("infer.fw");
  c.infer.with_flip_aug = r.Get<bool>("infer.with_flip_aug");
  if (r.Get<std::string>("infer.upsampling_mode") != "bicubic" ||
      r.Get<bool>("infer.upsampling_align_corners")) {
    throw Error(Str(file, ": only bicubic, align_corners=False infer upsampling is supported"));
  }
  try {
    c.Check();
  } catch (const ConfigError& e) {
    throw Error(Str(file, ": ", e.what()));
  }
  return c;
}

namespace {

// np.round(x / m) * m as int: round half to even (the default FE_TONEAREST mode of nearbyint).
int ConstrainToMultipleOf(double x, int multiple, int min_val, int max_val) {
  int y = static_cast<int>(std::nearbyint(x / multiple) * multiple);
  if (max_val > 0 && y > max_val) y = static_cast<int>(std::floor(x / multiple) * multiple);
  if (y < min_val) y = static_cast<int>(std::ceil(x / multiple) * multiple);
  return y;
}

}  // namespace

std::array<int, 2> ResizeSize(const PrepConfig& prep, int in_h, int in_w) {
  const double net_h = prep.net_hw[0], net_w = prep.net_hw[1];
  double scale_h = net_h / in_h;
  double scale_w = net_w / in_w;
  const ResizeMethod method = prep.resize_method;
  if (prep.keep_aspect_ratio) {
    if (method == ResizeMethod::kLowerBound) {
      if (scale_w > scale_h)
        scale_h = scale_w;
      else
        scale_w = scale_h;
    } else if (method == ResizeMethod::kUpperBound) {
      if (scale_w < scale_h)
        scale_h = scale_w;
      else
        scale_w = scale_h;
    } else {  // minimal: scale as little as possible
      if (std::abs(1 - scale_w) < std::abs(1 - scale_h))
        scale_h = scale_w;
      else
        scale_w = scale_h;
    }
  }
  const int m = prep.ensure_multiple_of;
  if (method == ResizeMethod::kLowerBound) {
    return {ConstrainToMultipleOf(scale_h * in_h, m, prep.net_hw[0], 0),
            ConstrainToMultipleOf(scale_w * in_w, m, prep.net_hw[1], 0)};
  }
  if (method == ResizeMethod::kUpperBound) {
    return {ConstrainToMultipleOf(scale_h * in_h, m, 0, prep.net_hw[0]),
            ConstrainToMultipleOf(scale_w * in_w, m, 0, prep.net_hw[1])};
  }
  return {ConstrainToMultipleOf(scale_h * in_h, m, 0, 0),
          ConstrainToMultipleOf(scale_w * in_w, m, 0, 0)};
}

std::array<int, 2> InferPadding(const InferConfig& infer, int in_h, int in_w) {
  if (!infer.pad_input) return {0, 0};
  return {static_cast<int>(std::sqrt(in_h / 2.0) * infer.fh),
          static_cast<int>(std::sqrt(in_w / 2.0) * infer.fw)};
}

}  // namespace bodyslam::zoe
