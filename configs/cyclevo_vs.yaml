# CycleVO with the view-synthesis objective ("vs"): the preset that learns pose from unlabelled
# video (docs/cyclevo_training.md). The pose network P (paper architecture at mid size) predicts
# prev_from_cur; the translate step G is the inverse warp of the real neighbouring frame with the
# frames' own depth (model.translate: depth) and intrinsics, and the loss is monodepth2's
# photometric SSIM + L1 with auto-masking over 3 scales. The paper's terms (lambda1 image cycle,
# lambda2 pose cycle, adversarial) stay available on top; all are 0 here.
#   scripts/make_vs_data.sh                       # data/synth_vs (train seeds 101-112, val 121-123)
#   bodyslam train --config configs/cyclevo_vs.yaml --out runs/cyclevo_vs
#   bodyslam export --checkpoint runs/cyclevo_vs/best.pt --out checkpoints/cyclevo_synth.pt
# Mid size: trains on a 2-core CPU in under 2 hours (18 minutes beside a second run). configs/
# cyclevo_vs_paper.yaml is the same objective at the paper's size (crop 128, widths 64/128/256)
# for a bigger machine.
data:
  train: [../data/synth_vs/train_0, ../data/synth_vs/train_1, ../data/synth_vs/train_2,
          ../data/synth_vs/train_3, ../data/synth_vs/train_4, ../data/synth_vs/train_5,
          ../data/synth_vs/train_6, ../data/synth_vs/train_7, ../data/synth_vs/train_8,
          ../data/synth_vs/train_9, ../data/synth_vs/train_10, ../data/synth_vs/train_11]
  val: [../data/synth_vs/val_0, ../data/synth_vs/val_1, ../data/synth_vs/val_2]
  crop: 96
  # The shorter side to 96 px first: 160x128 (fx 90) and 320x256 (fx 180) frames give the same
  # crop, fx 67.5 (the crop intrinsics come from each sequence's intrinsics.yaml).
  resize_shorter: 96
  step: 1
  # Every pair also reversed: the network sees the scope withdraw as often as advance. Without it,
  # every network trained here predicted an advance on every withdrawing pair (the view-synthesis
  # loss leaves a wrong-way step at the no-motion error, so nothing pulls it back).
  reverse: true
  augment: true        # flip (frames, depth and principal point together) + brightness jitter
  depth: sequence      # each sequence's depth/ maps
  workers: 1
model:
  # Mid size: the paper's layers at a quarter of its widths (64/128/256, pose conv 512).
  encoder_widths: [16, 32, 64]
  pose_conv_width: 128
  pose_hidden: 128
  pose_pool: moments   # the average and its first moments in x and y
  # The pair's dense optical flow (DenseFlow, a Lucas-Kanade solve) as two more input channels:
  # the network reads the sub-pixel motion of smooth tissue, a roll above all.
  flow_input: true
  translate: depth
  translation_unit_m: 0.01   # the network predicts centimetres
loss:
  lambda1: 0.0
  lambda2: 0.0
  adversarial_weight: 0.0
  photometric_weight: 1.0
  ssim_weight: 0.85
  photometric_scales: 3
  automask: true
  gain_compensation: true
train:
  batch_size: 8
  steps: 4000
  seed: 0
  lr: 0.0002
  beta1: 0.9
  decay_start: 2700
  sample_every: 500
  checkpoint_every: 250
  val_every: 250
  best_metric: ate
runtime:
  threads: 1           # one core for the network, one for the data loader
