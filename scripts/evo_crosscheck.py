#!/usr/bin/python3
"""Generate random trajectory pairs and evo's own numbers for them (tests/eval/evo_crosscheck_test).

This script contains no evo code: it builds trajectories with numpy/scipy, writes them as TUM files,
and calls evo's public API (file_interface.read_tum_trajectory_file, sync.associate_trajectories,
main_ape.ape, main_rpe.rpe, PosePath3D.align, metrics.id_pairs_from_delta, metrics.RPE) from an evo
installation or source tree given with --evo. The numbers evo returns are written to
<out>/evo_results.json; tests/eval/evo_crosscheck_test.cc runs our metrics on the same files and
requires agreement to 1e-6 relative (1e-9 absolute near zero).

Usage:
  /usr/bin/python3 scripts/evo_crosscheck.py --evo /tmp/evo_src:/tmp/evo_src/shims \
      --out tests/eval/data/evo_random --pairs 30 --seed 20261212
"""

import argparse
import copy
import json
import os
import platform
import sys

import numpy as np
from scipy.spatial.transform import Rotation

# Pair kinds, cycled over the pairs; each draws its own random parameters.
KINDS = [
    "same_stamps_se3",      # identical stamps, est = SE(3) x gt + noise
    "sim3_rates_drift",     # est at another rate, Sim(3) x gt + noise + drift, jitter
    "drops_est",            # est loses 20-50 % of its poses
    "drops_gt",             # gt loses poses so that it is the shorter one
    "jitter_beyond",        # jitter about max_diff: some poses fall out of the window
    "max_diff_edge",        # stamp differences printed as exactly max_diff (+- 1 us)
    "offset",               # est clock shifted, t_offset given back to the association
    "duplicates",           # sparse long trajectory: several short poses match one long pose
    "equal_count",          # same pose count, different stamps (ref searched in est)
    "large_rotation",       # large orientation errors (APE angles up to ~180 deg)
    "exact_copy",           # est == gt: all errors are rounding noise around zero
    "tum_4_digits",         # quaternions printed with 4 decimals as real TUM files (normalised)
    "index_stamps",         # KITTI-like: stamps 0, 1, 2, ... long drifting path
    "tiny_scale",           # est scale 0.02: sim3 scale far from 1
    "planar",               # ground-vehicle motion in z = 0 with yaw only: rank-2 covariance
    "collinear_axis",       # positions exactly on the x axis: evo refuses to align, so must we
    "ties",                 # short stamps exactly halfway between long ones (argmin: first)
    "disjoint",             # no stamp within max_diff: evo refuses to associate, so must we
]

# Kinds whose stamps are Unix-epoch sized (~1.3e9 s, as TUM RGB-D files print them).
EPOCH_KINDS = ("sim3_rates_drift", "drops_gt", "jitter_beyond", "offset", "ties")


def random_rotation(rng, max_angle=np.pi):
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return Rotation.from_rotvec(axis * rng.uniform(0, max_angle))


class SmoothMotion:
    """A smooth world_from_cam motion: sums of sinusoids for position and rotation vector."""

    def __init__(self, rng, extent=1.0, turn=1.0, speed=1.0):
        self.freq = rng.uniform(0.05, 0.6, size=(3, 3)) * speed
        self.amp = rng.uniform(0.2, 1.0, size=(3, 3)) * extent
        self.phase = rng.uniform(0, 2 * np.pi, size=(3, 3))
        self.vel = rng.normal(size=3) * 0.1 * extent * speed
        self.rfreq = rng.uniform(0.05, 0.5, size=(3, 2)) * speed
        self.ramp = rng.uniform(0.1, 0.8, size=(3, 2)) * turn
        self.rphase = rng.uniform(0, 2 * np.pi, size=(3, 2))
        self.r0 = random_rotation(rng)
        self.p0 = rng.normal(size=3) * extent

    def pose(self, t):
        p = self.p0 + self.vel * t + np.sum(
            self.amp * np.sin(2 * np.pi * self.freq * t + self.phase), axis=1)
        rv = np.sum(self.ramp * np.sin(2 * np.pi * self.rfreq * t + self.rphase), axis=1)
        T = np.eye(4)
        T[:3, :3] = (self.r0 * Rotation.from_rotvec(rv)).as_matrix()
        T[:3, 3] = p
        return T


def perturb(rng, T, sigma_t, sigma_r):
    out = T.copy()
    out[:3, 3] += rng.normal(size=3) * sigma_t
    out[:3, :3] = out[:3, :3] @ Rotation.from_rotvec(rng.normal(size=3) * sigma_r).as_matrix()
    return out


