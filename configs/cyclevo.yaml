# CycleVO training at the paper's configuration (paper section 3.1; DESIGN.md "CycleVO").
#   bodyslam train --config configs/cyclevo.yaml --out runs/cyclevo \
#       --set data.train=[/videos/gastro_01.mp4,/videos/gastro_02.mp4,/frames/seq_03]
# Every key and its documentation: bodyslam train --config configs/cyclevo.yaml --print-config
# Relative paths here resolve against this file's folder; paths given with --set against the
# current directory.
data:
  # Unlabelled training video: any mix of video files (mp4, avi, ...; intrinsics beside them as
  # <video>.intrinsics.yaml) and sequence folders (rgb/ + intrinsics.yaml).
  train: [../data/synth/train_0, ../data/synth/train_1, ../data/synth/train_2]
  # Sequences with groundtruth.txt, scored every train.val_every steps (Sim3 ATE/RTE/RRE).
  val: [../data/synth/val_0]
  crop: 128          # centre crop, as in the paper
  step: 1            # consecutive frames
  augment: false
  workers: 2
loss:
  lambda1: 10.0      # image cycle
  lambda2: 10.0      # pose cycle (the ablation parameter: 0 switches it off)
train:
  batch_size: 4
  steps: 100000
  seed: 0
  lr: 0.0002
  sample_every: 500
  checkpoint_every: 1000
  val_every: 1000
  best_metric: ate
  conv3x3: winograd  # winograd (oneDNN F(4x4,3x3), ~2x faster steps) | direct (as PyTorch)
runtime:
  threads: 0         # 0 = all cores
  device: cpu
