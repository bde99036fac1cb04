#!/usr/bin/env bash
# Side by side on the same sequences and the same (oracle) depth (issue 17, item 5):
#   default  the default loop: bodyslam infer --config configs/infer.yaml (shipped CycleVO,
#            depth.backend: sequence, the dense tracker's measurements, scale UKF with adaptive
#            noise, pose graph, map); its map is scored against SEQ/mesh.ply too (report.html)
#   orb      the default loop with the previous front end (scale.method=orb: ORB + PnP frame to
#            frame), no map
#   fixed    the same with the filter of before the adaptive noise (ukf.noise=fixed with the
#            constants configs/infer.yaml carried, calibrated on one seed, and no lock-out
#            recovery), no map
#   netrot   the default loop with ukf.rotation=network (the paper's formulation: the rotation is
#            CycleVO's, the filter corrects the translation), no map
#   cyclevo  CycleVO alone (depth.backend=none: pose-only; Sim3 gives it its scale)
#   feature  the measurement alone (pose.source=feature: the dense tracker), no map
#   open3d   the peer: Open3D's hybrid RGB-D odometry chained frame to frame
#            (scripts/open3d_rgbd_odometry.py), the authors' translation source
# each scored with `bodyslam eval traj --align sim3` (evo's definitions): ATE RMSE in % of the
# path length and RRE RMSE (degrees per frame pair). Writes OUT/results.md and OUT/results.json.
#
#   scripts/slam_compare.sh [OUT]      (default OUT: runs/compare, git-ignored)
#
# Sequences:
#   synth_s51..53  `bodyslam synth`, the default camera (320x256, fx 180), 300 frames, seeds 51-53
#                  (never used for tuning), rotation wobble sim.wobble_deg=18 /
#                  sim.wobble_period=30 (2-5 deg per frame; the measured rate is in the table)
#                  and the light changing: sim.gain_drift=0.3, sim.gain_jumps=3, sim.gain_jump=0.3
#   colon_eval_a..c  ../shared/data/colon_eval (an independent renderer; EVALUATION ONLY)
# Environment: SEEDS ("51 52 53"), FRAMES (300), BODYSLAM (build/bodyslam), COLON
# (../shared/data/colon_eval; skipped when absent), CONFIG (configs/infer.yaml), MODES ("default fixed netrot cyclevo feature
# open3d").
# Runs whose trajectory.txt exists are not run again (delete OUT/<run> to redo one).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
out="${1:-$root/runs/compare}"
seeds="${SEEDS:-51 52 53}"
frames="${FRAMES:-300}"
colon="${COLON:-$root/../shared/data/colon_eval}"
modes="${MODES:-default orb fixed netrot cyclevo feature open3d}"
config="${CONFIG:-$root/configs/infer.yaml}"  # CONFIG: another infer config (e.g. a candidate network)
py=/usr/bin/python3  # Debian's, with python3-open3d
[ -x "$bin" ] || { echo "no bodyslam binary at $bin (build first, or set BODYSLAM)" >&2; exit 1; }
mkdir -p "$out"
echo "bodyslam slam_compare: $(date -u +%FT%TZ), $(git -C "$root" rev-parse --short HEAD)" \
  | tee "$out/provenance.txt"

# The filter of before the adaptive noise: configs/infer.yaml's constants at commit 6b409d5.
old_filter=(--set ukf.noise=fixed --set ukf.rotation_sigma_deg=0.73
  --set ukf.translation_sigma_rel=0.0 --set ukf.translation_sigma_abs=0.00028
  --set ukf.measurement_sigma=0.00035 --set ukf.measurement_rotation_sigma_deg=0.37
  --set ukf.max_rejections=0)

sequences=()
for s in $seeds; do
  seq="$out/synth_s$s"
  if [ ! -f "$seq/mesh.ply" ]; then
    echo "== rendering $seq"
    rm -rf "$seq.tmp"
    "$bin" synth --out "$seq.tmp" --frames "$frames" --seed "$s" \
      --set sim.wobble_deg=18 --set sim.wobble_period=30 \
      --set sim.gain_drift=0.3 --set sim.gain_jumps=3 --set sim.gain_jump=0.3 \
      > "$out/synth_s$s.log" 2>&1 || true
    [ -f "$seq.tmp/mesh.ply" ] || { echo "synth failed: $out/synth_s$s.log" >&2; exit 1; }
    mv "$seq.tmp" "$seq"
  fi
  sequences+=("$seq")
done
if [ -d "$colon" ]; then
  for c in "$colon"/colon_eval_?; do sequences+=("$c"); done
else
  echo "== no $colon: colon_eval skipped"
fi