def sim3(rng, scale):
    S = np.eye(4)
    S[:3, :3] = random_rotation(rng).as_matrix()
    S[:3, 3] = rng.normal(size=3) * 2.0
    return S, scale


def apply_sim3(S, s, T):
    out = T.copy()
    out[:3, :3] = S[:3, :3] @ T[:3, :3]
    out[:3, 3] = s * (S[:3, :3] @ T[:3, 3]) + S[:3, 3]
    return out


def drifted(rng, poses, sigma_t, sigma_r):
    """Right-multiplied accumulated drift D_k = D_{k-1} exp(noise)."""
    D = np.eye(4)
    out = []
    for T in poses:
        step = np.eye(4)
        step[:3, :3] = Rotation.from_rotvec(rng.normal(size=3) * sigma_r).as_matrix()
        step[:3, 3] = rng.normal(size=3) * sigma_t
        D = D @ step
        out.append(T @ D)
    return out


def stamps_at_rate(rng, t0, duration, rate):
    n = max(int(duration * rate), 8)
    return t0 + np.arange(n) / rate


def format_line(t, T, tfmt, qdigits):
    q = Rotation.from_matrix(T[:3, :3]).as_quat()  # x y z w
    if q[3] < 0:
        q = -q
    p = T[:3, 3]
    return (tfmt % t) + " " + " ".join("%.10g" % v for v in p) + " " + " ".join(
        ("%." + str(qdigits) + "f") % v for v in q)


def write_tum(path, stamps, poses, tfmt="%.6f", qdigits=9):
    with open(path, "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw\n")
        for t, T in zip(stamps, poses):
            f.write(format_line(t, T, tfmt, qdigits) + "\n")


