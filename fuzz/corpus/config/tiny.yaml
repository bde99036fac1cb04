# A tiny CycleVO for smoke tests and ablation dry runs: trains in about a minute on 2 cores.
#   scripts/make_data.sh            # renders ../data/synth/ once
#   bodyslam train --config configs/cyclevo_tiny.yaml --out runs/tiny
data:
  train: [../data/synth/train_0]
  val: [../data/synth/val_0]
  crop: 32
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
loss:
  lambda1: 10.0
  lambda2: 10.0
train:
  batch_size: 4
  steps: 300
  seed: 0
  pool_size: 10
  sample_every: 100
  checkpoint_every: 100
  val_every: 100
runtime:
  threads: 2
