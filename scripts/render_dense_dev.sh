#!/usr/bin/env bash
# The development (tuning) sequences of the dense tracker (docs/slam_results.md): bodyslam synth
# seeds 301-303, 300 frames at the default camera, low texture (contrast 0.1, vessel density 0.2),
# rotation wobble 18 deg / 30 frames (301, 302) or 12 deg (303), light gain drift and jumps; 303
# flies out and back (sim.path=back_and_forth) at 1.5 mm/frame. Written to OUT/dev_s<seed>.
#   scripts/render_dense_dev.sh [OUT]     (default runs/dense; BODYSLAM: the binary)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
out="${1:-$root/runs/dense}"
mkdir -p "$out"
common=(--frames 300 --set sim.gain_drift=0.3 --set sim.gain_jump=0.3
  --set sim.texture_contrast=0.1 --set sim.vessel_density=0.2)
for s in 301 302; do
  [ -f "$out/dev_s$s/mesh.ply" ] && continue
  "$bin" synth --out "$out/dev_s$s" --seed "$s" "${common[@]}" --set sim.gain_jumps=3 \
    --set sim.wobble_deg=18 --set sim.wobble_period=30 > "$out/dev_s$s.log" 2>&1
done
[ -f "$out/dev_s303/mesh.ply" ] ||
  "$bin" synth --out "$out/dev_s303" --seed 303 "${common[@]}" --set sim.gain_jumps=2 \
    --set sim.path=back_and_forth --set sim.wobble_deg=12 --set sim.wobble_period=30 \
    --set sim.speed=0.0015 > "$out/dev_s303.log" 2>&1
echo "dev sequences in $out"