def make_pair(rng, kind):
    """Returns gt_stamps, gt_poses, est_stamps, est_poses, max_diff, t_offset, file options."""
    motion = SmoothMotion(rng, extent=rng.uniform(0.3, 3.0), turn=rng.uniform(0.3, 1.5))
    max_diff = 0.01
    t_offset = 0.0
    opts = {"tfmt": "%.6f", "qdigits": 9}
    t0 = rng.uniform(0, 1000) + (1.3e9 if kind in EPOCH_KINDS else 0.0)
    duration = rng.uniform(3, 6)
    S, s = sim3(rng, rng.uniform(0.3, 3.0))
    noise_t, noise_r = rng.uniform(0.002, 0.03), rng.uniform(0.002, 0.02)

    gt_rate = rng.choice([10.0, 15.0, 20.0])
    gt_t = stamps_at_rate(rng, t0, duration, gt_rate)
    est_t = gt_t.copy()

    if kind == "same_stamps_se3":
        s = 1.0
    elif kind == "sim3_rates_drift":
        gt_t = stamps_at_rate(rng, t0, duration, 25.0)
        est_t = stamps_at_rate(rng, t0 + 0.013, duration - 0.5, 9.0)
        est_t = est_t + rng.normal(size=est_t.size) * 0.002
    elif kind == "drops_est":
        keep = rng.uniform(size=est_t.size) > rng.uniform(0.2, 0.5)
        keep[:3] = True
        est_t = est_t[keep] + rng.normal(size=keep.sum()) * 0.001
    elif kind == "drops_gt":
        est_t = stamps_at_rate(rng, t0, duration, gt_rate)
        keep = rng.uniform(size=gt_t.size) > 0.4
        keep[:3] = True
        gt_t = gt_t[keep]
    elif kind == "jitter_beyond":
        est_t = est_t + rng.normal(size=est_t.size) * 0.009
    elif kind == "max_diff_edge":
        # Stamps on a 1 ms grid (exact decimals in the files); est = gt + 10 ms exactly, or
        # +- 1 ms around it, so |dt| is max_diff up to the binary rounding of each difference.
        gt_t = np.round(t0, 3) + np.arange(gt_t.size) * 0.05
        est_t = gt_t + rng.choice([0.009, 0.010, 0.010, 0.011, -0.010, -0.011], size=gt_t.size)
        gt_t = np.round(gt_t, 3)
        est_t = np.round(est_t, 3)
    elif kind == "offset":
        t_offset = float(np.round(rng.uniform(-2, 2), 3))
        # evo: est stamps + t_offset ~ gt stamps. Poses are dropped from est or from gt, so
        # that either one is the shorter (evo negates the offset when est is the longer).
        est_t = gt_t - t_offset + rng.normal(size=gt_t.size) * 0.002
        keep = rng.uniform(size=est_t.size) > 0.2
        keep[:3] = True
        if rng.uniform() < 0.5:
            est_t = est_t[keep]
        else:
            gt_t = gt_t[keep]
    elif kind == "duplicates":
        gt_t = stamps_at_rate(rng, t0, 14.0, 5.0)                # long (70 poses), sparse
        est_t = stamps_at_rate(rng, t0 + 3.0, 3.5, 14.0)          # short (49), dense
        max_diff = 0.06
    elif kind == "equal_count":
        est_t = gt_t + 0.004 + rng.normal(size=gt_t.size) * 0.001
    elif kind == "large_rotation":
        noise_r = 0.6
    elif kind == "exact_copy":
        S, s = np.eye(4), 1.0
        noise_t, noise_r = 0.0, 0.0
    elif kind == "tum_4_digits":
        opts["qdigits"] = 4
        opts["tfmt"] = "%.4f"
    elif kind == "index_stamps":
        motion = SmoothMotion(rng, extent=20.0, turn=1.0, speed=0.05)
        gt_t = np.arange(rng.integers(60, 110)).astype(float)
        est_t = gt_t.copy()
        opts["tfmt"] = "%.1f"
        max_diff = 0.0  # exact matches only
    elif kind == "tiny_scale":
        s = 0.02
    elif kind == "disjoint":
        est_t = gt_t + 0.5 * (gt_t[1] - gt_t[0])  # halfway: |dt| = 25-50 ms > max_diff
    elif kind in ("planar", "collinear_axis"):
        pass  # poses built below
    elif kind == "ties":
        # Long (gt) on a 20 ms grid, short (est) on the odd 10 ms points between: each est stamp
        # is equidistant (in decimal) from two gt stamps; binary rounding and argmin's first
        # minimum decide, identically in evo and in ours.
        base = np.round(t0, 2)
        gt_t = np.round(base + np.arange(120) * 0.02, 2)
        est_t = np.round(base + 0.01 + np.arange(0, 119, 2) * 0.02, 2)
        max_diff = 0.01
    else:
        raise ValueError(kind)

    # The motion is a function of the time since the start (stamps may be ~1.3e9 s).
    t_ref = float(np.floor(t0))
    if kind == "planar":
        def pose_fn(t, m=motion):
            T = m.pose(t - t_ref)
            yaw = np.arctan2(T[1, 0], T[0, 0])
            out = np.eye(4)
            out[:3, :3] = Rotation.from_rotvec([0, 0, yaw]).as_matrix()
            out[:2, 3] = T[:2, 3]
            return out
    elif kind == "collinear_axis":
        def pose_fn(t, m=motion):
            T = m.pose(t - t_ref)
            T[1, 3] = 0.0
            T[2, 3] = 0.0
            return T
    else:
        def pose_fn(t, m=motion):
            return m.pose(t - t_ref)
    gt_poses = [pose_fn(t) for t in gt_t]
    est_true = [pose_fn(t) for t in est_t]  # est sampled at its own (true) times
    if kind in ("sim3_rates_drift", "drops_est", "drops_gt", "index_stamps", "tiny_scale"):
        est_true = drifted(rng, est_true, noise_t * 0.3, noise_r * 0.3)
    est_poses = [apply_sim3(S, s, perturb(rng, T, noise_t, noise_r)) for T in est_true]
    if kind == "planar":  # the estimate stays planar too: yaw-only noise, z = 0, no Sim(3)
        est_poses = []
        for T in est_true:
            E = T.copy()
            E[:2, 3] += rng.normal(size=2) * noise_t
            E[:3, :3] = E[:3, :3] @ Rotation.from_rotvec([0, 0, rng.normal() * noise_r]).as_matrix()
            est_poses.append(E)
    if kind == "collinear_axis":  # scaled and shifted along x only: still exactly collinear
        est_poses = []
        for T in est_true:
            E = perturb(rng, T, 0.0, noise_r)
            E[0, 3] = s * T[0, 3] + 0.5 + rng.normal() * noise_t
            est_poses.append(E)
    if kind == "exact_copy":
        est_poses = [T.copy() for T in gt_poses]
    return gt_t, gt_poses, est_t, est_poses, max_diff, t_offset, opts


