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
  // A frame whose image cannot be read (missing, truncated or corrupt file, a size other than the
  // intrinsics'): fail (the run stops with an Error naming it, e.g. `rgb/000009.png`), or skip
  // (a warning naming it; the frame gets no trajectory line, depth PNG or map update, the next
  // good frame is paired with the previous good one: pose source, scale measurement and filter
  // step span the gap; the skipped frames are listed in the log, in timing.json's
  // skipped_frames and in OUT/skipped_frames.txt, one name per line).
  BadFrames on_bad_frame = BadFrames::kFail;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// Where the relative poses come from (section `pose`).
struct PoseSourceOptions {
  // cyclevo: the pose network of `checkpoint`. groundtruth: an oracle for ablations and tests,
  // built from the sequence's groundtruth.txt: the true relative rotation (optionally perturbed)
  // and the true translation DIRECTION with a wrong, drifting length, i.e. what a monocular
  // network gives at best (see groundtruth_* below). feature: no network at all, the feature
  // odometry alone (the scale estimator's full metric relative pose, R and t; where it gives no
  // measurement the previous step's motion is repeated): the classical baseline of the
  // benchmark. Needs a depth backend; `fusion` and `ukf` are then unused.
  PoseSourceKind source = PoseSourceKind::kCycleVo;
  // Exported pose file (`bodyslam export`) or training checkpoint (G_AB's encoder + pose tail).
  std::filesystem::path checkpoint;
  int batch = 8;  // frame pairs per network call
  // Convolution precision of the pose network on the CPU: fp32, or bf16 (opt-in, CPUs with
  // AVX512-BF16: about 2.6x less CPU time, poses change by bf16 rounding; docs/performance.md).
  Precision precision = Precision::kFp32;
  // Network passes per pair (models/posenet/pose_passes.h): each pass after the first turns the
  // current frame back by the rotation found so far (a homography of the crop's intrinsics) and
  // adds the rotation the network still reads; the translation is the last pass's. 1 = the
  // network once. Each pass costs one more network forward.
  int passes = models::kDefaultPosePasses;

  // --- source: groundtruth. The translation given to the loop is
  // u_k = groundtruth_scale * exp(w_k) * (1 + e_k) * L_k * dir_k, with dir_k the true direction
  // perturbed by groundtruth_direction_noise_deg, L_k = |t_k| (or 1 with direction_only),
  // w_k a random walk of step groundtruth_scale_drift, e_k ~ N(0, groundtruth_length_noise).
  double groundtruth_scale = 10.0;          // network units per metre (a deliberately wrong scale)
  bool groundtruth_direction_only = false;  // drop the true per-frame length (L_k = 1)
  double groundtruth_length_noise = 0.0;    // relative per-frame length noise (sigma)
  double groundtruth_scale_drift = 0.0;     // random-walk sigma of log scale per frame
  double groundtruth_direction_noise_deg = 0.0;
  double groundtruth_rotation_noise_deg = 0.0;
  int64_t groundtruth_seed = 0;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

// Section `graph`: keyframe pose graph (PoseGraphOptions' keys inline) and loop detection.
struct GraphSectionOptions {
  bool enabled = true;
  int optimize_every = 10;  // the frame loop optimises the graph every this many keyframes
  // Per-frame rotation standard deviation (degrees) of the odometry (CycleVO's rotation), for the
  // odometry edges' information: StepCovariance(ukf covariance, this) chained over the frames
  // between two keyframes (EdgeCovarianceAccumulator).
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
  // After a pose-graph update, frames whose pose moved more than this are re-integrated.
  double reintegrate_translation = 1e-4;  // metres
  double reintegrate_rotation_deg = 0.05;
  // Frames fused into the TSDF whose depth and colour are kept for re-integration after
  // pose-graph updates: the most recent ones (keyframes with integrate: keyframes), depth stored
  // as 16 bits of max_depth / 65535 m (the frame is fused with that same quantised depth, so
  // re-integration stays exact), colour as 8-bit BGR. Older frames stay in the map with the
  // poses they were fused with (loop corrections move mostly the recent frames; the gauge is
  // frame 0). -1 = keep all (memory grows with the sequence, not with the map), 0 = keep none
  // (no re-integration).
  int reintegrate_keep = 300;
  // Cap of the TSDF's memory (voxels + hash table, MB): once the volume holds more, no further
  // frames are fused or re-integrated (one warning naming the frame); the trajectory goes on.
  // A map bigger than the scene needs comes from wrong poses (e.g. no scale measurement: the
  // camera path is in network units). 0 = no cap.
  double max_memory_mb = 4096;
  int preview_width = 800;  // preview.png width (0 = no preview)
  TsdfOptions tsdf;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct InferOutputOptions {
  bool write_depth = true;     // OUT/depth/<frame>.png (16-bit) and OUT/intrinsics.yaml
  double depth_unit_m = 1e-5;  // metres per depth PNG unit (0.655 m fits 16 bits)
  bool write_cloud = true;     // OUT/cloud.ply
  // OUT/steps.csv: per frame pair the pose source's prev_from_cur (u, rotation vector), the
  // measurement (z, rotation vector, inliers, RMSE) and the step the loop used, for measuring
  // each input's error against ground truth (scripts/slam_eval.sh derives the ukf noise from it).
  bool write_steps = false;
  // OUT/report.html: trajectory plots (and errors against ground truth), depth samples, mesh
  // preview, per-stage timing and an interactive 3D view (eval/run_report.h).
  bool write_report = true;

  void Visit(bodyslam::OptionVisitor& v);
  void Check() const;
};

struct InferOptions {
  InferInputOptions input;
  PoseSourceOptions pose;
  depth::DepthOptions depth;
  ScaleEstimatorOptions scale;
  // How the translation of M_k is formed: ukf (the scale filter fusing CycleVO's translation with
  // the metric measurement), measurement (the metric measurement alone where there is one, else
  // the network translation times the last measured scale), network (the network's translation,
  // unscaled: pose-only). depth.backend: none forces network.
  Fusion fusion = Fusion::kUkf;
  // Until the first scale measurement (fusion ukf / measurement) frames are held back with their
  // images and depth, then rescaled and mapped. When none has come after this many frames, the
  // scale stays ukf.initial_scale (a warning), the held frames go on to keyframes, graph and map,
  // and the loop no longer waits. 0 = wait for ever (the whole sequence may be held in memory).
  int scale_wait_frames = 300;
  // The lengths that depend on how far the scene is (depth ranges, voxel size, largest step,
  // keyframe spacing, the depth PNGs' unit): fixed (the metres configured), or first_depth (set
  // from the first frame's depth map, for depth sources of unknown range such as ZoeDepth on
  // endoscopy; the rules: scene_lengths.h). OUT/config.yaml holds the values used.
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
