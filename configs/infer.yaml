# The SLAM loop: bodyslam infer --config configs/infer.yaml --sequence SEQ|VIDEO --out OUT
# Every key and its default: bodyslam infer --config configs/infer.yaml --print-config
# Relative paths resolve against this file's folder. All lengths in metres.
pose:
  # cyclevo (the pose network) | groundtruth (oracle from groundtruth.txt, for ablations)
  source: cyclevo
  # Exported pose file (bodyslam export) or a training checkpoint.
  checkpoint: ../checkpoints/cyclevo_synth.pt
  batch: 8               # frame pairs per network call
depth:
  # zoe | torchscript | sequence | none (none = pose-only mode: needs map.enabled: false).
  # `sequence` reads the sequence's own depth/ maps (oracle depth) until ZoeDepth is built;
  # zoe and torchscript need `weights:` (the ZoeD_M12_*.pt file / a torch.jit.save file).
  backend: sequence
scale:
  method: orb            # orb | sift (features + PnP RANSAC) | rgbd (dense RGB-D odometry)
  max_depth: 0.3
# ukf (fuse CycleVO's translation with the metric measurement) | measurement | network
fusion: ukf
ukf:
  model: scale           # scale (state [t, log s]) | paper (state t)
keyframes:
  min_translation: 0.004
  min_rotation_deg: 5.0
  max_interval: 15
graph:
  enabled: true
  optimize_every: 10     # keyframes between pose-graph optimisations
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
output:
  write_depth: true      # OUT/depth/NNNNNN.png
runtime:
  threads: 0             # 0 = all cores
  device: cpu
