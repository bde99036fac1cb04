#!/usr/bin/env bash
# Benchmark of the SLAM loop (issue 6's acceptance): on synthetic sequences not used for training,
# the fused trajectory against CycleVO alone and the feature odometry alone, over several seeds.
#
#   scripts/slam_eval.sh [OUT]          (default OUT: runs/slam_eval, git-ignored)
#
# Environment: SEEDS (default "31 32 33 34 35"; the shipped network trained on seeds 11-13 and
# validated on 21, and its README scores it on a seed-31 sequence: none of them trains it), FRAMES (150), WIDTH x HEIGHT (160 x 128, fx = 90 * WIDTH / 160: the field of
# view of the 320x256 / fx 180 default, and the frames the network was trained on; 320 x 256 costs
# 4x the rendering and feature time),
# CAL_SEED (41: the sequence the input noise is measured on, never evaluated),
# BODYSLAM (the binary; default build/bodyslam), CHECKPOINT (default the shipped
# checkpoints/cyclevo_synth.pt), JHU (the real frames; default ../shared/data/jhu_sinus, skipped
# when absent).
#
# Steps:
#   1. renders the calibration sequence and the evaluation sequences (`bodyslam synth`);
#   2. measures each input's error against the ground truth on the calibration sequence
#      (`infer --set output.write_steps=true`, then steps.csv vs groundtruth.txt): CycleVO's
#      rotation and translation errors, the feature odometry's, at the measurements' quality ->
#      OUT/noise.json; the fused runs use these values (ukf.*), so the noise follows the network;
#   3. runs, on every evaluation sequence:
#        fused        the SLAM loop (scale UKF, pose graph, TSDF map) with the measured noise,
#                     ukf.rotation=measured (the measured rotation where there is one: the
#                     network's rotation error is a bias, see noise.json) and the Mahalanobis
#                     gate ukf.gate_chi2=7.81 (chi-square 3 dof, 95%)
#        fused_paper  the same with ukf.model=paper (state t only), no map
#        fused_nogate the same as fused without the gate, no map
#        fused_rotmix the same as fused with ukf.rotation=fused (CycleVO's rotation and the
#                     measured one weighted by their per-frame errors), no map
#        fused_tonly  the same with ukf.rotation=network (the translation fused, CycleVO's
#                     rotation kept: DESIGN.md's literal formulation), no map
#        cyclevo      CycleVO alone (depth.backend=none, pose-only)
#        feature      the feature odometry alone (pose.source=feature), no map
#      and evaluates each with `eval traj --align sim3` (evo's definitions);
#   4. `eval compare` over all (OUT/compare/report.html, summary.md), and OUT/results.json +
#      OUT/results.md: ATE/RTE/RRE per mode and seed, means, ms per frame of each stage, and
#      per seed whether fused beats both CycleVO alone and the feature odometry alone (ATE);
#   5. the real frames (JHU sinus, 35 frames at 1920x1080, SfM poses, no depth): CycleVO alone,
#      Sim3 ATE against the SfM trajectory (its scale is arbitrary, so only Sim3 is meaningful).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bin="${BODYSLAM:-$root/build/bodyslam}"
out="${1:-$root/runs/slam_eval}"
seeds="${SEEDS:-31 32 33 34 35}"
frames="${FRAMES:-150}"
width="${WIDTH:-160}"
height="${HEIGHT:-128}"
cal_seed="${CAL_SEED:-41}"
checkpoint="${CHECKPOINT:-$root/checkpoints/cyclevo_synth.pt}"
jhu="${JHU:-$root/../shared/data/jhu_sinus}"
config="$root/configs/infer.yaml"
py=/usr/bin/python3  # Debian's, with numpy and scipy
fx=$((90 * width / 160))
[ -x "$bin" ] || { echo "no bodyslam binary at $bin (build first, or set BODYSLAM)" >&2; exit 1; }
mkdir -p "$out"
echo "bodyslam slam_eval: $(date -u +%FT%TZ), checkpoint $checkpoint ($(md5sum < "$checkpoint" | cut -c1-12))" \
  | tee "$out/provenance.txt"

render() {  # name seed
  if [ -f "$out/$1/intrinsics.yaml" ] && [ "$(grep -c . "$out/$1/groundtruth.txt")" -ge "$frames" ]; then
    echo "== exists: $out/$1"
    return
  fi
  echo "== rendering $out/$1 (seed $2, $frames frames, ${width}x${height})"
  "$bin" synth --out "$out/$1" --seed "$2" --frames "$frames" --width "$width" --height "$height" \
    --set sim.fx="$fx" --set sim.fy="$fx" > "$out/$1.synth.log" 2>&1
}

