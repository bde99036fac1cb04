#include "bodyslam/depth/zoe_backend.h"

#include <torch/torch.h>

#include <cstring>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/io/sequence.h"
#include "bodyslam/models/checkpoint/state_dict_reader.h"
#include "bodyslam/models/runtime/torch_device.h"
#include "bodyslam/models/zoe/zoe_config.h"
#include "bodyslam/models/zoe/zoe_model.h"

namespace bodyslam::depth {
namespace {

// depth.zoe.variant when it names one (not auto).
zoe::Variant VariantFromOption(ZoeVariant v) {
  switch (v) {
    case ZoeVariant::kK:
      return zoe::Variant::kK;
    case ZoeVariant::kNK:
      return zoe::Variant::kNK;
    case ZoeVariant::kN:
    case ZoeVariant::kAuto:
      break;
  }
  return zoe::Variant::kN;
}

// The model described by options.zoe for the checkpoint `state`.
zoe::ZoeConfig ChooseConfig(const DepthOptions& options, const checkpoint::NamedTensors& state) {
  const std::string file = options.weights.string();
  const bool from_keys = options.zoe.variant == ZoeVariant::kAuto;
  const zoe::Variant variant =
      from_keys ? zoe::DetectVariant(state, file) : VariantFromOption(options.zoe.variant);
  zoe::ZoeConfig config;
  if (options.zoe.config.empty()) {
    config = zoe::ZoeConfig::Official(variant);
  } else {
    config = zoe::ZoeConfigFromFixtureJson(options.zoe.config);
    if (config.variant != variant) {
      throw ConfigError(
          "depth.zoe.config",
          Str(options.zoe.config.string(), " describes ", zoe::VariantName(config.variant),
              ", but ", file, " is ", zoe::VariantName(variant),
              from_keys ? " (from its keys)" : " (depth.zoe.variant)"));
    }
  }
  if (options.zoe.mode == ZoeResize::kEval) config.prep.keep_aspect_ratio = false;
  config.infer.with_flip_aug = options.zoe.flip_aug;
  config.infer.pad_input = options.zoe.pad_input;
  return config;
}

class ZoeDepthBackend : public DepthBackend {
 public:
  ZoeDepthBackend(const DepthOptions& options, const io::Sequence& sequence, Device device)
      : options_(options),
        sequence_(sequence),
        device_(models::ResolveDevice(device)),
        model_(nullptr) {
    const std::string file = options.weights.string();
    checkpoint::NamedTensors state;
    try {
      state = checkpoint::ReadStateDict(options.weights, "model");
    } catch (const Error& e) {
      throw Error(Str(e.what(),
                      " (depth.weights: expected an official ZoeDepth checkpoint, "
                      "ZoeD_M12_N.pt / ZoeD_M12_K.pt / ZoeD_M12_NK.pt)"));
    }
    const zoe::ZoeConfig config = ChooseConfig(options, state);
    model_ = zoe::ZoeDepth(config);
    try {
      // The tensors read become the parameters: one copy of the weights in memory.
      model_->TakeStateDict(std::move(state), file);
    } catch (const Error& e) {
      throw Error(Str(e.what(), options.zoe.config.empty()
                                    ? "\n  (depth.zoe.config names the config.json of a model "
                                      "of non-official sizes)"
                                    : ""));
    }
    model_->eval();
    model_->to(device_);
    Precision precision = options.zoe.precision;
    if (precision == Precision::kBf16 &&
        (!device_.is_cpu() || !zoe::ZoeDepthImpl::Bf16Supported())) {
      log::Warn("depth.zoe.precision: bf16 needs the CPU with AVX512-BF16 instructions (",
                device_.is_cpu() ? "this CPU has none" : "runtime.device is not cpu",
                "); running fp32");
      precision = Precision::kFp32;
    }
    model_->SetPrecision(precision);
    log::Info("depth: zoe ", zoe::VariantName(config.variant), " from ", file, " on ",
              NameOf(device, kDeviceNames), " (", NameOf(options.zoe.mode, kZoeResizeNames),
              " resize, flip ", options.zoe.flip_aug ? "on" : "off", ", batch ",
              options.zoe.batch_size, ", ", NameOf(precision, kPrecisionNames), ")");
  }

  cv::Mat Depth(size_t frame_index, const cv::Mat& bgr) override {
    return DepthBatch({frame_index}, {bgr}).at(0);
  }

  std::vector<cv::Mat> DepthBatch(const std::vector<size_t>& frame_indices,
                                  const std::vector<cv::Mat>& bgrs) override {
    CV_Assert(frame_indices.size() == bgrs.size());
    if (bgrs.empty()) return {};
    const cv::Size size = bgrs[0].size();
    std::vector<torch::Tensor> images;
    for (size_t k = 0; k < bgrs.size(); ++k) {
      const cv::Mat& bgr = bgrs[k];
      if (bgr.empty() || bgr.type() != CV_8UC3) {
        throw Error(Str(sequence_.FrameName(frame_indices[k]),
                        ": the zoe depth backend needs an 8-bit BGR image"));
      }
      if (bgr.size() != size) {
        throw Error(Str(sequence_.FrameName(frame_indices[k]), ": ", bgr.cols, "x", bgr.rows,
                        " in a batch of ", size.width, "x", size.height, " frames"));
      }
      cv::Mat rgb;
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      // transforms.ToTensor(): HWC uint8 -> CHW float in [0, 1].
      images.push_back(torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8)
                           .permute({2, 0, 1})
                           .to(torch::kFloat)
                           .div(255.0));
    }
    torch::Tensor depth;
    try {
      torch::NoGradGuard no_grad;
      const auto x = torch::stack(images).to(device_);
      depth = model_->Infer(x, options_.zoe.flip_aug, options_.zoe.pad_input)
                  .to(torch::kCPU)
                  .contiguous();
    } catch (const c10::Error& e) {
      throw Error(Str(sequence_.FrameName(frame_indices[0]),
                      ": zoe inference failed: ", e.what_without_backtrace()));
    }
    std::vector<cv::Mat> out;
    for (size_t k = 0; k < bgrs.size(); ++k) {
      cv::Mat d(size.height, size.width, CV_32FC1);
      std::memcpy(d.data, depth[static_cast<int64_t>(k)][0].data_ptr<float>(),
                  sizeof(float) * d.total());
      ApplyDepthRange(options_, d);
      out.push_back(d);
    }
    return out;
  }

  size_t batch_size() const override { return static_cast<size_t>(options_.zoe.batch_size); }
  std::string name() const override { return "zoe"; }

 private:
  DepthOptions options_;
  const io::Sequence& sequence_;
  torch::Device device_;
  zoe::ZoeDepth model_;
};

}  // namespace

std::unique_ptr<DepthBackend> MakeZoeDepthBackend(const DepthOptions& options,
                                                  const io::Sequence& sequence, Device device) {
  return std::make_unique<ZoeDepthBackend>(options, sequence, device);
}

}  // namespace bodyslam::depth
