# configs/cyclevo_vs.yaml's objective at the paper's size (crop 128 after resizing the shorter
# side to 128, encoder widths 64/128/256, pose conv 512), for a machine bigger than 2 cores:
#   scripts/make_vs_data.sh
#   bodyslam train --config configs/cyclevo_vs_paper.yaml --out runs/cyclevo_vs_paper
# It runs unchanged anywhere; on a GPU build add --set runtime.device=cuda. See
# configs/cyclevo_vs.yaml for what each setting does.
data:
  train: [../data/synth_vs/train_0, ../data/synth_vs/train_1, ../data/synth_vs/train_2,
          ../data/synth_vs/train_3, ../data/synth_vs/train_4, ../data/synth_vs/train_5,
          ../data/synth_vs/train_6, ../data/synth_vs/train_7, ../data/synth_vs/train_8,
          ../data/synth_vs/train_9, ../data/synth_vs/train_10, ../data/synth_vs/train_11]
  val: [../data/synth_vs/val_0, ../data/synth_vs/val_1, ../data/synth_vs/val_2]
  crop: 128
  # 160x128 (fx 90) and 320x256 (fx 180) frames give the same crop, fx 90.
  resize_shorter: 128
  step: 1
  reverse: true        # every pair also reversed: the scope withdrawing
  augment: true        # flip (frames, depth and principal point together) + brightness jitter
  depth: sequence      # each sequence's depth/ maps
  workers: 4
model:
  encoder_widths: [64, 128, 256]
  pose_conv_width: 512
  pose_hidden: 128
  pose_pool: moments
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
  steps: 40000
  seed: 0
  lr: 0.0001
  beta1: 0.9
  decay_start: 30000
  sample_every: 500
  checkpoint_every: 500
  val_every: 500
  best_metric: ate
runtime:
  threads: 0
