#!/usr/bin/env bash
# Renders issue #16's synthetic test sequences into DATA (once; a sequence already there is kept).
# Default camera 320x256, fx 180, FRAMES frames (default 300). Never used for training, selection
# or tuning: training uses seeds 101-112, selection 121-123 (scripts/make_vs_data.sh).
#   test_gain   seed 131, light-gain drift 0.3 and 4 auto-exposure jumps
#   test_rot    seed 132, wobble 18 deg / 20 frames (2-5 deg per frame)
#   test_fast   seed 133, 4 mm per frame, curvature 18
#   test_look   seed 134, another look and a twisting scope: light falloff 2.2, strong
#               highlights, gamma 2.4, vignetting 0.6, few vessels, roll 1.5 x the wobble
#   test_back   seed 135, back and forth (the scope withdraws half the time), 3 mm per frame,
#               wobble 12 deg / 25 frames, a light-gain jump
#   scripts/render_pose_test.sh DATA        (the binary is $BODYSLAM, else build/bodyslam)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
data="${1:?usage: render_pose_test.sh DATA}"
frames="${FRAMES:-300}"
mkdir -p "$data"
render() {  # name seed [--set ...]
  local name="$1" seed="$2"; shift 2
  if [ -f "$data/$name/intrinsics.yaml" ]; then return; fi
  "$bin" synth --out "$data/$name" --seed "$seed" --frames "$frames" "$@" >/dev/null
}
render test_gain 131 --set sim.gain_drift=0.3 --set sim.gain_jumps=4
render test_rot 132 --set sim.wobble_deg=18 --set sim.wobble_period=20
render test_fast 133 --set sim.speed=0.004 --set sim.curvature=18
render test_look 134 --set sim.light_falloff=2.2 --set sim.specular_strength=1.6 --set sim.gamma=2.4 \
  --set sim.vignetting=0.6 --set sim.vessel_density=0.3 --set sim.wobble_deg=14 \
  --set sim.wobble_period=25 --set sim.wobble_roll=1.5
render test_back 135 --set sim.path=back_and_forth --set sim.speed=0.003 --set sim.wobble_deg=12 \
  --set sim.wobble_period=25 --set sim.gain_jumps=1
