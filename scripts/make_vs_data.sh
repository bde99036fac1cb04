#!/usr/bin/env bash
# Renders the synthetic sequences that train and select configs/cyclevo_vs.yaml's network
# (data/synth_vs/, git-ignored), with the variety a pose network must see: several seeds and
# curvatures, slow and fast motion, rotations of 2-5 deg per frame (sim.wobble_*), light-gain
# drift and auto-exposure-like jumps (sim.gain_*), a withdrawal (back_and_forth).
# 160x128 with fx 90: the field of view of the default 320x256 / fx 180 camera, at a quarter of
# the rendering cost; data.resize_shorter brings both to the same crop.
#   scripts/make_vs_data.sh [FRAMES]        (default 300 per training sequence)
# Seeds: training 101-106, selection (data.val) 121. Evaluation uses other seeds (131-133,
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
render val_0 121 $((frames / 2)) --set sim.wobble_deg=12 --set sim.wobble_period=30 --set sim.gain_jumps=2
echo "synthetic data in $out"
