#include "bodyslam/depth/depth_backend.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "bodyslam/core/error.h"
#include "bodyslam/core/file_util.h"
#include "bodyslam/depth/torchscript_backend.h"
#include "bodyslam/depth/zoe_backend.h"
#include "bodyslam/io/image_io.h"
#include "bodyslam/io/sequence.h"

namespace bodyslam::depth {
namespace {

// Where the zoe backend's weights come from (every message about depth.weights for zoe says it).
constexpr const char* kZoeWeightsHint =
    "It is the official ZoeDepth checkpoint: ZoeD_M12_N.pt (indoor, the one for endoscopy), "
    "ZoeD_M12_K.pt (outdoor) or ZoeD_M12_NK.pt (both). scripts/get_weights.sh downloads it into "
    "checkpoints/ (checkpoints/README.md lists the sources); then set depth.weights: FILE (in "
    "configs/infer_video.yaml it is ../checkpoints/ZoeD_M12_N.pt) or pass --depth-weights FILE";

// `sequence`: the depth/ maps stored with the sequence.
class SequenceDepthBackend : public DepthBackend {
 public:
  SequenceDepthBackend(const DepthOptions& options, const io::Sequence& sequence)
      : options_(options), sequence_(sequence) {}
  cv::Mat Depth(size_t frame_index, const cv::Mat& bgr) override {
    cv::Mat depth = sequence_.Depth(frame_index);
    if (depth.type() != CV_32FC1) depth.convertTo(depth, CV_32F);
    if (!bgr.empty() && depth.size() != bgr.size()) {
      throw Error(Str(sequence_.FrameName(frame_index), ": its depth map is ", depth.cols, "x",
                      depth.rows, " but the frame is ", bgr.cols, "x", bgr.rows));
    }
    ApplyDepthRange(options_, depth);
    return depth;
  }
  std::string name() const override { return "sequence"; }

