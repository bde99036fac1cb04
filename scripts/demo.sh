#!/usr/bin/env bash
# The main job on the embedded default: installs what is missing, builds, then
#   1. renders a synthetic endoscopic sequence with exact ground truth (bodyslam synth),
#   2. runs the SLAM loop on it and evaluates it, as those stages become available.
# Everything goes under runs/demo/ (git-ignored); the paths are printed at the end.
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/common.sh"

bodyslam_install_missing
bodyslam_build "$BODYSLAM_ROOT/build"
bin="$BODYSLAM_ROOT/build/bodyslam"
out="$BODYSLAM_ROOT/runs/demo"
mkdir -p "$out"

echo "== rendering a synthetic colon sequence"
"$bin" synth --out "$out/sequence" --frames 120 --seed 1 --video

produced=("$out/sequence" "$out/sequence/mesh.ply" "$out/sequence/rgb.mp4")

if "$bin" infer --help >/dev/null 2>&1 && ! "$bin" --help | grep -q "infer .*not built yet"; then
  echo "== running the SLAM loop"
  "$bin" infer --config "$BODYSLAM_ROOT/configs/infer.yaml" --sequence "$out/sequence" \
    --out "$out/slam" --set depth.backend=sequence
  produced+=("$out/slam/trajectory.txt" "$out/slam/mesh.ply")
fi
if ! "$bin" --help | grep -q "eval .*not built yet" && [ -f "$out/slam/trajectory.txt" ]; then
  echo "== evaluating against the ground truth"
  "$bin" eval traj --gt "$out/sequence/groundtruth.txt" --est "$out/slam/trajectory.txt" \
    --align sim3 --json "$out/slam/eval.json"
  "$bin" eval compare --out "$out" "$out/slam/eval.json"
  produced+=("$out/report.html")
fi

echo
echo "== demo finished; produced:"
for p in "${produced[@]}"; do echo "  $p"; done
