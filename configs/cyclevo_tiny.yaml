# A tiny CycleVO for smoke tests and ablation dry runs: trains in a few minutes on 2 cores.
#   scripts/make_data.sh            # renders ../data/synth/ once (160x128, fx 90)
#   bodyslam train --config configs/cyclevo_tiny.yaml --out runs/tiny
# The objective is the paper's (eq. 1: adversarial + image cycle + pose cycle), so lambda2
# sweeps (`bodyslam ablate --sweep loss.lambda2=0,10`) ablate what the paper ablates. On our
# synthetic data that objective does not make M carry the motion (checkpoints/README.md, "Why");
# the recipe that does, used for checkpoints/cyclevo_synth.pt and tests/training/learning_test.cc:
#   --set model.translate=warp --set model.warp_focal=22.5 --set loss.pair_weight=10
#   --set loss.lambda1=0 --set loss.lambda2=0 --set loss.adversarial_weight=0
data:
  train: [../data/synth/train_0, ../data/synth/train_1, ../data/synth/train_2]
  val: [../data/synth/val_0]
  crop: 32
  # 160x128 frames become 40x32 first: the 32 crop then sees most of the field of view.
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