infer() {  # seq run [--set ...]
  local seq="$1" run="$2"
  shift 2
  "$bin" infer --config "$config" --sequence "$seq" --out "$run" \
    --set "pose.checkpoint=$checkpoint" --set runtime.log_level=warning "$@" > "$run.infer.log" 2>&1 \
    || { echo "infer failed: see $run.infer.log" >&2; tail -5 "$run.infer.log" >&2; exit 1; }
  "$bin" eval traj --gt "$seq/groundtruth.txt" --est "$run/trajectory.txt" --align sim3 \
    --json "$run/eval.json" > "$run/eval.txt"
}

# --- 1. sequences
render "cal_s$cal_seed" "$cal_seed"
for s in $seeds; do render "seq_s$s" "$s"; done

# --- 2. noise of each input, measured on the calibration sequence
echo "== measuring the inputs' errors on seed $cal_seed"
mkdir -p "$out/calibration"
infer "$out/cal_s$cal_seed" "$out/calibration/run" --no-map --set output.write_steps=true \
  --set output.write_depth=false
"$py" - "$out/cal_s$cal_seed/groundtruth.txt" "$out/calibration/run/steps.csv" \
  > "$out/noise.json" <<'PY'
# Errors of CycleVO's and the feature odometry's relative poses against the ground truth.
# Rotation errors are left perturbations Log(R_est R_true^T); the measurement's errors are divided
# by sqrt(c), c the quality factor of ukf (F8) with its default reference (100 inliers, 1 px), so
# they estimate the noise of a measurement of nominal quality (ukf.measurement_*sigma*).
import sys, json, math
import numpy as np
from scipy.spatial.transform import Rotation as Rot

def read_tum(path):
    poses = []
    for line in open(path):
        if line.startswith('#') or not line.strip():
            continue
        v = [float(x) for x in line.split()]
        m = np.eye(4)
        m[:3, :3] = Rot.from_quat(v[4:8]).as_matrix()
        m[:3, 3] = v[1:4]
        poses.append(m)
    return poses

gt = read_tum(sys.argv[1])
rows = []
with open(sys.argv[2]) as f:
    head = f.readline().strip().split(',')
    rows = [dict(zip(head, map(float, line.split(',')))) for line in f]
vec = lambda r, p: np.array([r[p + '_x'], r[p + '_y'], r[p + '_z']])
rot = lambda r, p: Rot.from_rotvec(vec(r, p)).as_matrix()
rv = lambda R: Rot.from_matrix(R).as_rotvec()
e_net, e_meas_rot, e_meas_t, ratio, us, ts, dir_err, quality = [], [], [], [], [], [], [], []
for r in rows:
    k = int(r['frame'])
    rel = np.linalg.inv(gt[k - 1]) @ gt[k]
    Rg, tg = rel[:3, :3], rel[:3, 3]
    e_net.append(rv(rot(r, 'rnet') @ Rg.T))
    u = vec(r, 'u')
    us.append(u)
    ts.append(tg)
    if np.linalg.norm(u) > 0 and np.linalg.norm(tg) > 0:
        c = u.dot(tg) / np.linalg.norm(u) / np.linalg.norm(tg)
        dir_err.append(math.degrees(math.acos(max(-1.0, min(1.0, c)))))
    if r['measured'] > 0:
        n, e = r['inliers'], r['rmse_px']
        c = min(100.0, max(0.01, (100.0 / n) * 0.5 * (1 + e * e))) if n > 0 else 1.0
        quality.append(c)
        e_meas_rot.append(rv(rot(r, 'rmeas') @ Rg.T) / math.sqrt(c))
        e_meas_t.append((vec(r, 'z') - tg) / math.sqrt(c))
        ratio.append(np.linalg.norm(vec(r, 'z')) / max(np.linalg.norm(tg), 1e-12))
us, ts = np.array(us), np.array(ts)
# Predicting no rotation at all: if the network's rotation error is not below this one's, its
# rotation carries no information (its error is then the true rotation: a bias, not noise).
e_none = [rv(rel_R.T) for rel_R in
          [(np.linalg.inv(gt[int(r['frame']) - 1]) @ gt[int(r['frame'])])[:3, :3] for r in rows]]

def drift_equivalent(e, n=20):
    # Per-axis rms of the sum of n consecutive errors, / sqrt(n): the per-frame error that white
    # noise would need to drift as much over n frames; equals the per-frame error for white noise,
    # grows with n for a bias (what integrates into a trajectory's drift).
    e = np.asarray(e)
    sums = np.array([e[i:i + n].sum(axis=0) for i in range(len(e) - n + 1)])
    return float(np.sqrt(np.mean(np.sum(sums ** 2, axis=1)) / 3 / n))
