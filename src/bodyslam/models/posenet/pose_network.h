// CycleVO's pose network (encoder E + pose tail P of G_AB) as `infer` and validation use it, and
// the exported pose file that `bodyslam export` writes. Torch-free header (pimpl).
//
// Exported file (a torch::serialize archive): "format" = "bodyslam.cyclevo_pose", "version",
// "network" (the NetworkOptions as YAML), "crop", "resize_shorter", then the tensors
// "encoder.*" and "pose_tail.*". A training checkpoint ("bodyslam.cyclevo_train") carries the same
// metadata and G_AB's tensors under "G_AB.", so either file loads here.
#pragma once

#include <filesystem>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "bodyslam/core/precision.h"
#include "bodyslam/core/runtime_options.h"
#include "bodyslam/geometry/pose.h"
#include "bodyslam/models/posenet/frame_input.h"

namespace bodyslam::models {

void ExportPoseNetwork(const std::filesystem::path& checkpoint, const std::filesystem::path& out,
                       bool torchscript);

inline constexpr char kPoseFileFormat[] = "bodyslam.cyclevo_pose";
inline constexpr char kTrainCheckpointFormat[] = "bodyslam.cyclevo_train";
inline constexpr int64_t kPoseFileVersion = 1;

// How PoseEstimator runs the network. The default on the CPU is the inference-only forward of
// pose_inference.h (channels-last, prepacked oneDNN convolutions, fused instance norm + ReLU):
// the same poses as the modules' forward up to float rounding, faster.
struct PoseInferenceOptions {
  // "fp32" (default) or "bf16" (opt-in: convolutions in bfloat16, AVX512-BF16 CPUs; poses
  // change by the bf16 rounding, see docs/performance.md).
  Precision precision = Precision::kFp32;
  // true: the modules' own forward (the reference the fast path is tested against; also what
  // FLOP counters that observe aten::convolution see).
  bool module_forward = false;
  // Pairs per forward of the inference path (0: as many as keep the largest activation within
  // 16 MiB, e.g. 4 at crop 128; larger blocks come from fresh mmaps whose page faults dominate).
  int max_chunk = 0;
};

class PoseEstimator {
 public:
  // Loads an exported pose file or a training checkpoint onto `device`.
  // Error naming the file when it is neither, or does not fit its own network description.
  static PoseEstimator Load(const std::filesystem::path& file, Device device = Device::kCpu,
                            const PoseInferenceOptions& inference = {});
  ~PoseEstimator();
  PoseEstimator(PoseEstimator&&) noexcept;
  PoseEstimator& operator=(PoseEstimator&&) noexcept;

  const PoseInputSpec& input() const;
  // What trained the weights (YAML: source commit, step, objective, data), as the training
  // checkpoint recorded it; empty for files written before 2026-12-18.
  const std::string& provenance() const;
  // "fast fp32", "fast bf16" or "module" (the path Load chose).
  std::string path() const;
  // `prev_from_cur` of (prev, cur) frames, BGR CV_8UC3 of any size >= the crop; batched through
  // the network in one forward. Translation in network units times the network's
  // model.translation_unit_m: metres for a network trained on metric depth (translate `depth`),
  // unscaled for the others (unit 1).
  std::vector<geometry::Pose3> Estimate(const std::vector<cv::Mat>& prev_bgr,
                                        const std::vector<cv::Mat>& cur_bgr);
  // The same in `passes` (pose_passes.h: later passes read cur turned back by the rotation found
  // so far). `crop_camera`: the crop's pinhole intrinsics (CropFrameIntrinsics of the frames'
  // camera and input()); unused with one pass.
  std::vector<geometry::Pose3> Estimate(const std::vector<cv::Mat>& prev_bgr,
                                        const std::vector<cv::Mat>& cur_bgr,
                                        const CropIntrinsics& crop_camera, int passes);
  geometry::Pose3 Estimate(const cv::Mat& prev_bgr, const cv::Mat& cur_bgr);
  // The same on pre-cropped RGB uint8 crops (N x crop x crop x 3 each).
  std::vector<geometry::Pose3> EstimateCropped(const uint8_t* prev_rgb, const uint8_t* cur_rgb,
                                               int count);

  struct Impl;

 private:
  friend void ExportPoseNetwork(const std::filesystem::path&, const std::filesystem::path&, bool);
  PoseEstimator();
  std::unique_ptr<Impl> impl_;
};

// `bodyslam export`: writes the pose file of a training checkpoint's G_AB (atomically); with
// `torchscript`, also `<out stem>.torchscript.pt`, a TorchScript module loadable from Python
// (`torch.jit.load`) whose forward(prev, cur) takes [B, 3, crop, crop] RGB in [-1, 1] and returns
// [B, 4, 4] prev_from_cur matrices.
void ExportPoseNetwork(const std::filesystem::path& checkpoint, const std::filesystem::path& out,
                       bool torchscript);

}  // namespace bodyslam::models
