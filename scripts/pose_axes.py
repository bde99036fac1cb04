#!/usr/bin/python3
"""Per-axis rotation of a pose-only trajectory against the ground truth (docs/cyclevo_training.md,
"What limits the rotation"). For each consecutive pair, the relative rotation as a rotation vector
in the camera frame (x right: pitch, y down: yaw, z forward: roll), in degrees; per axis the rms of
the truth, the rms of the error, their ratio, the correlation and the gain (least-squares slope of
the estimate against the truth). A gain near 0 means the network does not predict that axis.
Then the direction of travel: of the pairs where the camera advances (its step along its own view
axis, z, is forward) and of those where it withdraws, the share whose estimated step points the
same way along z, and the rotation error rms on each (a network that only ever predicts a forward
step scores 0 % on withdrawing pairs).
  /usr/bin/python3 scripts/pose_axes.py GT.txt EST.txt [GT2.txt EST2.txt ...]   (TUM files)
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pose_eval import quat_to_R as rotation, read_tum, steps_along_view_axis  # noqa: E402


def rotation_vector(M):
    angle = np.arccos(np.clip((np.trace(M) - 1) / 2, -1, 1))
    if angle < 1e-9:
        return np.zeros(3)
    axis = np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]]) / (2 * np.sin(angle))
    return angle * axis


def main(args):
    if len(args) < 2 or len(args) % 2:
        sys.exit(__doc__)
    for gt_path, est_path in zip(args[0::2], args[1::2]):
        gt, est = read_tum(gt_path), read_tum(est_path)
        n = min(len(gt), len(est))
        truth, estimate, error = [], [], []
        for k in range(n - 1):
            rg = rotation(gt[k, 4:8]).T @ rotation(gt[k + 1, 4:8])
            re = rotation(est[k, 4:8]).T @ rotation(est[k + 1, 4:8])
            truth.append(rotation_vector(rg))
            estimate.append(rotation_vector(re))
            error.append(rotation_vector(rg.T @ re))
        truth, estimate, error = (np.degrees(np.array(a)) for a in (truth, estimate, error))
        rms = lambda a: np.sqrt((a ** 2).mean(0))
        corr = [np.corrcoef(truth[:, i], estimate[:, i])[0, 1] for i in range(3)]
        gain = [np.polyfit(truth[:, i], estimate[:, i], 1)[0] for i in range(3)]
        print(f"{est_path}: pitch / yaw / roll (deg)")
        print("  truth rms", np.round(rms(truth), 3), " error rms", np.round(rms(error), 3),
              " ratio", np.round(rms(error) / rms(truth), 2))
        print("  correlation", np.round(corr, 2), " gain", np.round(gain, 2))
        step_z = steps_along_view_axis(gt[:n], est[:n])
        for name, pairs in (("advancing", step_z[:, 0] > 0), ("withdrawing", step_z[:, 0] < 0)):
            if pairs.any():
                same_way = np.mean(np.sign(step_z[pairs, 1]) == np.sign(step_z[pairs, 0]))
                print(f"  {name}: {pairs.sum()} pairs, estimate the same way along z "
                      f"{100 * same_way:.0f} %, rotation error rms {rms(error[pairs]).round(2)}")


if __name__ == "__main__":
    main(sys.argv[1:])