def rotation_probes(rng, lie_algebra):
    """Rotation matrices and evo's lie_algebra.so3_log_angle (degrees) of each: angles near 0 and
    near 180 deg about random and axis-aligned axes (each branch of scipy's from_matrix), and
    matrices perturbed off SO(3) by up to ~1e-7 (within evo's is_so3 tolerance, as chained
    float32 KITTI poses are)."""
    probes = []
    angles = [0.0, 1e-12, 1e-8, 1e-5, 1e-3, 0.5e-3, 2e-3, 0.1, 1.0, 2.0, 3.0, np.pi - 1e-3,
              np.pi - 1e-6, np.pi - 1e-9, np.pi]
    axes = [np.eye(3)[i] for i in range(3)] + [rng.normal(size=3) for _ in range(3)]
    for angle in angles:
        for axis in axes:
            for off in (0.0, 1e-7):
                R = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()
                R = R + rng.normal(size=(3, 3)) * off
                try:
                    value = lie_algebra.so3_log_angle(R, degrees=True)
                except Exception:
                    continue  # not SO(3) by evo's check: no probe
                probes.append({"R": [float(v) for v in R.ravel()], "deg": float(value)})
    return probes


def stats_dict(d):
    return {k: float(d[k]) for k in ("rmse", "mean", "median", "std", "min", "max", "sse")}


def index_of(stamps, values):
    """Positions of `values` in the strictly increasing `stamps` (exact float equality)."""
    ids = np.searchsorted(stamps, values)
    assert np.all(stamps[ids] == values)
    return [int(i) for i in ids]


