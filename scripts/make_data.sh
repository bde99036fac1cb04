#!/usr/bin/env bash
# Renders the synthetic training/validation sequences the example configs point at
# (data/synth/, git-ignored): `bodyslam synth` with different seeds, so every curve, radius
# profile and texture differs. Usage: scripts/make_data.sh [FRAMES] [WIDTH] [HEIGHT]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
frames="${1:-200}"; width="${2:-160}"; height="${3:-128}"
out="$root/data/synth"
mkdir -p "$out"
render() {  # name seed frames
  if [ -f "$out/$1/intrinsics.yaml" ]; then echo "exists: $out/$1"; return; fi
  "$bin" synth --out "$out/$1" --seed "$2" --frames "$3" --width "$width" --height "$height" \
    --set sim.fx=$((90 * width / 160)) --set sim.fy=$((90 * width / 160))
}
render train_0 11 "$frames"
render train_1 12 "$frames"
render train_2 13 "$frames"
render val_0 21 $((frames / 2))
echo "synthetic data in $out"
