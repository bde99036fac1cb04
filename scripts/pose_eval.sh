#!/usr/bin/env bash
# Issue #16's acceptance table: a pose network alone (pose-only infer: --no-map, depth.backend
# none) on sequences that played no part in its training or selection, Sim3 as evo computes it,
# against the repeated first step and the no-rotation RRE.
#   scripts/pose_eval.sh [CHECKPOINT] [OUT]     (defaults: checkpoints/cyclevo_synth.pt, runs/pose_eval)
# Sequences (default camera 320x256, fx 180, 300 frames; never used for training, selection or
# tuning: training used seeds 101-112, selection 121-122, see scripts/make_vs_data.sh):
#   test_gain   seed 131, light-gain drift 0.3 and 4 auto-exposure jumps
#   test_rot    seed 132, wobble 18 deg / 20 frames (2-5 deg per frame)
#   test_fast   seed 133, 4 mm per frame, curvature 18
#   test_look   seed 134, another look and a twisting scope: light falloff 2.2, strong
#               highlights, gamma 2.4, vignetting 0.6, few vessels, roll 1.5 x the wobble
#   test_back   seed 135, back and forth (the scope withdraws half the time), 3 mm per frame,
#               wobble 12 deg / 25 frames, a light-gain jump
#   colon_eval_a/b/c  ../shared/data/colon_eval (an independent renderer; evaluation only)
#   jhu_sinus   ../shared/data/jhu_sinus (35 real frames, SfM poses)
# Writes OUT/table.md (+ table.json) and OUT/<sequence>/ (the infer runs). The test sequences are
# rendered once into DATA (default runs/pose_eval/data).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
ckpt="${1:-$root/checkpoints/cyclevo_synth.pt}"
out="${2:-$root/runs/pose_eval}"
frames="${FRAMES:-300}"
data="${DATA:-$root/runs/pose_eval/data}"   # the rendered test sequences, shared by every run
mkdir -p "$out" "$data"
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
specs=()
run() {  # name sequence
  "$bin" infer --config "$root/configs/infer.yaml" --sequence "$2" --out "$out/$1" --no-map \
    --set depth.backend=none --set pose.checkpoint="$ckpt" --set runtime.log_level=warning >/dev/null
  specs+=("$1=$2/groundtruth.txt:$out/$1/trajectory.txt")
}
for s in test_gain test_rot test_fast test_look test_back; do run "$s" "$data/$s"; done
shared="$root/../shared/data/colon_eval"
if [ -d "$shared" ]; then
  for s in colon_eval_a colon_eval_b colon_eval_c; do run "$s" "$shared/$s"; done
else
  echo "pose_eval: ../shared/data/colon_eval is absent; scoring the synthetic sequences only" >&2
fi
# Real frames: 35 in-vivo sinus frames with SfM poses (arbitrary scale: only Sim3 means anything).
jhu="$root/../shared/data/jhu_sinus"
if [ -f "$jhu/intrinsics.yaml" ]; then run jhu_sinus "$jhu"; fi
/usr/bin/python3 "$root/scripts/pose_eval.py" "$bin" "$out/table.md" "${specs[@]}"