s_ls = float((us * ts).sum() / (us * us).sum())  # least-squares metres per network unit
# The filter's scale is positive and learnt from |z| / |u|: the error it sees is that of
# s u with s = median |t| / |u| (a negative least-squares scale means u points backwards).
s = float(np.median(np.linalg.norm(ts, axis=1) / np.maximum(np.linalg.norm(us, axis=1), 1e-12)))
rel = np.linalg.norm(s * us - ts, axis=1) / np.maximum(np.linalg.norm(ts, axis=1), 1e-12)
per_axis = lambda a: float(np.sqrt(np.mean(np.sum(np.asarray(a) ** 2, axis=1)) / 3))
out = {
    'pairs': len(rows),
    'measured_pairs': len(e_meas_t),
    # CycleVO: per-axis std of its rotation error (degrees) and of its translation error relative
    # to the true length once scaled by the best single scale (ukf.translation_sigma_rel).
    'rotation_sigma_deg': math.degrees(per_axis(e_net)),
    'translation_sigma_rel': float(np.sqrt(np.mean(rel ** 2) / 3)),
    # The same error in metres (ukf.translation_sigma_abs): the filter's process noise. An
    # absolute noise does not shrink with the scale estimate (a relative one lets a network
    # translation that contradicts the measurements pull the scale, and then its own noise, to 0).
    'translation_sigma_abs': float(np.sqrt(np.mean(np.sum((s * us - ts) ** 2, axis=1)) / 3)),
    'network_direction_error_deg_median': float(np.median(dir_err)),
    'network_scale_m_per_unit': s,
    'network_least_squares_scale': s_ls,
    # The feature odometry at nominal quality (ukf.measurement_sigma, *_rotation_sigma_deg).
    'measurement_sigma': per_axis(e_meas_t),
    'measurement_rotation_sigma_deg': math.degrees(per_axis(e_meas_rot)),
    'measurement_length_ratio_median': float(np.median(ratio)),
    'quality_factor_median': float(np.median(quality)),
    # The case for ukf.rotation=measured: the network's rotation error against predicting no
    # rotation, its lag-1 autocorrelation (white noise: 0), and drift-equivalent errors
    # (20 frames) of both inputs' rotations (degrees) and translations (metres).
    'rotation_no_rotation_sigma_deg': math.degrees(per_axis(e_none)),
    'rotation_error_lag1_autocorrelation': float(np.mean(
        [np.corrcoef(np.asarray(e_net)[:-1, i], np.asarray(e_net)[1:, i])[0, 1] for i in range(3)])),
    'rotation_drift_equivalent_sigma_deg': math.degrees(drift_equivalent(e_net)),
    'measurement_rotation_drift_equivalent_sigma_deg': math.degrees(drift_equivalent(e_meas_rot)),
    'translation_drift_equivalent_sigma_abs': drift_equivalent(s * us - ts),
    'measurement_drift_equivalent_sigma': drift_equivalent(e_meas_t),
}
print(json.dumps(out, indent=2))
PY
cat "$out/noise.json"
# ukf.noise=fixed: these runs use the calibrated constants (the default, adaptive, estimates
# the noise online and ignores them; scripts/slam_compare.sh runs the default).
noise_sets=(--set ukf.noise=fixed --set ukf.translation_sigma_rel=0)
for key in rotation_sigma_deg translation_sigma_abs measurement_sigma measurement_rotation_sigma_deg; do
  value="$("$py" -c "import json,sys; print('%.6g' % json.load(open(sys.argv[1]))[sys.argv[2]])" \
    "$out/noise.json" "$key")"
  noise_sets+=(--set "ukf.$key=$value")
done
echo "== fused runs use: ${noise_sets[*]}"

# --- 3. the modes on every evaluation sequence
modes="fused fused_paper fused_nogate fused_rotmix fused_tonly cyclevo feature"
best=(--set ukf.rotation=measured --set ukf.gate_chi2=7.81)
for s in $seeds; do
  seq="$out/seq_s$s"
  echo "== seed $s"
  infer "$seq" "$out/fused_s$s" "${noise_sets[@]}" "${best[@]}" --set output.write_depth=false
  infer "$seq" "$out/fused_paper_s$s" "${noise_sets[@]}" "${best[@]}" --no-map \
    --set ukf.model=paper --set output.write_depth=false
  infer "$seq" "$out/fused_nogate_s$s" "${noise_sets[@]}" --no-map --set ukf.rotation=measured \
    --set output.write_depth=false
  infer "$seq" "$out/fused_rotmix_s$s" "${noise_sets[@]}" --no-map --set ukf.rotation=fused \
    --set output.write_depth=false
  infer "$seq" "$out/fused_tonly_s$s" "${noise_sets[@]}" --no-map --set ukf.rotation=network \
    --set output.write_depth=false
  infer "$seq" "$out/cyclevo_s$s" --no-map --set depth.backend=none
  infer "$seq" "$out/feature_s$s" --no-map --set pose.source=feature --set output.write_depth=false
  for m in $modes; do
    printf '   %-12s %s\n' "$m" "$(grep '^ATE' "$out/${m}_s$s/eval.txt")"
  done
