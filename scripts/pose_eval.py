#!/usr/bin/env python3
"""Scores pose-only trajectories (issue #16's acceptance): Sim3 ATE (% of path), RRE, and the two
trivial baselines of colon_eval's EXPECTED.md, computed here the same way for every sequence:
  const_velocity  the first ground-truth step repeated (Sim3 ATE via `bodyslam eval traj`)
  no_rotation     RRE of predicting the identity rotation for every consecutive pair
and the direction of travel: of the pairs where the camera withdraws (its true step along its own
view axis is backwards), the share where the estimate steps backwards too ("none" when the camera
never withdraws; scripts/pose_axes.py splits the rotation error the same way).
Usage: pose_eval.py BODYSLAM OUT_MD NAME=GT.txt:EST.txt [NAME=GT:EST ...]
Writes a markdown table to OUT_MD and prints it. Numbers come from `bodyslam eval traj --json`.
"""
import json
import math
import os
import subprocess
import sys
import tempfile

import numpy as np


def read_tum(path):
    rows = []
    for line in open(path):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        rows.append([float(v) for v in line.split()[:8]])
    return np.array(rows)


def quat_to_R(q):  # x y z w
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def R_to_quat(R):
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2, R[2, 1] - R[1, 2])
    y = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2, R[0, 2] - R[2, 0])
    z = math.copysign(math.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2, R[1, 0] - R[0, 1])
    return np.array([x, y, z, w])


def poses(tum):
    out = []
    for r in tum:
        T = np.eye(4)
        T[:3, :3] = quat_to_R(r[4:8])
        T[:3, 3] = r[1:4]
        out.append(T)
    return out


def steps_along_view_axis(gt, est):
    """Per consecutive pair, the true and the estimated step along the earlier camera's view axis
    (z of prev_from_cur): [pairs, 2]. Negative: the camera withdraws."""
    Tg, Te = poses(gt), poses(est)
    return np.array([[(np.linalg.inv(T[k]) @ T[k + 1])[2, 3] for T in (Tg, Te)]
                     for k in range(min(len(Tg), len(Te)) - 1)])


def write_tum(path, stamps, Ts):
    with open(path, "w") as f:
        for t, T in zip(stamps, Ts):
            q = R_to_quat(T[:3, :3])
            f.write("%.6f %s %s\n" % (t, " ".join("%.9f" % v for v in T[:3, 3]),
                                      " ".join("%.9f" % v for v in q)))


def eval_traj(bodyslam, gt, est, align):
    with tempfile.TemporaryDirectory() as d:
        js = os.path.join(d, "r.json")
        subprocess.run([bodyslam, "eval", "traj", "--gt", gt, "--est", est, "--align", align,
                        "--json", js], check=True, stdout=subprocess.DEVNULL)
        return json.load(open(js))


def metric(result, name):
    for key in (name, name.lower()):
        if key in result:
            v = result[key]
            return v["rmse"] if isinstance(v, dict) else v
    raise KeyError(name)


def main():
    bodyslam, out_md = sys.argv[1], sys.argv[2]
    rows = []
    for spec in sys.argv[3:]:
        name, files = spec.split("=", 1)
        gt_path, est_path = files.split(":", 1)
        gt = read_tum(gt_path)
        Tg = poses(gt)
        path = sum(np.linalg.norm(Tg[k + 1][:3, 3] - Tg[k][:3, 3]) for k in range(len(Tg) - 1))
        # Baselines.
        step = np.linalg.inv(Tg[0]) @ Tg[1]
        Tc = [Tg[0]]
        for _ in range(len(Tg) - 1):
            Tc.append(Tc[-1] @ step)
        no_rot = math.sqrt(np.mean([
            math.acos(max(-1.0, min(1.0, (np.trace((np.linalg.inv(Tg[k]) @ Tg[k + 1])[:3, :3]) - 1) / 2))) ** 2
            for k in range(len(Tg) - 1)])) * 180 / math.pi
        with tempfile.TemporaryDirectory() as d:
            cv_path = os.path.join(d, "const_velocity.txt")
            write_tum(cv_path, gt[:, 0], Tc)
            cv = eval_traj(bodyslam, gt_path, cv_path, "sim3")
        # The direction of travel: of the pairs where the camera withdraws (its step along its own
        # view axis is backwards), the share the estimate also steps backwards on.
        step_z = steps_along_view_axis(gt, read_tum(est_path))
        back = step_z[:, 0] < 0
        withdrawing = (int(back.sum()), float(np.mean(step_z[back, 1] < 0)) if back.any() else None)
        est = eval_traj(bodyslam, gt_path, est_path, "sim3")
        est_se3 = eval_traj(bodyslam, gt_path, est_path, "se3")
        rows.append(dict(name=name, path=path, ate=est["ate"]["rmse"], ate_se3=est_se3["ate"]["rmse"],
                         rre=est["rre_deg"]["rmse"] if "rre_deg" in est else est["rre"]["rmse"],
                         cv_ate=cv["ate"]["rmse"], no_rot=no_rot, withdrawing_pairs=withdrawing[0],
                         withdrawing_right=withdrawing[1]))
    lines = ["| sequence | path (m) | ATE Sim3 (% path) | ATE SE3 (% path) | const. velocity ATE (% path) | "
             "ATE vs const. velocity | RRE (deg) | no-rotation RRE (deg) | RRE / no-rotation | "
             "withdrawing pairs: stepped back |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        back = ("%d %% of %d" % (round(100 * r["withdrawing_right"]), r["withdrawing_pairs"])
                if r["withdrawing_pairs"] else "none")
        lines.append("| %s | %.3f | %.2f | %.2f | %.2f | %.2fx better | %.3f | %.3f | %.2f | %s |" % (
            r["name"], r["path"], 100 * r["ate"] / r["path"], 100 * r["ate_se3"] / r["path"],
            100 * r["cv_ate"] / r["path"], r["cv_ate"] / max(r["ate"], 1e-12), r["rre"], r["no_rot"],
            r["rre"] / r["no_rot"], back))
    text = "\n".join(lines) + "\n"
    open(out_md, "w").write(text)
    json.dump(rows, open(os.path.splitext(out_md)[0] + ".json", "w"), indent=1)
    print(text)


if __name__ == "__main__":
    main()
