#!/usr/bin/env bash
# Renders the synthetic sequences that train and select configs/cyclevo_vs.yaml's network
# (data/synth_vs/, git-ignored), with the variety a pose network must see: several seeds and
# curvatures, slow and fast motion, rotations of 2-5 deg per frame (sim.wobble_*), light-gain
# drift and auto-exposure-like jumps (sim.gain_*), a withdrawal (back_and_forth).
# 160x128 with fx 90: the field of view of the default 320x256 / fx 180 camera, at a quarter of
# the rendering cost; data.resize_shorter brings both to the same crop.
#   scripts/make_vs_data.sh [FRAMES]        (default 300 per training sequence)
# Seeds: training 101-112, selection (data.val) 121-123. Evaluation uses other seeds (131-135,
# scripts/pose_eval.sh) and ../shared/data/colon_eval, never these.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
frames="${1:-300}"
out="$root/data/synth_vs"
mkdir -p "$out"
render() {  # name seed frames [--set ...]
  local name="$1" seed="$2" n="$3"; shift 3
  if [ -f "$out/$name/intrinsics.yaml" ]; then echo "exists: $out/$name"; return; fi
  "$bin" synth --out "$out/$name" --seed "$seed" --frames "$n" --width 160 --height 128 \
    --set sim.fx=90 --set sim.fy=90 "$@"
}
render train_0 101 "$frames"
render train_1 102 "$frames" --set sim.curvature=20 --set sim.wobble_deg=20 --set sim.wobble_period=25
render train_2 103 "$frames" --set sim.speed=0.004 --set sim.gain_drift=0.3 --set sim.gain_jumps=4
render train_3 104 "$frames" --set sim.speed=0.0015 --set sim.wobble_deg=15 --set sim.wobble_period=20 \
  --set sim.texture_contrast=0.5
render train_4 105 "$frames" --set sim.speed=0.003 --set sim.wobble_deg=12 --set sim.wobble_period=30 \
  --set sim.gain_drift=0.2 --set sim.curvature=16
render train_5 106 "$frames" --set sim.path=back_and_forth --set sim.speed=0.002 --set sim.wobble_deg=10 \
  --set sim.gain_jumps=2
# Appearance and motion varied further (seeds 107-112): light falloff, highlights, vignetting,
# tone curve, texture and vessels, sensor noise, fold shape, lumen size, roll of the scope.
render train_6 107 "$frames" --set sim.light_falloff=1.5 --set sim.specular_strength=0.4 \
  --set sim.vignetting=0.2 --set sim.gamma=1.8 --set sim.vessel_density=0.8 \
  --set sim.texture_contrast=0.45 --set sim.wobble_deg=14 --set sim.wobble_period=25 \
  --set sim.wobble_roll=1.2
render train_7 108 "$frames" --set sim.light_falloff=2.5 --set sim.specular_strength=2.0 \
  --set sim.specular_shininess=40 --set sim.vignetting=0.7 --set sim.gamma=2.6 \
  --set sim.noise_sigma=0.012 --set sim.speed=0.0035 --set sim.gain_drift=0.4 --set sim.gain_jumps=3 \
  --set sim.wobble_deg=10 --set sim.wobble_period=30
render train_8 109 "$frames" --set sim.vessel_density=0.2 --set sim.vessel_contrast=0.3 \
  --set sim.texture_contrast=0.2 --set sim.bump_strength=0.3 --set sim.fold_amplitude=0.35 \
  --set sim.fold_spacing=0.018 --set sim.wobble_deg=25 --set sim.wobble_period=30 --set sim.wobble_roll=0.8
render train_9 110 "$frames" --set sim.path=back_and_forth --set sim.speed=0.003 \
  --set sim.radius_min=0.012 --set sim.radius_max=0.03 --set sim.light_intensity=6 \
  --set sim.wobble_deg=15 --set sim.wobble_period=20 --set sim.wobble_roll=1.5
render train_10 111 "$frames" --set sim.curvature=22 --set sim.bend_wavelength=0.18 --set sim.speed=0.002 \
  --set sim.light_intensity=2.5 --set sim.gamma=2.0 --set sim.specular_strength=0.8 \
  --set sim.vessel_contrast=0.8 --set sim.wobble_deg=18 --set sim.wobble_period=35 --set sim.wobble_roll=1.0
