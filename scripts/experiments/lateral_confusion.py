#!/usr/bin/python3
"""How much of a pose network's rotation error is the sideways step read as a turn?
For each NAME=GT:EST (TUM files; EST from pose-only `bodyslam infer`), per consecutive pair in the
earlier camera's frame, fits the yaw error (estimated minus true, degrees) on the true yaw and
the true step along x (mm), and the pitch error on the true pitch and the step along y:
  err = a * rotation + b * step + c
and prints a, b (degrees of error per mm of sideways step), c (the bias left), the share of the
error's variance the fit explains (R2), the sideways gain (slope of the estimated on the true
step after scaling the estimate by the median forward step) and the rms error.
docs/cyclevo_training.md, "The sideways step read as a turn".
  /usr/bin/python3 scripts/experiments/lateral_confusion.py NAME=GT.txt:EST.txt [...]
"""
import os
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, ".."))
from pose_axes import rotation_vector  # noqa: E402
from pose_eval import poses, read_tum  # noqa: E402


def relative(path):
    T = poses(read_tum(path))
    steps = [np.linalg.inv(T[k]) @ T[k + 1] for k in range(len(T) - 1)]
    rot = np.array([np.degrees(rotation_vector(s[:3, :3])) for s in steps])
    return rot, np.array([s[:3, 3] for s in steps])


def main(specs):
    print("| sequence | axis | a (per deg) | b (deg per mm) | c (deg) | R2 | sideways gain | rms error (deg) |")
    print("|---|---|---|---|---|---|---|---|")
    for spec in specs:
        name, files = spec.split("=", 1)
        gt_path, est_path = files.split(":", 1)
        rot_gt, t_gt = relative(gt_path)
        rot_est, t_est = relative(est_path)
        n = min(len(rot_gt), len(rot_est))
        rot_gt, t_gt, rot_est, t_est = rot_gt[:n], t_gt[:n] * 1000, rot_est[:n], t_est[:n]
        t_est = t_est * np.median(np.abs(t_gt[:, 2])) / max(np.median(np.abs(t_est[:, 2])), 1e-12)
        err = rot_est - rot_gt
        for axis, step_axis, label in ((1, 0, "yaw ~ x step"), (0, 1, "pitch ~ y step")):
            A = np.c_[rot_gt[:, axis], t_gt[:, step_axis], np.ones(n)]
            coef = np.linalg.lstsq(A, err[:, axis], rcond=None)[0]
            resid = err[:, axis] - A @ coef
            r2 = 1 - (resid ** 2).sum() / ((err[:, axis] - err[:, axis].mean()) ** 2).sum()
            gain = np.polyfit(t_gt[:, step_axis], t_est[:, step_axis], 1)[0]
            print(f"| {name} | {label} | {coef[0]:+.2f} | {coef[1]:+.2f} | {coef[2]:+.3f} | {r2:.2f} | "
                  f"{gain:.2f} | {np.sqrt((err[:, axis] ** 2).mean()):.2f} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
