#include "bodyslam/depth/torchscript_backend.h"

#include <torch/script.h>
#include <torch/torch.h>

#include <cstring>
#include <opencv2/imgproc.hpp>

#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/models/runtime/torch_device.h"

namespace bodyslam::depth {
namespace {

class TorchScriptDepthBackend : public DepthBackend {
 public:
  TorchScriptDepthBackend(const DepthOptions& options, Device device)
      : options_(options), device_(models::ResolveDevice(device)) {
    const std::string file = options.weights.string();
    try {
      module_ = torch::jit::load(file, device_);
    } catch (const std::exception& e) {
      throw Error(Str(
          file, ": cannot load it as a TorchScript module (depth.weights): ", FirstLine(e.what())));
    }
    module_.eval();
    log::Info("depth: torchscript module ", file, " on ", NameOf(device, kDeviceNames));
  }

  cv::Mat Depth(size_t frame_index, const cv::Mat& bgr) override {
    if (bgr.empty() || bgr.type() != CV_8UC3)
      throw Error(Str("frame ", frame_index, ": the torchscript depth backend needs a BGR image"));
    const auto& ts = options_.torchscript;
    cv::Mat rgb;
    cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
    torch::NoGradGuard no_grad;
    torch::Tensor x = torch::from_blob(rgb.data, {rgb.rows, rgb.cols, 3}, torch::kUInt8)
                          .permute({2, 0, 1})
                          .unsqueeze(0)
                          .to(torch::kFloat)
                          .div(255.0);
    const torch::Tensor mean =
        torch::tensor(std::vector<float>(ts.mean.begin(), ts.mean.end())).view({1, 3, 1, 1});
    const torch::Tensor std =
        torch::tensor(std::vector<float>(ts.std.begin(), ts.std.end())).view({1, 3, 1, 1});
    x = (x - mean) / std;
    if (ts.input_width > 0 && (ts.input_width != bgr.cols || ts.input_height != bgr.rows)) {
      x = torch::nn::functional::interpolate(
          x, torch::nn::functional::InterpolateFuncOptions()
                 .size(std::vector<int64_t>{ts.input_height, ts.input_width})
                 .mode(torch::kBilinear)
                 .align_corners(false));
    }
    x = x.contiguous().to(device_);
    torch::jit::IValue out;
    try {
      out = module_.forward({x});
    } catch (const std::exception& e) {
      throw Error(Str(options_.weights.string(), ": forward failed on frame ", frame_index, ": ",
                      FirstLine(e.what())));
    }
    if (out.isTuple()) out = out.toTuple()->elements().at(0);
    if (out.isList()) out = out.toList().get(0);
    if (!out.isTensor())
      throw Error(Str(options_.weights.string(), ": forward must return a depth tensor"));
    torch::Tensor d = out.toTensor().detach().to(torch::kCPU).to(torch::kFloat);
    if (d.dim() == 2)
      d = d.unsqueeze(0).unsqueeze(0);
    else if (d.dim() == 3)
      d = d.unsqueeze(0);
    if (d.dim() != 4 || d.size(0) != 1 || d.size(1) != 1)
      throw Error(Str(options_.weights.string(), ": forward returned a tensor of shape ", d.sizes(),
                      "; expected [1, 1, H, W], [1, H, W] or [H, W]"));
    if (d.size(2) != bgr.rows || d.size(3) != bgr.cols) {
      d = torch::nn::functional::interpolate(d, torch::nn::functional::InterpolateFuncOptions()
                                                    .size(std::vector<int64_t>{bgr.rows, bgr.cols})
                                                    .mode(torch::kBilinear)
                                                    .align_corners(false));
    }
    d = (d * options_.torchscript.output_scale).squeeze(0).squeeze(0).contiguous();
    cv::Mat depth(bgr.rows, bgr.cols, CV_32FC1);
    std::memcpy(depth.data, d.data_ptr<float>(), sizeof(float) * depth.total());
    ApplyDepthRange(options_, depth);
    return depth;
  }
  std::string name() const override { return "torchscript"; }

 private:
  static std::string FirstLine(const std::string& s) { return s.substr(0, s.find('\n')); }
  DepthOptions options_;
  torch::Device device_;
  torch::jit::script::Module module_;
};

}  // namespace

std::unique_ptr<DepthBackend> MakeTorchScriptDepthBackend(const DepthOptions& options,
                                                          Device device) {
  return std::make_unique<TorchScriptDepthBackend>(options, device);
}

}  // namespace bodyslam::depth