render train_11 112 "$frames" --set sim.camera_offset=0.35 --set sim.wobble_deg=10 --set sim.wobble_period=15 \
  --set sim.texture_contrast=0.4 --set sim.light_falloff=1.8 --set sim.gain_drift=0.3 --set sim.speed=0.0045 \
  --set sim.wobble_roll=2.0
render val_0 121 $((frames / 2)) --set sim.wobble_deg=12 --set sim.wobble_period=30 --set sim.gain_jumps=2
render val_1 122 $((frames / 2)) --set sim.light_falloff=1.7 --set sim.specular_strength=1.8 \
  --set sim.wobble_deg=16 --set sim.wobble_period=25 --set sim.wobble_roll=1.5 --set sim.gain_drift=0.2
# A withdrawal for selection too (2026-12-25): the pose network sees the camera move back.
render val_2 123 $((frames / 2)) --set sim.path=back_and_forth --set sim.speed=0.0025 \
  --set sim.wobble_deg=12 --set sim.wobble_period=25 --set sim.gain_jumps=1
# A second dozen (seeds 151-162), rendered only with MORE=1: the larger training set of
# docs/cyclevo_training.md, "More training sequences" (configs/cyclevo_vs.yaml does not list them).
if [ "${MORE:-0}" = 1 ]; then
  render train_12 151 "$frames" --set sim.curvature=18 --set sim.speed=0.004 --set sim.wobble_deg=14 \
    --set sim.wobble_period=25
  render train_13 152 "$frames" --set sim.speed=0.0025 --set sim.wobble_deg=20 --set sim.wobble_period=20 \
    --set sim.wobble_roll=1.5 --set sim.gain_jumps=3
  render train_14 153 "$frames" --set sim.path=back_and_forth --set sim.speed=0.0035 --set sim.wobble_deg=14 \
    --set sim.wobble_period=25 --set sim.light_falloff=2.0
  render train_15 154 "$frames" --set sim.camera_offset=0.3 --set sim.curvature=16 --set sim.speed=0.003 \
    --set sim.wobble_deg=12 --set sim.wobble_period=20 --set sim.gamma=2.2 --set sim.vignetting=0.5
  render train_16 155 "$frames" --set sim.speed=0.0045 --set sim.curvature=14 --set sim.gain_drift=0.3 \
    --set sim.wobble_deg=10 --set sim.wobble_period=30 --set sim.texture_contrast=0.35
  render train_17 156 "$frames" --set sim.speed=0.002 --set sim.wobble_deg=25 --set sim.wobble_period=25 \
    --set sim.wobble_roll=1.0 --set sim.specular_strength=1.5 --set sim.vessel_density=0.5
  render train_18 157 "$frames" --set sim.path=back_and_forth --set sim.speed=0.0025 --set sim.curvature=20 \
    --set sim.wobble_deg=16 --set sim.wobble_period=30 --set sim.gain_jumps=2
  render train_19 158 "$frames" --set sim.radius_min=0.012 --set sim.radius_max=0.028 --set sim.speed=0.003 \
    --set sim.wobble_deg=15 --set sim.wobble_period=20 --set sim.light_intensity=5
  render train_20 159 "$frames" --set sim.camera_offset=0.25 --set sim.speed=0.004 --set sim.wobble_deg=18 \
    --set sim.wobble_period=20 --set sim.wobble_roll=1.8 --set sim.noise_sigma=0.01
  render train_21 160 "$frames" --set sim.curvature=22 --set sim.bend_wavelength=0.2 --set sim.speed=0.0035 \
    --set sim.wobble_deg=12 --set sim.wobble_period=25 --set sim.light_falloff=1.6 --set sim.gamma=1.9
  render train_22 161 "$frames" --set sim.fold_amplitude=0.3 --set sim.fold_spacing=0.02 --set sim.speed=0.003 \
    --set sim.wobble_deg=20 --set sim.wobble_period=30 --set sim.gain_drift=0.25 --set sim.gain_jumps=2
  render train_23 162 "$frames" --set sim.speed=0.0015 --set sim.curvature=12 --set sim.wobble_deg=14 \
    --set sim.wobble_period=15 --set sim.wobble_roll=1.2 --set sim.vessel_contrast=0.7
fi
echo "synthetic data in $out"