run() {  # mode seq run_dir
  local mode="$1" seq="$2" run="$3"
  [ -f "$run/trajectory.txt" ] && return
  mkdir -p "$run"
  case "$mode" in
    default) "$bin" infer --config "$config" --sequence "$seq" --out "$run" \
               --set output.write_depth=false > "$run.log" 2>&1 ;;
    orb) "$bin" infer --config "$config" --sequence "$seq" --out "$run" --no-map \
           --set scale.method=orb --set output.write_depth=false > "$run.log" 2>&1 ;;
    fixed) "$bin" infer --config "$config" --sequence "$seq" --out "$run" --no-map \
             --set output.write_depth=false "${old_filter[@]}" > "$run.log" 2>&1 ;;
    netrot) "$bin" infer --config "$config" --sequence "$seq" --out "$run" --no-map \
              --set ukf.rotation=network --set output.write_depth=false > "$run.log" 2>&1 ;;
    cyclevo) "$bin" infer --config "$config" --sequence "$seq" --out "$run" --no-map \
               --set depth.backend=none > "$run.log" 2>&1 ;;
    feature) "$bin" infer --config "$config" --sequence "$seq" --out "$run" --no-map \
               --set pose.source=feature --set output.write_depth=false > "$run.log" 2>&1 ;;
    open3d) OMP_NUM_THREADS=1 "$py" "$root/scripts/open3d_rgbd_odometry.py" "$seq" \
              "$run/trajectory.txt" > "$run.log" 2>&1 ;;
    *) echo "unknown mode $mode" >&2; exit 2 ;;
  esac || { echo "$mode on $seq failed: see $run.log" >&2; tail -5 "$run.log" >&2; exit 1; }
}

for seq in "${sequences[@]}"; do
  name="$(basename "$seq")"
  for m in $modes; do
    echo "== $name: $m"
    run "$m" "$seq" "$out/$name/$m"
    "$bin" eval traj --gt "$seq/groundtruth.txt" --est "$out/$name/$m/trajectory.txt" \
      --align sim3 --json "$out/$name/$m/eval.json" > "$out/$name/$m/eval.txt"
  done
done

"$py" - "$out" "$modes" "${sequences[@]}" <<'PY'
import json, math, os, sys
import numpy as np
out, modes, seqs = sys.argv[1], sys.argv[2].split(), sys.argv[3:]

def read_tum(path):
    P = []
    for l in open(path):
        if l.startswith('#') or not l.strip():
            continue
        v = [float(x) for x in l.split()]
        x, y, z, w = v[4:8]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        P.append((R, np.array(v[1:4])))
    return P

res = {}
lines = ["| sequence | frames | path (mm) | rotation (deg/frame, median / p90) | " +
         " | ".join(f"{m} ATE % / RRE deg" for m in modes) + " |",
         "|---|---|---|---|" + "---|" * len(modes)]
for seq in seqs:
    name = os.path.basename(seq)
    gt = read_tum(os.path.join(seq, "groundtruth.txt"))
    path = sum(np.linalg.norm(gt[i + 1][1] - gt[i][1]) for i in range(len(gt) - 1))
    rot = np.degrees([math.acos(max(-1, min(1, (np.trace(gt[i][0].T @ gt[i + 1][0]) - 1) / 2)))
                      for i in range(len(gt) - 1)])
    row = {"frames": len(gt), "path_m": path, "rotation_deg_median": float(np.median(rot)),
           "rotation_deg_p90": float(np.percentile(rot, 90)), "modes": {}}
    cells = []
    for m in modes:
        e = json.load(open(os.path.join(out, name, m, "eval.json")))
        ate = e["ate"]["rmse"]
        row["modes"][m] = {"ate_m": ate, "ate_pct_path": 100 * ate / path,
                           "rre_deg": e["rre_deg"]["rmse"], "sim3_scale": e["scale"]}
        cells.append(f"{100 * ate / path:.3f} / {e['rre_deg']['rmse']:.3f}")
    res[name] = row
    lines.append(f"| {name} | {len(gt)} | {1e3 * path:.0f} | {row['rotation_deg_median']:.2f} / "
                 f"{row['rotation_deg_p90']:.2f} | " + " | ".join(cells) + " |")
# The default loop's map against the true surface: report.html's table (placed by the
# trajectory's Sim3 alignment): median distance, and the true surface within 1 mm of the map.
import re
lines += ["", "| sequence | map median (mm) | map p90 (mm) | map within 1 mm | true surface within 1 mm "
          "of the map |", "|---|---|---|---|---|"]
for seq in seqs:
    name = os.path.basename(seq)
    report = os.path.join(out, name, "default", "report.html")
    if "default" not in modes or not os.path.exists(report):
        continue
    m = re.search(r"the trajectory's Sim3 alignment</td><td>([0-9.]+)</td><td>([0-9.]+)</td>"
                  r"<td>([0-9.]+) %</td><td>[0-9]+</td><td>([0-9.]+) %", open(report).read())
    if not m:
        continue
    med, p90, within, covered = (float(x) for x in m.groups())
    res[name]["map"] = {"median_mm": med, "p90_mm": p90, "within_1mm_pct": within,
                        "true_surface_covered_pct": covered}
    lines.append(f"| {name} | {med:.3f} | {p90:.3f} | {within:.1f} % | {covered:.1f} % |")
json.dump(res, open(os.path.join(out, "results.json"), "w"), indent=2)
open(os.path.join(out, "results.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY
echo "== done: $out/results.md, $out/results.json"
