# The configuration that trained the previous checkpoints/cyclevo_synth.pt (2026-12-12; the
# shipped one is now configs/cyclevo_vs.yaml's, see checkpoints/README.md): configs/cyclevo_tiny.yaml's
# network with translate mode `warp` + the paired loss (forward translation only), 600 steps.
#   scripts/make_data.sh 200 160 128
#   bodyslam train --config configs/cyclevo_synth.yaml --out runs/cyclevo_synth
#   bodyslam export --checkpoint runs/cyclevo_synth/checkpoints/last.pt --out checkpoints/cyclevo_synth.pt
data:
  train: [../data/synth/train_0, ../data/synth/train_1, ../data/synth/train_2]
  val: [../data/synth/val_0]
  crop: 32
  # Frames are brought to a shorter side of 32 px first, so 320x256 inference frames (fx 180)
  # see the same field of view as the 160x128 training frames (fx 90).
  resize_shorter: 32
  step: 1
  workers: 1
model:
  encoder_widths: [8, 16, 32]
  residual_blocks: 2
  pose_conv_width: 32
  pose_hidden: 32
  discriminator:
    base_width: 8
    n_layers: 2
  translate: warp
  warp_focal: 22.5   # fx 90 of the 160x128 frames, scaled by resize_shorter (32 / 128)
loss:
  lambda1: 0.0
  lambda2: 0.0
  adversarial_weight: 0.0
  pair_weight: 10.0
train:
  batch_size: 4
  steps: 600
  seed: 0
  pool_size: 10
  sample_every: 100
  checkpoint_every: 100
  val_every: 100
  best_metric: ate
runtime:
  threads: 1
