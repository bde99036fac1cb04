#!/usr/bin/env bash
# The lambda2 ablation (paper Fig. 5) on the learning preset: configs/cyclevo_vs_tiny.yaml with
# lambda2 = 0 against lambda2 = 10 (the paper-style value, equal to the paper's lambda1), 5 seeds
# per arm, each run's best.pt (chosen on val_0) scored on two test sequences it never saw, one
# sample per run and sequence.
#   scripts/ablate_lambda2.sh [OUT]      (default runs/ablation_lambda2; about 15 min on one core)
# Sequences (80x64, fx 45, rotating: wobble 20 deg / 20 frames, light-gain drift 0.2):
# train_0 seed 301 (160 frames), val_0 seed 302 (80, selection only), test_0/1 seeds 311/312
# (120 frames each, scoring only).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
out="${1:-$root/runs/ablation_lambda2}"
data="$root/data/synth_vs_tiny"
mkdir -p "$data"
render() {  # name seed frames
  if [ -f "$data/$1/intrinsics.yaml" ]; then return; fi
  "$bin" synth --out "$data/$1" --seed "$2" --frames "$3" --width 80 --height 64 \
    --set sim.fx=45 --set sim.fy=45 --set sim.wobble_deg=20 --set sim.wobble_period=20 \
    --set sim.gain_drift=0.2 >/dev/null
}
render train_0 301 160
render val_0 302 80
render test_0 311 120
render test_1 312 120
"$bin" ablate --config "$root/configs/cyclevo_vs_tiny.yaml" --sweep loss.lambda2=0,10 --seeds 5 \
  --samples runs --test "$data/test_0" "$data/test_1" --out "$out"
echo "report: $out/report.html, summary: $out/summary.md"
