# CycleVO with the view-synthesis objective ("vs"): the preset that learns pose from unlabelled
# video (docs/cyclevo_training.md). The pose network P (paper architecture at mid size) predicts
# prev_from_cur; the translate step G is the inverse warp of the real neighbouring frame with the
# frames' own depth (model.translate: depth) and intrinsics, and the loss is monodepth2's
# photometric SSIM + L1 with auto-masking over 3 scales. The paper's terms (lambda1 image cycle,
# lambda2 pose cycle, adversarial) stay available on top; all are 0 here.
#   scripts/make_vs_data.sh                       # data/synth_vs (seeds 101-106, val 121)
#   bodyslam train --config configs/cyclevo_vs.yaml --out runs/cyclevo_vs
#   bodyslam export --checkpoint runs/cyclevo_vs/best.pt --out checkpoints/cyclevo_synth.pt
# Mid size: trains on a 2-core CPU in under 2 hours. configs/cyclevo_vs_paper.yaml is the same
# objective at the paper's size (crop 128, widths 64/128/256) for a bigger machine.
data:
  train: [../data/synth_vs/train_0, ../data/synth_vs/train_1, ../data/synth_vs/train_2,
          ../data/synth_vs/train_3, ../data/synth_vs/train_4, ../data/synth_vs/train_5]
  val: [../data/synth_vs/val_0]
  crop: 96
  # The shorter side to 96 px first: 160x128 (fx 90) and 320x256 (fx 180) frames give the same
  # crop, fx 67.5 (the crop intrinsics come from each sequence's intrinsics.yaml).
  resize_shorter: 96
  step: 1
  augment: true        # flip (frames, depth and principal point together) + brightness jitter
  depth: sequence      # each sequence's depth/ maps
  workers: 1
model:
  encoder_widths: [32, 64, 128]
  pose_conv_width: 256
  pose_hidden: 128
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
  steps: 6000
  seed: 0
  lr: 0.0001
  beta1: 0.9
  decay_start: 4000
  sample_every: 500
  checkpoint_every: 500
  val_every: 500
  best_metric: ate
runtime:
  threads: 0