done

# --- 4. comparison report and tables
inputs=()
for m in $modes; do
  for s in $seeds; do inputs+=("$m=$out/${m}_s$s/eval.json"); done
done
"$bin" eval compare --out "$out/compare" --title "SLAM loop on synthetic sequences (seeds $seeds)" \
  "${inputs[@]}" > "$out/compare.log" 2>&1
"$py" - "$out" "$modes" "$seeds" <<'PY'
import sys, json, os
out, modes, seeds = sys.argv[1], sys.argv[2].split(), sys.argv[3].split()
stages = ["pose", "depth", "scale", "ukf", "posegraph", "tsdf", "mesh", "io"]
res = {"modes": {}, "seeds": seeds, "noise": json.load(open(os.path.join(out, "noise.json")))}
for m in modes:
    per = {}
    for s in seeds:
        run = os.path.join(out, f"{m}_s{s}")
        e = json.load(open(os.path.join(run, "eval.json")))
        t = json.load(open(os.path.join(run, "timing.json")))
        per[s] = {"ate_mm": 1e3 * e["ate"]["rmse"], "rte_mm": 1e3 * e["rte"]["rmse"],
                  "rre_deg": e["rre_deg"]["rmse"], "ape_rot_deg": e["ape_rot_deg"]["rmse"],
                  "sim3_scale": e["scale"], "fps": t["fps"],
                  "ms_per_frame": {k: t["stages"][k]["ms_per_frame"] for k in stages}}
    mean = lambda key: sum(p[key] for p in per.values()) / len(per)
    res["modes"][m] = {"per_seed": per,
                       "mean": {k: mean(k) for k in ["ate_mm", "rte_mm", "rre_deg", "ape_rot_deg",
                                                      "sim3_scale", "fps"]},
                       "ms_per_frame_mean": {k: sum(p["ms_per_frame"][k] for p in per.values())
                                             / len(per) for k in stages}}
json.dump(res, open(os.path.join(out, "results.json"), "w"), indent=2)
lines = ["| mode | " + " | ".join(f"ATE s{s} (mm)" for s in seeds) +
         " | ATE mean (mm) | RTE mean (mm) | RRE mean (deg) | APE rot mean (deg) | fps |",
         "|---|" + "---|" * (len(seeds) + 5)]
for m in modes:
    r = res["modes"][m]
    lines.append(f"| {m} | " + " | ".join(f"{r['per_seed'][s]['ate_mm']:.2f}" for s in seeds) +
                 f" | {r['mean']['ate_mm']:.2f} | {r['mean']['rte_mm']:.3f} | "
                 f"{r['mean']['rre_deg']:.3f} | {r['mean']['ape_rot_deg']:.2f} | "
                 f"{r['mean']['fps']:.1f} |")
lines += ["", "ms per frame (mean over seeds):", "",
          "| mode | " + " | ".join(stages) + " |", "|---|" + "---|" * len(stages)]
for m in modes:
    r = res["modes"][m]["ms_per_frame_mean"]
    lines.append(f"| {m} | " + " | ".join(f"{r[k]:.2f}" for k in stages) + " |")
lines += ["", "Per seed (Sim3; ATE and RTE in mm, RRE in degrees):", "",
          "| seed | mode | ATE | RTE | RRE |", "|---|---|---|---|---|"]
for s in seeds:
    for m in modes:
        p = res["modes"][m]["per_seed"][s]
        lines.append(f"| {s} | {m} | {p['ate_mm']:.2f} | {p['rte_mm']:.3f} | {p['rre_deg']:.3f} |")
if all(m in modes for m in ("fused", "cyclevo", "feature")):
    ate = lambda m, s: res["modes"][m]["per_seed"][s]["ate_mm"]
    wins = [s for s in seeds if ate("fused", s) < min(ate("cyclevo", s), ate("feature", s))]
    res["fused_beats_both"] = wins
    json.dump(res, open(os.path.join(out, "results.json"), "w"), indent=2)
    lines += ["", f"fused ATE below both CycleVO alone and the feature odometry alone on "
              f"{len(wins)} of {len(seeds)} seeds ({' '.join(wins) or 'none'})"]
open(os.path.join(out, "results.md"), "w").write("\n".join(lines) + "\n")
print("\n".join(lines))
PY

# --- 5. the real frames
if [ -f "$jhu/intrinsics.yaml" ]; then
  echo "== real frames: $jhu (CycleVO alone; no depth maps there)"
  infer "$jhu" "$out/jhu_cyclevo" --no-map --set depth.backend=none
  cat "$out/jhu_cyclevo/eval.txt"
else
  echo "== no real frames at $jhu: skipped"
fi
echo "== done: $out/results.md, $out/results.json, $out/compare/report.html"
