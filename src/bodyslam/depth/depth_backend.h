// Metric depth for the SLAM loop and `bodyslam depth`: one interface, several backends
// (config section `depth`, docs/architecture.md "What the commands write"):
//   sequence     the sequence's own depth/ maps (oracle depth, ablations, synthetic data);
//   torchscript  any scripted depth network a user exports (contract in TorchScriptOptions);
//   zoe          the native ZoeDepth port (models/zoe) with the official weights (depth.weights);
//   none         no depth (pose-only mode: needs map.enabled: false in `infer`).
// Torch-free header: the torch backends live in .cc files.
//
//   auto backend = depth::MakeDepthBackend(options, sequence, Device::kCpu);
//   cv::Mat d = backend->Depth(i, sequence.Rgb(i));   // CV_32FC1 metres, frame size, 0 = invalid
#pragma once

#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bodyslam/core/options.h"
#include "bodyslam/core/precision.h"
#include "bodyslam/core/runtime_options.h"

namespace bodyslam::io {
class Sequence;
}

namespace bodyslam::depth {

// The contract of `depth.backend: torchscript` (a module saved with torch.jit.save / script):
//   input:  one float32 tensor [1, 3, H, W], RGB (not BGR) scaled to [0, 1], then normalised per
//           channel as (x - mean) / std; H x W = the frame size, or input_height x input_width
//           when set (bilinear resize, align_corners = false);
//   output: one tensor [1, 1, h, w], [1, h, w] or [h, w] (any float dtype) of metric z-depth
//           times 1 / output_scale (output_scale = metres per output unit: 1 for metres, 0.001 for
//           millimetres); it is resized back to the frame size bilinearly (align_corners =
//           false) when h x w differs from it. Non-finite and non-positive values become 0
//           (invalid). A module whose forward returns a tuple/list uses its first element.
struct TorchScriptOptions {
  int input_width = 0;
  int input_height = 0;
  std::vector<double> mean = {0.0, 0.0, 0.0};
  std::vector<double> std = {1.0, 1.0, 1.0};
  double output_scale = 1.0;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// `depth.backend: zoe`: the native ZoeDepth port (models/zoe) run as the official `infer()` does
// (resize rule, normalisation, reflect padding, flip averaging, bicubic back to the frame size).
enum class ZoeVariant { kAuto, kN, kK, kNK };
inline constexpr EnumName<ZoeVariant> kZoeVariantNames[] = {{"auto", ZoeVariant::kAuto},
                                                            {"N", ZoeVariant::kN},
                                                            {"K", ZoeVariant::kK},
                                                            {"NK", ZoeVariant::kNK}};
enum class ZoeResize { kInfer, kEval };
inline constexpr EnumName<ZoeResize> kZoeResizeNames[] = {{"infer", ZoeResize::kInfer},
                                                          {"eval", ZoeResize::kEval}};

struct ZoeOptions {
  ZoeVariant variant = ZoeVariant::kAuto;
  std::filesystem::path config;
  ZoeResize mode = ZoeResize::kInfer;
  bool flip_aug = true;
  bool pad_input = true;
  int batch_size = 1;
  Precision precision = Precision::kFp32;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// Where depth comes from (docs/architecture.md): the ZoeDepth port, a TorchScript module, the
// sequence's own depth/ maps, or nowhere (pose-only).
enum class Backend { kZoe, kTorchScript, kSequence, kNone };
inline constexpr EnumName<Backend> kBackendNames[] = {{"zoe", Backend::kZoe},
                                                      {"torchscript", Backend::kTorchScript},
                                                      {"sequence", Backend::kSequence},
                                                      {"none", Backend::kNone}};

struct DepthOptions {
  Backend backend = Backend::kSequence;
  std::filesystem::path weights;
  double min_depth = 0.0;
  double max_depth = 0.0;
  TorchScriptOptions torchscript;
  ZoeOptions zoe;

  void Visit(bodyslam::OptionVisitor& v);
  // Throws ConfigError naming the key (e.g. `weights` missing for torchscript/zoe).
  void Check() const;
};

class DepthBackend {
 public:
  virtual ~DepthBackend() = default;
  // Depth of frame `frame_index` whose image is `bgr` (CV_8UC3): CV_32FC1 z-depth in metres of the
  // frame's size, 0 = invalid. The `none` backend returns an empty Mat. Errors name the frame.
  virtual cv::Mat Depth(size_t frame_index, const cv::Mat& bgr) = 0;
  // The backend's config name (`sequence`, `torchscript`, ...).
  virtual std::string name() const = 0;
  // False for `none`.
  virtual bool gives_depth() const { return true; }
  // Depth of several frames of one size at once (what `bodyslam depth` calls with
  // batch_size() frames). The default calls Depth() per frame.
  virtual std::vector<cv::Mat> DepthBatch(const std::vector<size_t>& frame_indices,
                                          const std::vector<cv::Mat>& bgrs);
  // How many frames DepthBatch() is best given (1 = no batching).
  virtual size_t batch_size() const { return 1; }
};

// The backend of options.backend for `sequence` (whose depth/ maps the `sequence` backend reads
// and whose frame names the errors use; the sequence must outlive the backend). `device`: where
// the network backends run. Throws ConfigError naming `depth.<key>` for invalid
// options (e.g. `depth.backend: sequence` on a sequence without depth/, `zoe` while it is not
// built), Error naming the file when weights cannot be loaded.
std::unique_ptr<DepthBackend> MakeDepthBackend(const DepthOptions& options,
                                               const io::Sequence& sequence,
                                               Device device = Device::kCpu);

// For zoe and torchscript: ConfigError naming `depth.weights` (and, for zoe, where the official
// weights come from) when the file does not exist. What MakeDepthBackend checks first; `infer`
// calls it before opening the sequence.
void CheckDepthWeightsExist(const DepthOptions& options);

// Writes the depth of every frame of `sequence` as out_dir/NNNNNN.png (16-bit, metres = value *
// depth_unit_m), in batches of backend.batch_size() frames; `progress(done)` after each batch when
// given. Errors name the frame.
void WriteSequenceDepth(DepthBackend& backend, const io::Sequence& sequence,
                        const std::filesystem::path& out_dir, double depth_unit_m,
                        const std::function<void(size_t)>& progress = {});

// Applies options.min_depth / max_depth (in place) and zeroes non-finite values.
void ApplyDepthRange(const DepthOptions& options, cv::Mat& depth_m);

}  // namespace bodyslam::depth
