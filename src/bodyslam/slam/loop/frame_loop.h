// The SLAM frame loop of `bodyslam infer` (paper section 3.3; docs/architecture.md).
//
// For frame 0: identity pose, depth, keyframe 0 (the pose graph's gauge), TSDF integration. For
// each frame k > 0:
//   1. pose:  prev_from_cur (R_k, u_k) from the pose source (CycleVO, batched pose.batch pairs per
//             call, or the ground-truth oracle); u_k in network units;
//   2. depth: metric depth of frame k from the depth backend (written to OUT/depth/);
//   3. scale: ScaleEstimator on (frame k-1 + its depth, frame k + its depth): a metric
//             prev_from_cur translation z_k with its quality, or no measurement;
//   4. ukf:   ScaleFilter::Step(u_k, z_k) -> t_k (fusion: ukf), or t_k = z_k (fusion:
//             measurement; where there is no z_k, u_k times the last measured |z|/|u|), or
//             t_k = u_k (fusion: network; forced in pose-only mode). R_k: CycleVO's, or with
//             ukf.rotation: fused (fusion: ukf) CycleVO's and the measured rotation combined by
//             FuseRotation (filter/rotation_fusion.h, F9). pose.source: feature skips the network:
//             M_k is the measurement's full pose (the previous M_k again where there is none);
//   5. M_k = [R_k, t_k];  world_from_cam_k = world_from_cam_{k-1} M_k, rotation re-projected onto
//             SO(3);
//   6. keyframes: KeyframeSelector; each keyframe becomes a pose-graph node with an odometry edge
//             from the previous keyframe (the chained M's, information from the chained UKF
//             covariances and graph.odometry_rotation_sigma_deg) and loop edges from the
//             LoopDetector; the graph is optimised every graph.optimize_every keyframes, when a
//             loop is found, and at the end. After an optimisation every frame's pose is its
//             keyframe's new pose times its fixed pose relative to that keyframe (its anchor: the
//             last keyframe at or before it), and integrated frames that moved are re-integrated
//             (TsdfVolume::Reintegrate);
//   7. tsdf:  the frame (map.integrate: all) or keyframe (keyframes) is fused with its pose.
// At the end: marching cubes -> mesh.ply, surface points -> cloud.ply, preview.png.
// Bounded memory: frames waiting for the first scale are capped (scale_wait_frames), the frames
// kept for re-integration are the last map.reintegrate_keep (16-bit depth), the loop detector
// keeps a keyframe that closed a loop only with graph.loops.store_closed, and the TSDF stops
// growing at map.max_memory_mb; what remains per frame is a pose and a few indices.
// Bad frames (input.on_bad_frame): fail stops naming the frame; skip leaves it out (see
// InferInputOptions).
// Pose-only mode (depth.backend: none, map.enabled: false): steps 2-4 and 6-7 are skipped and
// the trajectory is in the pose source's units (unscaled), as the log says.
//
// OUT: trajectory.txt (TUM world_from_cam; world = the first camera, first pose identity;
// timestamps Sequence::Timestamp), depth/NNNNNN.png + intrinsics.yaml (output.write_depth),
// mesh.ply, cloud.ply, preview.png (map.enabled), timing.json, config.yaml, log.txt,
// skipped_frames.txt (only when frames were skipped), and with
// output.write_steps steps.csv (one row per frame pair k = 1..n-1: the pose source's u and
// rotation vector, the measurement's z and rotation vector with inliers and RMSE, the M_k used,
// the filter's scale; rotation vectors = axis * angle in radians of the prev_from_cur rotation).
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "bodyslam/io/trajectory.h"
#include "bodyslam/slam/loop/infer_options.h"

namespace bodyslam::slam {

struct InferSummary {
  int frames = 0;
  double seconds = 0;  // wall time of the whole run
  double fps = 0;
  int measurements = 0;  // frames with a metric scale measurement
  int depth_frames = 0;  // frames whose depth was computed (scale.every, keyframes)
  int keyframes = 0;
  int loop_edges = 0;      // loop edges added to the graph
  int optimizations = 0;   // pose-graph optimisations
  int reintegrations = 0;  // frames re-integrated after optimisations
  size_t mesh_vertices = 0, mesh_triangles = 0;
  io::Trajectory trajectory;  // as written to trajectory.txt (no line for a skipped frame)
  // Frames skipped by input.on_bad_frame: skip, by index and by name (`rgb/000009.png`).
  std::vector<size_t> skipped;
  std::vector<std::string> skipped_names;
  // What the loop holds in memory (timing.json's "memory"): at the end, and the peaks.
  size_t tsdf_blocks = 0;
  double tsdf_mb = 0;
  size_t stored_frames = 0,
         peak_stored_frames = 0;  // kept for re-integration (map.reintegrate_keep)
  double stored_mb = 0;
  size_t peak_pending_frames = 0;  // held back waiting for the first scale (scale_wait_frames)
  size_t frames_not_fused_unscaled = 0;  // map frames left out: no scale measurement yet
  size_t loop_candidates = 0;  // keyframes the loop detector keeps (graph.loops.store_closed)
  // scene_lengths: first_depth: the first depth map's median and 99th percentile (0 otherwise).
  double scene_depth_median_m = 0, scene_depth_p99_m = 0;
  // Frame indices (old, new) of every loop edge added to the graph.
  std::vector<std::pair<size_t, size_t>> loop_frames;
};

// Runs the loop on a sequence folder or video (`intrinsics` as for io::Sequence::Open) and writes
// OUT (created). Options are checked first (ConfigError). Errors about a frame name its file
// (`rgb/000017.png`). Writes config.yaml (the resolved options) before the first frame.
InferSummary RunInfer(const InferOptions& options, const std::filesystem::path& sequence,
                      const std::filesystem::path& out,
                      const std::filesystem::path& intrinsics = {});

// The stage names of timing.json, in order.
inline constexpr const char* kInferStages[] = {"pose",      "depth", "scale", "ukf",
                                               "posegraph", "tsdf",  "mesh",  "io"};

}  // namespace bodyslam::slam