 private:
  DepthOptions options_;
  const io::Sequence& sequence_;
};

// `none`: no depth (pose-only mode).
class NoDepthBackend : public DepthBackend {
 public:
  cv::Mat Depth(size_t, const cv::Mat&) override { return {}; }
  std::string name() const override { return "none"; }
  bool gives_depth() const override { return false; }
};

}  // namespace

void TorchScriptOptions::Visit(OptionVisitor& v) {
  v.Field("input_width", input_width, "Network input width; 0 = the frame's width.");
  v.Field("input_height", input_height, "Network input height; 0 = the frame's height.");
  v.Field("mean", mean, "Per-channel (RGB) mean subtracted after scaling to [0, 1].");
  v.Field("std", std, "Per-channel (RGB) standard deviation divided by after the mean.");
  v.Field("output_scale", output_scale,
          "Metres per unit of the network's output (1 = metres, 0.001 = millimetres).");
}

void TorchScriptOptions::Check() const {
  CheckOption(input_width >= 0, "input_width", "must be >= 0 (0 = frame width)");
  CheckOption(input_height >= 0, "input_height", "must be >= 0 (0 = frame height)");
  CheckOption((input_width == 0) == (input_height == 0), "input_width",
              "input_width and input_height are set together (both 0 = the frame size)");
  CheckOption(mean.size() == 3, "mean", "must hold 3 values (R, G, B)");
  CheckOption(std.size() == 3, "std", "must hold 3 values (R, G, B)");
  for (double s : std) CheckOption(s > 0, "std", "values must be > 0");
  CHECK_OPTION_GT(output_scale, 0);
}

void ZoeOptions::Visit(OptionVisitor& v) {
  v.Enum("variant", variant, kZoeVariantNames,
         "ZoeDepth variant of depth.weights; auto = from the checkpoint's keys.\n"
         "auto: a router -> NK, two values per attractor -> K, else N.");
  v.Field("config", config,
          "Optional ZoeDepth config.json for a model of non-official sizes.\n"
          "Reference-fixture schema (fixtures/zoe/*/config.json); empty = the official hub model\n"
          "of the variant.");
  v.Enum("mode", mode, kZoeResizeNames,
         "How frames are resized for the network: infer (the hub's `infer` config) or eval.\n"
         "infer: keep the aspect ratio, sides multiples of 32; eval: the fixed network size\n"
         "(384x512 for N/NK, 384x768 for K), as config_mode='eval'.");
  v.Field("flip_aug", flip_aug, "Average with the horizontally flipped frame (2 network passes).");
  v.Field("pad_input", pad_input,
          "Reflect-pad the frame before the network, cropped after (official infer).");
  v.Field("batch_size", batch_size,
          "Frames per network call in `bodyslam depth` (ZoeD_NK routes a batch as one).");
  v.Enum("precision", precision, kPrecisionNames,
         "CPU kernel precision: fp32 (exact: what the reference fixtures check) or bf16.\n"
         "bf16: BEiT's GEMMs and the DPT decoder's convolutions in bfloat16 with float\n"
         "accumulation on AVX512-BF16 CPUs, ~3x faster, depth within ~1-2 % of fp32's; elsewhere\n"
         "it falls back to fp32 with a warning.");
}

void ZoeOptions::Check() const { CHECK_OPTION_GE(batch_size, 1); }

std::vector<cv::Mat> DepthBackend::DepthBatch(const std::vector<size_t>& frame_indices,
                                              const std::vector<cv::Mat>& bgrs) {
  CV_Assert(frame_indices.size() == bgrs.size());
  std::vector<cv::Mat> out;
  out.reserve(bgrs.size());
  for (size_t k = 0; k < bgrs.size(); ++k) out.push_back(Depth(frame_indices[k], bgrs[k]));
  return out;
}

void WriteSequenceDepth(DepthBackend& backend, const io::Sequence& sequence,
                        const std::filesystem::path& out_dir, double depth_unit_m,
                        const std::function<void(size_t)>& progress) {
  EnsureDirectory(out_dir);
  const size_t batch = std::max<size_t>(1, backend.batch_size());
  for (size_t start = 0; start < sequence.size(); start += batch) {
    const size_t end = std::min(sequence.size(), start + batch);
    std::vector<size_t> indices;
    std::vector<cv::Mat> frames;
    for (size_t i = start; i < end; ++i) {
      indices.push_back(i);
      frames.push_back(sequence.Rgb(i));
    }
    std::vector<cv::Mat> depths;
    try {
      depths = backend.DepthBatch(indices, frames);
    } catch (const UsageError&) {
      throw;
    } catch (const std::exception& e) {
      const std::string what = e.what(), frame = sequence.FrameName(start);
      if (what.find(frame) != std::string::npos || end - start > 1) throw;
      throw Error(Str(frame, ": ", what));
    }
    if (depths.size() != indices.size()) {
      throw Error(Str("depth backend ", backend.name(), " returned ", depths.size(), " maps for ",
                      indices.size(), " frames"));
    }
    for (size_t k = 0; k < indices.size(); ++k) {
      char name[32];
      std::snprintf(name, sizeof(name), "%06zu.png", indices[k]);
      io::WriteDepthPng(out_dir / name, depths[k], depth_unit_m);
    }
    if (progress) progress(end);
  }
}

void DepthOptions::Visit(OptionVisitor& v) {
  v.Enum("backend", backend, kBackendNames,
         "Depth source: zoe (native ZoeDepth, official weights), torchscript (a scripted "
         "depth network), sequence (the sequence's depth/ maps), none (pose-only; needs "
         "map.enabled: false).");
  v.Field("weights", weights,
          "zoe: the official checkpoint (ZoeD_M12_N.pt, ...); torchscript: the scripted module.");
  v.Field("min_depth", min_depth, "Depths below this (metres) are invalid (0).");
  v.Field("max_depth", max_depth, "Depths above this (metres) are invalid (0); 0 = no limit.");
  v.Section("torchscript", torchscript,
            "Input/output contract of the torchscript backend (see depth_backend.h).");
  v.Section("zoe", zoe, "Native ZoeDepth backend (official infer()).");
}

void DepthOptions::Check() const {
  if (backend == Backend::kZoe) {
    CheckOption(!weights.empty(), "weights",
                Str("is required for depth.backend: zoe. ", kZoeWeightsHint));
  } else if (backend == Backend::kTorchScript) {
    CheckOption(!weights.empty(), "weights",
                "is required for depth.backend: torchscript (a file saved with torch.jit.save)");
  }
  CHECK_OPTION_GE(min_depth, 0);
  CheckOption(max_depth >= 0, "max_depth", "must be >= 0 (0 = no limit)");
  CheckOption(max_depth == 0 || max_depth > min_depth, "max_depth", "must be > min_depth");
  CheckSection("torchscript", torchscript);
  CheckSection("zoe", zoe);
}

void ApplyDepthRange(const DepthOptions& options, cv::Mat& depth_m) {
  CV_Assert(depth_m.type() == CV_32FC1);
  const float lo = static_cast<float>(options.min_depth);
  const float hi = options.max_depth > 0 ? static_cast<float>(options.max_depth)
                                         : std::numeric_limits<float>::infinity();
  for (int r = 0; r < depth_m.rows; ++r) {
    float* row = depth_m.ptr<float>(r);
    for (int c = 0; c < depth_m.cols; ++c) {
      const float d = row[c];
      if (!std::isfinite(d) || d <= 0 || d < lo || d > hi) row[c] = 0.0f;
    }
  }
}

void CheckDepthWeightsExist(const DepthOptions& options) {
  if (options.backend != Backend::kZoe && options.backend != Backend::kTorchScript) return;
  if (!std::filesystem::exists(options.weights)) {
    throw ConfigError("depth.weights", Str(options.weights.string(), " does not exist. ",
                                           options.backend == Backend::kZoe
                                               ? kZoeWeightsHint
                                               : "Give the file saved with torch.jit.save."));
  }
}

std::unique_ptr<DepthBackend> MakeDepthBackend(const DepthOptions& options,
                                               const io::Sequence& sequence, Device device) {
  try {
    options.Check();
  } catch (const ConfigError& e) {
    throw e.WithPrefix("depth");
  }
  if (options.backend == Backend::kNone) return std::make_unique<NoDepthBackend>();
  if (options.backend == Backend::kSequence) {
    if (!sequence.has_depth()) {
      throw ConfigError("depth.backend", Str("is `sequence`, but ", sequence.path().string(),
                                             " has no depth/ maps (use zoe, torchscript or none)"));
    }
    return std::make_unique<SequenceDepthBackend>(options, sequence);
  }
  CheckDepthWeightsExist(options);
  if (options.backend == Backend::kTorchScript) return MakeTorchScriptDepthBackend(options, device);
  // zoe
  return MakeZoeDepthBackend(options, sequence, device);
}

}  // namespace bodyslam::depth
