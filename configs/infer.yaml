# The SLAM loop: bodyslam infer --config configs/infer.yaml --sequence SEQ|VIDEO --out OUT
# Every key and its default: bodyslam infer --config configs/infer.yaml --print-config
# Relative paths resolve against this file's folder. All lengths in metres.
pose:
  # cyclevo (the pose network) | groundtruth (oracle from groundtruth.txt, for ablations)
  source: cyclevo
  # Exported pose file (bodyslam export) or a training checkpoint.
  checkpoint: ../checkpoints/cyclevo_synth.pt
  batch: 8               # frame pairs per network call
  precision: fp32        # fp32 | bf16 (AVX512-BF16 CPUs: ~2.6x less CPU, poses within bf16 rounding)
  # Network passes per pair: 2 reads the pair again with the current frame turned back by the
  # rotation found (pitch / yaw gain 0.85 -> 1.0, lower RRE, ATE both ways; twice the network
  # time). docs/cyclevo_training.md, "Passes".
  passes: 1
depth:
  # zoe | torchscript | sequence | none (none = pose-only mode: needs map.enabled: false).
  # `sequence` reads the sequence's own depth/ maps (oracle depth: the synthetic benchmark);
  # zoe and torchscript need `weights:` (the ZoeD_M12_*.pt file from scripts/get_weights.sh / a
  # torch.jit.save file). A user's own video: configs/infer_video.yaml.
  backend: sequence
  zoe:
    precision: fp32      # fp32 | bf16 (AVX512-BF16 CPUs: BEiT + decoder in bfloat16, depth within ~2 %)
scale:
  # dense: direct alignment of intensity (with the exposure and light falloff estimated per pair)
  # and depth, frame to keyframe (slam/odometry/dense_alignment.h); orb | sift: features + PnP
  # RANSAC; rgbd: OpenCV's dense RGB-D odometry.
  method: dense
  max_depth: 0.3
# ukf (fuse CycleVO's translation with the metric measurement) | measurement | network
fusion: ukf
ukf:
  model: scale           # scale (state [t, log s]) | paper (state t)
  # measured: the feature odometry's rotation where there is a measurement, CycleVO's elsewhere
  # (the shipped network predicts almost no rotation, a slowly varying bias that a per-frame
  # weighting turns into drift: docs/slam_results.md); fused: CycleVO's rotation combined with
  # the feature odometry's by their noise (filter/rotation_fusion.h); network: CycleVO's
  # rotation as it is (DESIGN.md's translation-only formulation).
  rotation: measured
  # Measurements whose innovation exceeds this chi-square (3 dof; 7.81 = 95 %) are not fused.
  gate_chi2: 7.81
  # Noise levels of both inputs: estimated online, per sequence, from the inputs themselves
  # (filter/adaptive_noise.h): the measurement's from its own second differences, CycleVO's (its
  # translation, and its rotation where it is fused) by matching the innovations, with fading
  # memory (ukf.forgetting) and restarts when they change. No per-camera or per-network constant.
  # `fixed` uses ukf.translation_sigma_*, measurement_sigma, *rotation_sigma_deg instead.
  noise: adaptive
  # After this many measurements in a row rejected by the gate, the filter restarts from the
  # measurement (a wrong prediction must not lock correct measurements out).
  max_rejections: 5
keyframes:
  min_translation: 0.004
  min_rotation_deg: 5.0
  max_interval: 15
graph:
  enabled: true
  optimize_every: 10     # keyframes between pose-graph optimisations
  # Periodic optimisations move only the newest 100 keyframes (older ones are held), so their cost
  # does not grow with the sequence; a loop closure and the end of the sequence optimise them all.
  window: 100
  loops:
    enabled: true
    # Search revisits only among keyframes within this distance (by the current estimates):
    # appearance-only search over all keyframes costs ~130 ms per frame at 150 frames (320x256).
    max_search_distance: 0.05
map:
  enabled: true          # false = trajectory only (--no-map)
  voxel_size: 0.001      # 1 mm
  integrate: keyframes   # keyframes | all
  max_depth: 0.3
input:
  on_bad_frame: fail     # fail | skip (an unreadable frame is left out and listed in skipped_frames.txt)
# Frames held (image + depth) until the first scale measurement; then the loop goes on without
# one (and fuses nothing into the map until a measurement comes: the map is metric).
scale_wait_frames: 300
output:
  write_depth: true      # OUT/depth/NNNNNN.png
runtime:
  threads: 0             # 0 = all cores
  device: cpu
