#!/usr/bin/env bash
# Issue #16's acceptance table: a pose network alone (pose-only infer: --no-map, depth.backend
# none) on sequences that played no part in its training or selection, Sim3 as evo computes it,
# against the repeated first step and the no-rotation RRE.
#   scripts/pose_eval.sh [CHECKPOINT] [OUT]     (defaults: checkpoints/cyclevo_synth.pt, runs/pose_eval)
# Sequences: the five synthetic test sequences of scripts/render_pose_test.sh (test_gain, test_rot,
# test_fast, test_look, test_back: never used for training, selection or tuning), and
#   colon_eval_a/b/c  ../shared/data/colon_eval (an independent renderer; evaluation only)
#   jhu_sinus   ../shared/data/jhu_sinus (35 real frames, SfM poses)
# Writes OUT/table.md (+ table.json) and OUT/<sequence>/ (the infer runs). The test sequences are
# rendered once into DATA (default runs/pose_eval/data).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
ckpt="${1:-$root/checkpoints/cyclevo_synth.pt}"
out="${2:-$root/runs/pose_eval}"
data="${DATA:-$root/runs/pose_eval/data}"   # the rendered test sequences, shared by every run
mkdir -p "$out"
"$root/scripts/render_pose_test.sh" "$data"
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
