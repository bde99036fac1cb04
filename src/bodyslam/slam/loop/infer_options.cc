#include "bodyslam/slam/loop/infer_options.h"

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

void InferInputOptions::Visit(OptionVisitor& v) {
  v.Enum(
      "on_bad_frame", on_bad_frame, kBadFramesNames,
      "A frame whose image cannot be read: fail (stop) or skip it.\n"
      "Unreadable: a missing, truncated or corrupt file, or a size other than the intrinsics'.\n"
      "fail: the run stops with an Error naming it (e.g. rgb/000009.png). skip: a warning\n"
      "naming it; the frame gets no trajectory line, depth PNG or map update, and the next good\n"
      "frame pairs with the previous good one (pose source, scale measurement and filter step\n"
      "span the gap). Skipped frames are listed in the log, in timing.json's skipped_frames\n"
      "and in OUT/skipped_frames.txt (one name per line).");
}

void InferInputOptions::Check() const {}  // on_bad_frame is an enum: nothing to check

void PoseSourceOptions::Visit(OptionVisitor& v) {
  v.Enum("source", source, kPoseSourceKindNames,
         "Where the relative poses come from: the network, a ground-truth oracle or features.\n"
         "cyclevo: the pose network of `checkpoint`.\n"
         "groundtruth: an oracle for ablations and tests from the sequence's groundtruth.txt: the\n"
         "true relative rotation (optionally perturbed) and the true translation direction with a\n"
         "wrong, drifting length, what a monocular network gives at best (groundtruth_* keys).\n"
         "feature: no network, the feature odometry alone (the scale estimator's full metric\n"
         "relative pose, R and t; where it gives no measurement the previous step's motion is\n"
         "repeated): the classical baseline of the benchmark. Needs a depth backend; fusion and\n"
         "ukf are then unused.");
  v.Field("checkpoint", checkpoint,
          "Exported pose file (bodyslam export) or a training checkpoint (source: cyclevo).\n"
          "Of a training checkpoint, G_AB's encoder + pose tail are used.");
  v.Field("batch", batch, "Frame pairs per network call.");
  v.Enum("precision", precision, kPrecisionNames,
         "Pose network convolutions on the CPU: fp32, or bf16 (opt-in, CPUs with AVX512-BF16).\n"
         "bf16 is faster (docs/performance.md); poses change by bfloat16 rounding.");
  v.Field("passes", passes,
          "Pose network passes per pair (source: cyclevo; 1 = the network once).\n"
          "Each after the first turns the current frame back by the rotation found so far (a\n"
          "homography of the crop's intrinsics) and adds the rotation the network still reads;\n"
          "the translation is the last pass's. Each pass costs one more network forward\n"
          "(models/posenet/pose_passes.h).");
  v.Field(
      "groundtruth_scale", groundtruth_scale,
      "Oracle: network units per metre of its translations (a deliberately wrong scale).\n"
      "The oracle's translation is u_k = groundtruth_scale * exp(w_k) * (1 + e_k) * L_k * dir_k\n"
      "with dir_k the true direction perturbed by groundtruth_direction_noise_deg,\n"
      "L_k = |t_k| (1 with groundtruth_direction_only), w_k a random walk of step\n"
      "groundtruth_scale_drift and e_k ~ N(0, groundtruth_length_noise).");
  v.Field("groundtruth_direction_only", groundtruth_direction_only,
          "Oracle: unit-length translations (the true direction only, no per-frame length).");
  v.Field("groundtruth_length_noise", groundtruth_length_noise,
          "Oracle: relative noise (sigma) of each translation's length.");
  v.Field("groundtruth_scale_drift", groundtruth_scale_drift,
          "Oracle: random-walk sigma of the log scale per frame (monocular scale drift).");
  v.Field("groundtruth_direction_noise_deg", groundtruth_direction_noise_deg,
          "Oracle: angular noise (sigma, degrees) of each translation's direction.");
  v.Field("groundtruth_rotation_noise_deg", groundtruth_rotation_noise_deg,
          "Oracle: angular noise (sigma, degrees) of each relative rotation.");
  v.Field("groundtruth_seed", groundtruth_seed, "Oracle: seed of its noise.");
}

