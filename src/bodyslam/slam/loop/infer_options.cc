#include "bodyslam/slam/loop/infer_options.h"

#include "bodyslam/core/error.h"

namespace bodyslam::slam {

void InferInputOptions::Visit(OptionVisitor& v) {
  v.Enum("on_bad_frame", on_bad_frame, kBadFramesNames,
         "A frame whose image cannot be read (missing, truncated, corrupt, another size): "
         "fail (stop with an error naming it), or skip (warn naming it, no trajectory line for "
         "it; the next good frame pairs with the previous good one; listed in the log, "
         "timing.json and OUT/skipped_frames.txt).");
}

void InferInputOptions::Check() const {}  // on_bad_frame is an enum: nothing to check

void PoseSourceOptions::Visit(OptionVisitor& v) {
  v.Enum("source", source, kPoseSourceKindNames,
         "cyclevo: the pose network of `checkpoint`; groundtruth: an oracle from "
         "groundtruth.txt (true rotations, true translation directions, wrong scale) for "
         "ablations and tests; feature: no network, the feature odometry's metric relative "
         "pose alone (needs depth).");
  v.Field("checkpoint", checkpoint,
          "Exported pose file (bodyslam export) or a training checkpoint (source: cyclevo).");
  v.Field("batch", batch, "Frame pairs per network call.");
  v.Enum("precision", precision, kPrecisionNames,
         "Pose network convolutions on the CPU: fp32, or bf16 (CPUs with AVX512-BF16; faster, "
         "poses change by bfloat16 rounding).");
  v.Field("passes", passes,
          "Pose network passes per pair (source: cyclevo): each after the first turns the current "
          "frame back by the rotation found so far and adds what the network still reads. 1 = "
          "the network once.");
  v.Field("groundtruth_scale", groundtruth_scale,
          "Oracle: network units per metre of its translations (a deliberately wrong scale).");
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
          "Per-frame rotation std (degrees) of the odometry, for the odometry edges' information.");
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
          "Fused frames whose depth (16-bit) and colour are kept for re-integration: the most "
          "recent ones; older ones stay as fused. -1 = all (memory grows with the sequence), "
          "0 = none (no re-integration).");
  v.Field("max_memory_mb", max_memory_mb,
          "TSDF memory cap (MB): beyond it no further frames are fused (a warning); 0 = no cap.");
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
  v.Field("depth_unit_m", depth_unit_m, "Metres per unit of the depth PNGs.");
  v.Field("write_cloud", write_cloud, "Write OUT/cloud.ply (the map's surface points).");
  v.Field("write_steps", write_steps,
          "Write OUT/steps.csv: per frame the pose source's and the measurement's relative "
          "pose and the step used (for measuring each input's error).");
  v.Field("write_report", write_report,
          "Write OUT/report.html (plots, errors against ground truth, depth samples, mesh "
          "preview, timing, 3D view).");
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
         "Translation of each step: ukf (CycleVO's translation fused with the metric "
         "measurement), measurement (the measurement alone; the scaled network translation "
         "where there is none), network (unscaled network translation).");
  v.Enum("scene_lengths", scene_lengths, kSceneLengthsNames,
         "Depth ranges, voxel size, largest step, keyframe spacing and depth PNG unit: fixed "
         "(the metres configured), or first_depth (from the first frame's depth map: median d, "
         "99th percentile p; e.g. max_depth 3 p, voxel d / 30; slam/loop/scene_lengths.h).");
  v.Field("scale_wait_frames", scale_wait_frames,
          "Frames held back (images and depth in memory) waiting for the first scale "
          "measurement; after this many without one the scale stays ukf.initial_scale (a "
          "warning) and the loop goes on. 0 = wait for ever.");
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
