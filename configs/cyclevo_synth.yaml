# The configuration that trained the shipped checkpoints/cyclevo_synth.pt (see
# checkpoints/README.md): a reduced CycleVO on synthetic colon sequences from `bodyslam synth`.
#   scripts/make_data.sh 200 160 128
#   bodyslam train --config configs/cyclevo_synth.yaml --out runs/cyclevo_synth
#   bodyslam export --checkpoint runs/cyclevo_synth/best.pt --out checkpoints/cyclevo_synth.pt
data:
  train: [../data/synth/train_0, ../data/synth/train_1, ../data/synth/train_2]
  val: [../data/synth/val_0]
  crop: 64
  # Frames are brought to a shorter side of 128 px first, so 320x256 inference frames see the
  # same field of view as the 160x128 training frames.
  resize_shorter: 128
  step: 1
  workers: 1
model:
  encoder_widths: [16, 32, 64]
  residual_blocks: 3
  pose_conv_width: 64
  pose_hidden: 64
  discriminator:
    base_width: 16
    n_layers: 2
loss:
  lambda1: 10.0
  lambda2: 10.0
train:
  batch_size: 4
  steps: 600
  seed: 0
  pool_size: 50
  sample_every: 100
  checkpoint_every: 100
  val_every: 100
  best_metric: ate
runtime:
  threads: 2