void PoseSourceOptions::Check() const {
  if (source == PoseSourceKind::kCycleVo) {
    CheckOption(!checkpoint.empty(), "checkpoint",
                "is required for pose.source: cyclevo (an exported pose file)");
  }
  CHECK_OPTION_GE(batch, 1);
  CheckOption(passes >= 1 && passes <= 8, "passes", "must be 1 to 8");
  CHECK_OPTION_GT(groundtruth_scale, 0);
  CHECK_OPTION_GE(groundtruth_length_noise, 0);
  CHECK_OPTION_GE(groundtruth_scale_drift, 0);
  CHECK_OPTION_GE(groundtruth_direction_noise_deg, 0);
  CHECK_OPTION_GE(groundtruth_rotation_noise_deg, 0);
}

void GraphSectionOptions::Visit(OptionVisitor& v) {
  v.Field("enabled", enabled,
          "Keyframe pose graph (odometry + loop edges), optimised every optimize_every "
          "keyframes and at the end.");
  v.Field("optimize_every", optimize_every, "Optimise the graph every this many keyframes.");
  v.Field("odometry_rotation_sigma_deg", odometry_rotation_sigma_deg,
          "Per-frame rotation std (degrees) of the odometry, for the odometry edges' information.\n"
          "The odometry's rotation is CycleVO's. StepCovariance(ukf covariance, this) is chained\n"
          "over the frames between two keyframes (EdgeCovarianceAccumulator).");
  pose_graph.Visit(v);
  v.Section("loops", loops, "Loop detection by feature-verified revisits.");
}

void GraphSectionOptions::Check() const {
  CHECK_OPTION_GE(optimize_every, 1);
  CHECK_OPTION_GT(odometry_rotation_sigma_deg, 0);
  pose_graph.Check();
  CheckSection("loops", loops);
}

void MapSectionOptions::Visit(OptionVisitor& v) {
  v.Field("enabled", enabled,
          "TSDF map, mesh.ply, cloud.ply and preview.png (false = trajectory only, --no-map).");
  v.Enum("integrate", integrate, kIntegrateNames,
         "Frames fused into the TSDF: keyframes, or every frame (keeps every frame's depth "
         "and colour in memory for re-integration).");
  v.Field("reintegrate_translation", reintegrate_translation,
          "After a pose-graph update, re-integrate frames whose pose moved more than this "
          "(metres) ...");
  v.Field("reintegrate_rotation_deg", reintegrate_rotation_deg, "... or turned more than this.");
  v.Field("reintegrate_keep", reintegrate_keep,
          "Fused frames whose depth and colour are kept for re-integration (-1 = all, 0 = none).\n"
          "The most recent ones (keyframes with integrate: keyframes). -1: memory grows with the\n"
          "sequence, not with the map; 0: no re-integration. Depth is kept as 16 bits of\n"
          "max_depth / 65535 m (the frame is fused with that same quantised depth, so\n"
          "re-integration stays exact), colour as 8-bit BGR. Older frames stay in the map with\n"
          "the poses they were fused with (loop corrections move mostly the recent frames; the\n"
          "gauge is frame 0).");
  v.Field("max_memory_mb", max_memory_mb,
          "TSDF memory cap (MB, voxels + hash table); 0 = no cap.\n"
          "Beyond it no further frames are fused or re-integrated (one warning naming the frame);\n"
          "the trajectory goes on. A map bigger than the scene needs comes from wrong poses (e.g.\n"
          "no scale measurement: the camera path is in network units).");
  v.Field("preview_width", preview_width, "Width of preview.png in pixels; 0 = no preview.");
  tsdf.Visit(v);
}

void MapSectionOptions::Check() const {
  CHECK_OPTION_GE(reintegrate_translation, 0);
  CHECK_OPTION_GE(reintegrate_rotation_deg, 0);
  CheckOption(reintegrate_keep >= -1, "reintegrate_keep", "must be >= -1 (-1 = all, 0 = none)");
  CheckOption(max_memory_mb >= 0, "max_memory_mb", "must be >= 0 (0 = no cap)");
  CHECK_OPTION_GE(preview_width, 0);
  tsdf.Check();
}

