#include "bodyslam/models/posenet/pose_network.h"

#include <torch/torch.h>

#include "bodyslam/core/config.h"
#include "bodyslam/core/error.h"
#include "bodyslam/core/log.h"
#include "bodyslam/models/cyclevo/networks.h"
#include "bodyslam/models/posenet/module_state.h"
#include "bodyslam/models/posenet/pose_inference.h"
#include "bodyslam/models/posenet/pose_modules.h"
#include "bodyslam/models/posenet/pose_passes.h"
#include "bodyslam/models/posenet/tensor_convert.h"
#include "bodyslam/models/posenet/torchscript_builder.h"
#include "bodyslam/models/posenet/torchscript_export.h"
#include "bodyslam/models/runtime/torch_device.h"
#include "bodyslam/models/runtime/torch_runtime.h"

namespace bodyslam::models {
namespace fs = std::filesystem;

namespace {

// AVX512-BF16 (Cooper Lake, Sapphire Rapids, Zen 4 and later): oneDNN's bf16 convolutions.
bool CpuHasBf16() {
#if defined(__x86_64__) && defined(__GNUC__)
  return __builtin_cpu_supports("avx512bf16");
#else
  return false;
#endif
}

}  // namespace

// Activation bytes per call at most: larger batches run in chunks. glibc serves blocks above
// 32 MiB (its largest mmap threshold) with fresh mmaps, whose page faults cost more than the
// network on this class of machine (a batch of 8 at crop 128 is 33.5 MB for the first layer).
constexpr int64_t kMaxActivationBytes = int64_t{16} << 20;

struct PoseEstimator::Impl {
  PoseNet net{nullptr};
  PoseInputSpec spec;
  torch::Device device{torch::kCPU};
  std::unique_ptr<FastPoseNet> fast;
  Precision precision = Precision::kFp32;
  int max_chunk = 1;  // pairs per forward of the fast path
  std::string provenance;
  double translation_unit_m = 1.0;  // metres per unit of the pose tail's translation
};

PoseEstimator::PoseEstimator() : impl_(std::make_unique<Impl>()) {}
PoseEstimator::~PoseEstimator() = default;
PoseEstimator::PoseEstimator(PoseEstimator&&) noexcept = default;
PoseEstimator& PoseEstimator::operator=(PoseEstimator&&) noexcept = default;
const PoseInputSpec& PoseEstimator::input() const { return impl_->spec; }
const std::string& PoseEstimator::provenance() const { return impl_->provenance; }

std::string PoseEstimator::path() const {
  return impl_->fast ? Str("fast ", NameOf(impl_->precision, kPrecisionNames)) : "module";
}

PoseEstimator PoseEstimator::Load(const fs::path& file, Device device,
                                  const PoseInferenceOptions& inference) {
  if (inference.precision == Precision::kBf16 && !CpuHasBf16())
    throw ConfigError("pose.precision",
                      "bf16 needs a CPU with AVX512-BF16 instructions and this one has none "
                      "(use fp32)");
  auto archive = OpenArchive(file);
  const std::string format = HasKey(archive, "format") ? ReadString(archive, "format", file) : "";
  std::string prefix;
  std::vector<std::string> ignore;
  if (format == kPoseFileFormat) {
    prefix = "";
  } else if (format == kTrainCheckpointFormat) {
    prefix = "G_AB.";
    ignore = {"conditioning.", "decoder.", "depth_head."};
  } else {
    throw Error(Str("'", file.string(),
                    "' is neither an exported CycleVO pose file nor a training "
                    "checkpoint (format '",
                    format, "')"));
  }
  const int64_t version = ReadInt(archive, "version", file);
  if (version > kPoseFileVersion)
    throw Error(Str("'", file.string(), "' has version ", version, "; this build reads up to ",
                    kPoseFileVersion));
  NetworkDoc doc;
  try {
    doc = LoadOptions<NetworkDoc>(
        ConfigSource::FromString(ReadString(archive, "network", file), file.string()));
  } catch (const ConfigError& e) {
    throw Error(Str("'", file.string(), "': its network description is invalid: ", e.what()));
  }
  PoseEstimator estimator;
  Impl& impl = *estimator.impl_;
  impl.spec.crop = static_cast<int>(ReadInt(archive, "crop", file));
  impl.spec.resize_shorter = static_cast<int>(ReadInt(archive, "resize_shorter", file));
  doc.model.crop = impl.spec.crop;
  impl.net = PoseNet(doc.model);
  LoadModuleState(archive, prefix, *impl.net, file, ignore);
  if (HasKey(archive, "provenance")) impl.provenance = ReadString(archive, "provenance", file);
  impl.translation_unit_m = doc.model.translation_unit_m;
  impl.device = ResolveDevice(device);
  impl.net->to(impl.device);
  impl.net->eval();
  if (impl.device.is_cpu() && !inference.module_forward) {
    KeepFreedTensorMemory();
    impl.precision = inference.precision;
    try {
      impl.fast = std::make_unique<FastPoseNet>(*impl.net->encoder, *impl.net->pose_tail,
                                                impl.spec.crop, inference.precision);
    } catch (const Error& e) {
      if (inference.precision != Precision::kFp32) throw;
      log::Warn("'", file.string(), "': the modules' forward runs (", e.what(), ")");
    }
    const int64_t first_layer_bytes =
        int64_t{4} * doc.model.encoder_widths.front() * impl.spec.crop * impl.spec.crop;
    impl.max_chunk =
        inference.max_chunk > 0
            ? inference.max_chunk
            : static_cast<int>(std::max<int64_t>(1, kMaxActivationBytes / first_layer_bytes));
  } else if (inference.precision != Precision::kFp32) {
    throw ConfigError("pose.precision", "bf16 runs only on the CPU's inference path");
  }
  return estimator;
}

std::vector<geometry::Pose3> PoseEstimator::EstimateCropped(const uint8_t* prev_rgb,
                                                            const uint8_t* cur_rgb, int count) {
  const int crop = impl_->spec.crop;
  c10::InferenceMode guard;
  std::vector<geometry::Pose3> poses;
  if (impl_->fast) {
    poses.reserve(count);
    const size_t bytes = static_cast<size_t>(crop) * crop * 3;
    for (int first = 0; first < count; first += impl_->max_chunk) {
      const int n = std::min(impl_->max_chunk, count - first);
      for (auto& p : PosesFromMatrices(
               impl_->fast->Forward(prev_rgb + first * bytes, cur_rgb + first * bytes, n, crop)))
        poses.push_back(p);
    }
  } else {
    const torch::Tensor pair =
        torch::cat({CropsToTensor(prev_rgb, count, crop, crop, impl_->device),
                    CropsToTensor(cur_rgb, count, crop, crop, impl_->device)},
                   1);
    poses = PosesFromMatrices(impl_->net->pose_tail(impl_->net->encoder(pair)).M);
  }
  // The network's translation unit (model.translation_unit_m; 1 for networks that record none).
  if (impl_->translation_unit_m != 1.0)
    for (auto& p : poses) p.translation() *= impl_->translation_unit_m;
  return poses;
}

std::vector<geometry::Pose3> PoseEstimator::Estimate(const std::vector<cv::Mat>& prev_bgr,
                                                     const std::vector<cv::Mat>& cur_bgr) {
  return Estimate(prev_bgr, cur_bgr, CropIntrinsics{}, 1);
}

std::vector<geometry::Pose3> PoseEstimator::Estimate(const std::vector<cv::Mat>& prev_bgr,
                                                     const std::vector<cv::Mat>& cur_bgr,
                                                     const CropIntrinsics& crop_camera,
                                                     int passes) {
  if (prev_bgr.size() != cur_bgr.size())
    throw Error("PoseEstimator::Estimate: prev and cur frame counts differ");
  if (prev_bgr.empty()) return {};
  const int crop = impl_->spec.crop;
  const size_t bytes = static_cast<size_t>(crop) * crop * 3;
  std::vector<uint8_t> prev(bytes * prev_bgr.size()), cur(bytes * cur_bgr.size());
  for (size_t i = 0; i < prev_bgr.size(); ++i) {
    if (!CropFrameRgb(prev_bgr[i], impl_->spec, prev.data() + i * bytes) ||
        !CropFrameRgb(cur_bgr[i], impl_->spec, cur.data() + i * bytes))
      throw Error(Str("frame ", prev_bgr[i].cols, "x", prev_bgr[i].rows,
                      " is smaller than the pose network's crop ", crop));
  }
  const CropPoseFn network = [this](const uint8_t* p, const uint8_t* c, int n) {
    return EstimateCropped(p, c, n);
  };
  return EstimateInPasses(network, prev.data(), cur.data(), static_cast<int>(prev_bgr.size()), crop,
                          crop_camera, passes);
}

geometry::Pose3 PoseEstimator::Estimate(const cv::Mat& prev_bgr, const cv::Mat& cur_bgr) {
  return Estimate(std::vector<cv::Mat>{prev_bgr}, std::vector<cv::Mat>{cur_bgr}).front();
}

torch::Tensor CropsToTensor(const uint8_t* rgb, int n, int height, int width,
                            const torch::Device& device) {
  return torch::from_blob(const_cast<uint8_t*>(rgb), {n, height, width, 3}, torch::kUInt8)
      .to(device)
      .permute({0, 3, 1, 2})
      .to(torch::kFloat32)
      .div(127.5)
      .sub(1.0)
      .contiguous();
}

std::vector<geometry::Pose3> PosesFromMatrices(const torch::Tensor& M) {
  const torch::Tensor m64 = M.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const auto a = m64.accessor<double, 3>();
  std::vector<geometry::Pose3> poses;
  poses.reserve(m64.size(0));
  for (int64_t i = 0; i < m64.size(0); ++i) {
    Eigen::Matrix4d matrix;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) matrix(r, c) = a[i][r][c];
    poses.push_back(geometry::Orthonormalize(geometry::Pose3(matrix)));
  }
  return poses;
}

