// The config of `bodyslam infer` (configs/infer.yaml): the root Options of the SLAM frame loop.
// Sections: input, pose, depth, scale, fusion, ukf, keyframes, graph (+ graph.loops), map, output,
// runtime.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "bodyslam/core/options.h"
#include "bodyslam/core/precision.h"
#include "bodyslam/core/runtime_options.h"
#include "bodyslam/depth/depth_backend.h"
#include "bodyslam/models/posenet/pose_passes.h"
#include "bodyslam/slam/filter/options.h"
#include "bodyslam/slam/graph/keyframes.h"
#include "bodyslam/slam/graph/loop_detector.h"
#include "bodyslam/slam/graph/pose_graph.h"
#include "bodyslam/slam/map/tsdf_volume.h"
#include "bodyslam/slam/odometry/scale_estimator.h"

namespace bodyslam::slam {

enum class BadFrames { kFail, kSkip };
inline constexpr EnumName<BadFrames> kBadFramesNames[] = {{"fail", BadFrames::kFail},
                                                          {"skip", BadFrames::kSkip}};

enum class PoseSourceKind { kCycleVo, kGroundTruth, kFeature };
inline constexpr EnumName<PoseSourceKind> kPoseSourceKindNames[] = {
    {"cyclevo", PoseSourceKind::kCycleVo},
    {"groundtruth", PoseSourceKind::kGroundTruth},
    {"feature", PoseSourceKind::kFeature}};

enum class Integrate { kKeyframes, kAll };
inline constexpr EnumName<Integrate> kIntegrateNames[] = {{"keyframes", Integrate::kKeyframes},
                                                          {"all", Integrate::kAll}};

enum class Fusion { kUkf, kMeasurement, kNetwork };
inline constexpr EnumName<Fusion> kFusionNames[] = {
    {"ukf", Fusion::kUkf}, {"measurement", Fusion::kMeasurement}, {"network", Fusion::kNetwork}};

enum class SceneLengths { kFixed, kFirstDepth };
inline constexpr EnumName<SceneLengths> kSceneLengthsNames[] = {
    {"fixed", SceneLengths::kFixed}, {"first_depth", SceneLengths::kFirstDepth}};

// Section `input`: what the loop does with frames of the sequence it cannot use.
struct InferInputOptions {
  BadFrames on_bad_frame = BadFrames::kFail;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// Where the relative poses come from (section `pose`).
struct PoseSourceOptions {
  PoseSourceKind source = PoseSourceKind::kCycleVo;
  std::filesystem::path checkpoint;
  int batch = 8;
  Precision precision = Precision::kFp32;
  int passes = models::kDefaultPosePasses;

  double groundtruth_scale = 10.0;
  bool groundtruth_direction_only = false;
  double groundtruth_length_noise = 0.0;
  double groundtruth_scale_drift = 0.0;
  double groundtruth_direction_noise_deg = 0.0;
  double groundtruth_rotation_noise_deg = 0.0;
  int64_t groundtruth_seed = 0;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// Section `graph`: keyframe pose graph (PoseGraphOptions' keys inline) and loop detection.
struct GraphSectionOptions {
  bool enabled = true;
  int optimize_every = 10;
  double odometry_rotation_sigma_deg = 0.3;
  PoseGraphOptions
      pose_graph;             // the solver's keys, directly under `graph` (loop_loss, window, ...)
  LoopDetectorOptions loops;  // `graph.loops`

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// Section `map`: TSDF fusion (TsdfOptions' keys inline: voxel_size, truncation, ...).
struct MapSectionOptions {
  bool enabled = true;
  Integrate integrate = Integrate::kKeyframes;
  double reintegrate_translation = 1e-4;
  double reintegrate_rotation_deg = 0.05;
  int reintegrate_keep = 300;
  double max_memory_mb = 4096;
  int preview_width = 800;
  TsdfOptions tsdf;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct InferOutputOptions {
  bool write_depth = true;
  double depth_unit_m = 1e-5;
  bool write_cloud = true;
  bool write_steps = false;
  bool write_report = true;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct InferOptions {
  InferInputOptions input;
  PoseSourceOptions pose;
  depth::DepthOptions depth;
  ScaleEstimatorOptions scale;
  Fusion fusion = Fusion::kUkf;
  int scale_wait_frames = 300;
  SceneLengths scene_lengths = SceneLengths::kFixed;
  UkfOptions ukf;
  KeyframeOptions keyframes;
  GraphSectionOptions graph;
  MapSectionOptions map;
  InferOutputOptions output;
  RuntimeOptions runtime;

  void Visit(bodyslam::OptionVisitor& v);
  // ConfigError naming the key, e.g. `depth.backend` when it is none while map.enabled.
  void Check() const;
  // True in pose-only mode (depth.backend: none): no scale, filter, graph or map.
  bool PoseOnly() const { return depth.backend == depth::Backend::kNone; }
};

}  // namespace bodyslam::slam