void InferOutputOptions::Visit(OptionVisitor& v) {
  v.Field("write_depth", write_depth,
          "Write OUT/depth/<frame>.png (16-bit) and OUT/intrinsics.yaml (its depth_unit_m).");
  v.Field("depth_unit_m", depth_unit_m,
          "Metres per unit of the depth PNGs (at 1e-5, 0.655 m fits 16 bits).");
  v.Field("write_cloud", write_cloud, "Write OUT/cloud.ply (the map's surface points).");
  v.Field("write_steps", write_steps,
          "Write OUT/steps.csv, for measuring each input's error against ground truth.\n"
          "Per frame pair: the pose source's prev_from_cur (u, rotation vector), the measurement\n"
          "(z, rotation vector, inliers, RMSE) and the step the loop used. scripts/slam_eval.sh\n"
          "derives the ukf noise from it.");
  v.Field("write_report", write_report,
          "Write OUT/report.html (eval/run_report.h).\n"
          "Trajectory plots (and errors against ground truth), depth samples, mesh preview,\n"
          "per-stage timing and an interactive 3D view.");
}

void InferOutputOptions::Check() const { CHECK_OPTION_GT(depth_unit_m, 0); }

void InferOptions::Visit(OptionVisitor& v) {
  v.Section("input", input, "Frames of the sequence that cannot be used.");
  v.Section("pose", pose, "Relative poses: the CycleVO network or the ground-truth oracle.");
  v.Section("depth", depth, "Metric depth backend.");
  v.Section("scale", scale,
            "Metric translation from the pseudo-RGB-D pair (features + PnP, or dense RGB-D "
            "odometry).");
  v.Enum("fusion", fusion, kFusionNames,
         "Translation of each step (of M_k): ukf, measurement or network.\n"
         "ukf: the scale filter fusing CycleVO's translation with the metric measurement.\n"
         "measurement: the metric measurement alone where there is one, else the network\n"
         "translation times the last measured scale. network: the network's translation,\n"
         "unscaled (pose-only). depth.backend: none forces network.");
  v.Enum("scene_lengths", scene_lengths, kSceneLengthsNames,
         "How the lengths that depend on how far the scene is are set: fixed or first_depth.\n"
         "They are the depth ranges, voxel size, largest step, keyframe spacing and depth PNG\n"
         "unit. fixed: the metres configured. first_depth: from the first frame's depth map\n"
         "(median d, 99th percentile p; e.g. max_depth 3 p, voxel d / 30;\n"
         "slam/loop/scene_lengths.h), for depth sources of unknown range such as ZoeDepth on\n"
         "endoscopy. OUT/config.yaml holds the values used.");
  v.Field("scale_wait_frames", scale_wait_frames,
          "Frames held back waiting for the first scale measurement (0 = wait for ever).\n"
          "With fusion ukf / measurement, frames are held back with their images and depth until\n"
          "then, and then rescaled and mapped. After this many without one the scale stays\n"
          "ukf.initial_scale (a warning), the held frames go on to keyframes, graph and map, and\n"
          "the loop no longer waits. 0: the whole sequence may be held in memory.");
  v.Section("ukf", ukf, "The scale filter (docs/architecture.md, 'The scale filter').");
  v.Section("keyframes", keyframes, "Keyframe selection.");
  v.Section("graph", graph, "Keyframe pose graph and loop closure.");
  v.Section("map", map, "TSDF fusion and meshing (map.voxel_size in metres).");
  v.Section("output", output, "What infer writes besides trajectory.txt.");
  v.Section("runtime", runtime, "Threads, device and logging.");
}

void InferOptions::Check() const {
  CheckSection("input", input);
  CheckSection("pose", pose);
  CheckSection("depth", depth);
  CheckSection("scale", scale);
  CheckOption(scale_wait_frames >= 0, "scale_wait_frames", "must be >= 0 (0 = wait for ever)");
  CheckSection("ukf", ukf);
  CheckSection("keyframes", keyframes);
  CheckSection("graph", graph);
  CheckSection("map", map);
  CheckSection("output", output);
  CheckSection("runtime", runtime);
  if (pose.source == PoseSourceKind::kFeature) {
    CheckOption(depth.backend != depth::Backend::kNone, "pose.source",
                "is feature (the feature odometry alone), which needs metric depth: choose a "
                "depth backend (depth.backend)");
  }
  if (PoseOnly()) {
    CheckOption(!map.enabled, "depth.backend",
                "is none (no depth), but the map needs depth: set map.enabled: false (--no-map) "
                "for the pose-only mode, or choose a depth backend");
  }
}

}  // namespace bodyslam::slam