void ExportPoseNetwork(const fs::path& checkpoint, const fs::path& out, bool torchscript) {
  auto archive = OpenArchive(checkpoint);
  const std::string format =
      HasKey(archive, "format") ? ReadString(archive, "format", checkpoint) : "";
  if (format != kTrainCheckpointFormat && format != kPoseFileFormat)
    throw Error(Str("'", checkpoint.string(), "' is not a CycleVO training checkpoint"));
  // Load through the estimator: this validates the tensors against the network description.
  PoseEstimator estimator = PoseEstimator::Load(checkpoint, Device::kCpu);
  torch::serialize::OutputArchive output;
  output.write("format", c10::IValue(std::string(kPoseFileFormat)));
  output.write("version", c10::IValue(kPoseFileVersion));
  output.write("network", c10::IValue(ReadString(archive, "network", checkpoint)));
  output.write("crop", c10::IValue(static_cast<int64_t>(estimator.input().crop)));
  output.write("resize_shorter",
               c10::IValue(static_cast<int64_t>(estimator.input().resize_shorter)));
  output.write("source", c10::IValue(fs::absolute(checkpoint).string()));
  if (HasKey(archive, "step"))
    output.write("source_step", c10::IValue(ReadInt(archive, "step", checkpoint)));
  // Provenance: what trained the weights (training checkpoints since 2026-12-18).
  for (const char* key : {"provenance", "config"})
    if (HasKey(archive, key)) output.write(key, c10::IValue(ReadString(archive, key, checkpoint)));
  SaveModuleState(output, "", *estimator.impl_->net);
  if (out.has_parent_path()) fs::create_directories(out.parent_path());
  SaveArchiveAtomic(output, out);
  log::Info("exported the pose network of '", checkpoint.string(), "' to '", out.string(), "'");
  log::Info("provenance of the weights:\n",
            estimator.provenance().empty() ? std::string("(none recorded: a checkpoint older than "
                                                         "2026-12-18)")
                                           : estimator.provenance());
  if (torchscript) {
    const fs::path script = TorchScriptPathFor(out);
    WritePoseTorchScript(*estimator.impl_->net->encoder, *estimator.impl_->net->pose_tail,
                         estimator.input(), script);
    log::Info("wrote the TorchScript pose module '", script.string(), "'");
  }
}

}  // namespace bodyslam::models
