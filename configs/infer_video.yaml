# The SLAM loop on your own endoscopy video (README "Run it on your own video"):
#   scripts/get_weights.sh                      # ZoeD_M12_N.pt into checkpoints/ (once)
#   bodyslam infer --config configs/infer_video.yaml --sequence colon.mp4 --out OUT
# with colon.intrinsics.yaml (or intrinsics.yaml) beside the video, or --intrinsics FILE.
# Depth comes from ZoeDepth, not from the sequence, and the lengths that depend on how far the
# scene is are taken from the first frame's depth (scene_lengths: first_depth). Every key not
# written here has its default: bodyslam infer --config configs/infer_video.yaml --print-config.
# Relative paths resolve against this file's folder.
pose:
  source: cyclevo
  checkpoint: ../checkpoints/cyclevo_synth.pt
depth:
  backend: zoe
  # The official ZoeD_N checkpoint (indoor scenes), from scripts/get_weights.sh; or --depth-weights.
  weights: ../checkpoints/ZoeD_M12_N.pt
  zoe:
    # One network pass per frame; true averages with the mirrored frame (twice the time).
    flip_aug: false
# ZoeD_N was trained on rooms: on endoscopy its depths have the right shape but not the right
# metres (often metres where the scene is centimetres). The scale filter takes whatever unit the
# depth has (it starts from the first measurement), so trajectory, map and depth PNGs come out in
# ZoeDepth's unit: scale them with one known length (e.g. an instrument's width), or compare
# after a Sim3 alignment. The depth range, voxel size, largest step and keyframe spacing follow
# the first frame's depth (slam/loop/scene_lengths.h; OUT/config.yaml holds the values used).
scene_lengths: first_depth
scale:
  # The dense tracker on intensity alone, with ZoeDepth's depth of the keyframe: a network's depth
  # changes from frame to frame by a few per cent, which the depth term (terms: both, the default
  # with exact depth) would read as motion. On synthetic sequences whose depth maps were given
  # such errors (5 % per-frame scale, 5 % tilt: docs/slam_results.md) it is 5-10x better than
  # ORB + PnP and 1.4-2.5x better than both terms.
  method: dense
  dense:
    terms: photometric
fusion: ukf
map:
  enabled: true
  integrate: keyframes
output:
  write_depth: true
runtime:
  threads: 0
  device: cpu            # cuda needs a LibTorch CUDA build (README "GPU")
