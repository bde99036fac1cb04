# configs/cyclevo_vs.yaml's objective at test size (80x64 frames, crop 48, widths 16/32/64), for
# the lambda2 ablation (scripts/ablate_lambda2.sh) and quick experiments: about a minute per run
# of 1,000 steps on one core. The same settings as the CI learning test
# (tests/training/learning_test.cc, Learning.ViewSynthesisLearnsRotationOnAnUnseenSequence).
data:
  train: [../data/synth_vs_tiny/train_0]
  val: [../data/synth_vs_tiny/val_0]
  crop: 48
  depth: sequence
  augment: true
  workers: 1
model:
  encoder_widths: [16, 32, 64]
  pose_conv_width: 64
  pose_hidden: 64
  translate: depth
  translation_unit_m: 0.01
loss:
  lambda1: 0.0
  lambda2: 0.0         # the ablation parameter
  adversarial_weight: 0.0
  photometric_weight: 1.0
train:
  batch_size: 4
  steps: 1000
  seed: 0
  lr: 0.0001
  beta1: 0.9
  sample_every: 0
  checkpoint_every: 250
  val_every: 250
  best_metric: ate
runtime:
  threads: 1
