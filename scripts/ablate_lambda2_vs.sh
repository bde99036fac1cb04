#!/usr/bin/env bash
# The lambda2 ablation (paper Fig. 5, issue #16 item 4) on the shipped preset: configs/cyclevo_vs.yaml
# (the network of checkpoints/cyclevo_synth.pt) with lambda2 = 0 against lambda2 = 10 (the
# paper-style value), 5 seeds per arm. Each run's best.pt is chosen on data/synth_vs val_0..2 and
# scored on eight sequences it never saw, one sample per run and sequence: the five synthetic test
# sequences (scripts/render_pose_test.sh) and ../shared/data/colon_eval a, b, c.
#   scripts/ablate_lambda2_vs.sh [OUT]     (default runs/ablation_lambda2_vs)
# The ten trainings run in LANES parallel lanes (default 2: on 2 cores about 2 hours in all), as
# `bodyslam train` runs in the folders `bodyslam ablate` uses (OUT/loss.lambda2=V/seed_S, with
# train.seed = S); an interrupted run resumes from its last checkpoint when the script is run
# again. `bodyslam ablate` then reuses the finished runs, scores them and writes OUT/report.html.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
out="${1:-$root/runs/ablation_lambda2_vs}"
lanes="${LANES:-2}"
config="$root/configs/cyclevo_vs.yaml"
values=(0 10)  # the sweep, in the report's order
seeds=5
[ -f "$root/data/synth_vs/val_2/intrinsics.yaml" ] || "$root/scripts/make_vs_data.sh"
data="${DATA:-$root/runs/pose_eval/data}"
"$root/scripts/render_pose_test.sh" "$data"
tests=("$data/test_gain" "$data/test_rot" "$data/test_fast" "$data/test_look" "$data/test_back")
colon="$root/../shared/data/colon_eval"
if [ -d "$colon" ]; then
  tests+=("$colon/colon_eval_a" "$colon/colon_eval_b" "$colon/colon_eval_c")
else
  echo "ablate_lambda2_vs: ../shared/data/colon_eval is absent; scoring the synthetic sequences only" >&2
fi
mkdir -p "$out"
steps="$("$bin" train --config "$config" --print-config | awk '$1 == "steps:" { print $2; exit }')"
train_one() {  # value seed
  local run="$out/loss.lambda2=$1/seed_$2"
  if [ -f "$run/best.pt" ] && [ -f "$run/metrics.csv" ] &&
     [ "$(tail -n 1 "$run/metrics.csv" | cut -d, -f1)" -ge "$steps" ]; then return; fi
  mkdir -p "$run"
  echo "ablate_lambda2_vs: training lambda2=$1 seed $2 -> $run"
  nice "$bin" train --config "$config" --set "loss.lambda2=$1" --set "train.seed=$2" \
    --out "$run" --resume >"$run/train.log" 2>&1
}
export -f train_one
export bin config out steps
# The lambda2 = 10 runs first: they are the slower ones (the pose cycle's backward, about 1.4x),
# and the lanes end closer together with the longest jobs at the front of the queue.
for v in 10 0; do for s in $(seq 0 $((seeds - 1))); do echo "$v $s"; done; done |
  xargs -P "$lanes" -L 1 bash -c 'train_one "$0" "$1"'
"$bin" ablate --config "$config" --sweep "loss.lambda2=$(IFS=,; echo "${values[*]}")" \
  --seeds "$seeds" --samples runs --test "${tests[@]}" --out "$out"
echo "report: $out/report.html, summary: $out/summary.md"