def run_evo(evo, gt_path, est_path, max_diff, t_offset, rpe_configs):
    fi, sync, metrics, ape_fn, rpe_fn = evo
    ref = fi.read_tum_trajectory_file(gt_path)
    est = fi.read_tum_trajectory_file(est_path)
    try:
        ref_a, est_a = sync.associate_trajectories(ref, est, max_diff, t_offset)
    except Exception as e:  # evo refuses to associate: record it
        return {"evo_error": "%s: %s" % (type(e).__name__, e)}
    out = {
        "assoc": {
            "n": int(ref_a.num_poses),
            "ref_idx": index_of(ref.timestamps, ref_a.timestamps),
            "est_idx": index_of(est.timestamps, est_a.timestamps),
        },
        "aligns": {},
    }
    rel = metrics.PoseRelation
    for align in ("none", "se3", "sim3"):
        do_align, correct_scale = align != "none", align == "sim3"
        entry = {}
        if do_align:
            probe = copy.deepcopy(est_a)
            try:
                r_a, t_a, s_a = probe.align(ref_a, correct_scale)
            except Exception as e:  # evo refuses to align (degenerate): record it
                out["aligns"][align] = {"evo_error": "%s: %s" % (type(e).__name__, e)}
                continue
            entry["scale"] = float(s_a)
            entry["rotation"] = [float(v) for v in np.asarray(r_a).ravel()]
            entry["translation"] = [float(v) for v in np.asarray(t_a).ravel()]
        else:
            probe = copy.deepcopy(est_a)
        entry["ape"] = {}
        for name in ("translation_part", "rotation_angle_deg", "full_transformation"):
            res = ape_fn(copy.deepcopy(ref_a), copy.deepcopy(est_a), rel[name],
                         align=do_align, correct_scale=correct_scale)
            entry["ape"][name] = stats_dict(res.stats)
            entry["ape"][name]["n"] = int(len(res.np_arrays["error_array"]))
        entry["rpe"] = []
        for cfg in rpe_configs:
            unit = metrics.Unit.frames if cfg["delta_unit"] == "frames" else metrics.Unit.meters
            delta = int(cfg["delta"]) if cfg["delta_unit"] == "frames" else float(cfg["delta"])
            item = dict(cfg)
            try:
                # The pairs evo uses: id_pairs_from_delta on the aligned estimate (or the
                # reference), exactly as metrics.RPE.process_data calls it.
                src = ref_a if cfg["pairs_from_reference"] else probe
                pairs = metrics.id_pairs_from_delta(src.poses_se3, delta, unit)
                if cfg["delta_unit"] == "frames":
                    item["num_pairs"] = len(pairs)  # frames pairs are 0-d, d-2d, ...: count only
                else:
                    item["pairs"] = [int(v) for ij in pairs for v in ij]
                for name in ("translation_part", "rotation_angle_deg", "full_transformation"):
                    res = rpe_fn(copy.deepcopy(ref_a), copy.deepcopy(est_a), rel[name], delta,
                                 unit, all_pairs=False,
                                 pairs_from_reference=cfg["pairs_from_reference"],
                                 align=do_align, correct_scale=correct_scale)
                    item[name] = stats_dict(res.stats)
                    item[name]["n"] = int(len(res.np_arrays["error_array"]))
                    assert item[name]["n"] == len(pairs)
            except Exception as e:  # evo refuses (e.g. no pairs for this delta): record it
                item = dict(cfg)
                item["evo_error"] = "%s: %s" % (type(e).__name__, e)
            entry["rpe"].append(item)
        out["aligns"][align] = entry
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--evo", required=True,
                    help="path(s) to prepend to sys.path to import evo (os.pathsep-separated)")
    ap.add_argument("--out", required=True, help="output folder (TUM files + evo_results.json)")
    ap.add_argument("--pairs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=20261212)
    args = ap.parse_args()

    for p in reversed(args.evo.split(os.pathsep)):
        sys.path.insert(0, os.path.abspath(p))
    import evo
    import scipy
    from evo.core import lie_algebra, metrics, sync
    from evo.main_ape import ape
    from evo.main_rpe import rpe
    from evo.tools import file_interface
    evo_api = (file_interface, sync, metrics, ape, rpe)

    os.makedirs(args.out, exist_ok=True)
    rng = np.random.default_rng(args.seed)
    pairs = []
    for k in range(args.pairs):
        kind = KINDS[k % len(KINDS)]
        name = "pair_%02d_%s" % (k, kind)
        gt_t, gt_poses, est_t, est_poses, max_diff, t_offset, opts = make_pair(rng, kind)
        gt_file, est_file = name + "_gt.txt", name + "_est.txt"
        write_tum(os.path.join(args.out, gt_file), gt_t, gt_poses, **opts)
        write_tum(os.path.join(args.out, est_file), est_t, est_poses, **opts)
        # Path length of the ground truth over the estimate's time span sets the metre deltas
        # (evo's --delta-unit m).
        span = (gt_t >= est_t.min() + t_offset - 0.1) & (gt_t <= est_t.max() + t_offset + 0.1)
        if span.sum() < 2:
            span[:] = True
        gt_xyz = np.array([T[:3, 3] for T, inside in zip(gt_poses, span) if inside])
        path = float(np.sum(np.linalg.norm(np.diff(gt_xyz, axis=0), axis=1)))
        delta_m = float("%.3g" % (path * rng.uniform(0.08, 0.2)))
        rpe_configs = [
            {"delta": 1, "delta_unit": "frames", "pairs_from_reference": False},
            {"delta": int(rng.integers(2, 8)), "delta_unit": "frames",
             "pairs_from_reference": False},
            {"delta": delta_m, "delta_unit": "m", "pairs_from_reference": False},
            {"delta": delta_m, "delta_unit": "m", "pairs_from_reference": True},
        ]
        if kind == "tiny_scale":  # metre delta larger than the unaligned estimate's path
            rpe_configs.append({"delta": float("%.3g" % (path * 0.6)), "delta_unit": "m",
                                "pairs_from_reference": False})
        result = run_evo(evo_api, os.path.join(args.out, gt_file),
                         os.path.join(args.out, est_file), max_diff, t_offset, rpe_configs)
        entry = {"name": name, "kind": kind, "gt": gt_file, "est": est_file,
                 "max_diff": max_diff, "t_offset": t_offset}
        entry.update(result)
        pairs.append(entry)
        print("%s: gt %d, est %d, associated %s" % (
            name, len(gt_t), len(est_t), result["assoc"]["n"] if "assoc" in result else "-"))

    rotations = rotation_probes(rng, lie_algebra)

    meta = {
        "evo_version": evo.__version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "seed": args.seed,
        "pairs": args.pairs,
        "command": "/usr/bin/python3 scripts/evo_crosscheck.py --evo EVO_PATH --out %s "
                   "--pairs %d --seed %d" % (args.out, args.pairs, args.seed),
    }
    # One pair per line keeps the file diffable and small.
    with open(os.path.join(args.out, "evo_results.json"), "w") as f:
        f.write('{"meta": ' + json.dumps(meta) + ',\n "pairs": [\n')
        f.write(",\n".join(json.dumps(p, separators=(",", ":")) for p in pairs))
        f.write("\n],\n \"rotations\": [\n")
        f.write(",\n".join(json.dumps(r, separators=(",", ":")) for r in rotations))
        f.write("\n]}\n")


if __name__ == "__main__":
    main()
