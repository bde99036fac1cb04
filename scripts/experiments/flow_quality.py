#!/usr/bin/python3
"""How good is DenseFlow (model.flow_input) on a sequence with depth and poses? For pairs k -> k+1
at the pose network's input (shorter side 96, centre crop 96; the crop intrinsics fx = 0.375 x 180
for the default camera, or the sequence's own scaled), the flow of the true depth and pose is the
reference. Prints, per pyramid setting (model.flow_levels), the median end-point error and the
roll read off the flow: the least-squares rotation of the flow field about the crop centre
(fitted together with a uniform shift and a divergence), its correlation and gain (slope)
against the true roll. The sign is flipped (the image turns opposite to the camera), so a perfect
flow gives +1 / +1. docs/cyclevo_training.md, "The flow's pyramid".
  /usr/bin/python3 scripts/experiments/flow_quality.py [--pairs 70] [--levels 3 4 3,4] SEQ...
"""
import argparse
import glob
import os
import sys

import numpy as np
import open3d as o3d
import torch
import torch.nn.functional as F

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, ".."))
sys.path.insert(0, os.path.join(here, "..", "..", "bench"))
from pose_axes import rotation_vector  # noqa: E402
from pose_eval import quat_to_R, read_tum  # noqa: E402
import cyclevo_peer as peer  # noqa: E402
from pose_probe import read_intrinsics  # noqa: E402

CROP = 96


def to_crop(t, mode):
    H, W = t.shape[2:]
    s = CROP / min(H, W)
    size = (round(H * s), round(W * s))
    if mode == "bilinear":
        t = F.interpolate(t, size=size, mode=mode, align_corners=False, antialias=True)
    else:
        t = F.interpolate(t, size=size, mode=mode)
    h, w = t.shape[2:]
    y0, x0 = (h - CROP) // 2, (w - CROP) // 2
    return t[:, :, y0:y0 + CROP, x0:x0 + CROP], s, x0, y0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--pairs", type=int, default=70, help="pairs per sequence (every other frame)")
    ap.add_argument("--levels", nargs="+", default=["3", "4", "3,4"])
    ap.add_argument("sequences", nargs="+")
    a = ap.parse_args()
    torch.set_num_threads(1)
    yy, xx = np.mgrid[0:CROP, 0:CROP]
    c = (CROP - 1) / 2
    x, y = (xx - c).ravel(), (yy - c).ravel()
    m = np.sqrt(x * x + y * y) < CROP / 2 - 2
    n = m.sum()
    A = np.zeros((2 * n, 4))
    A[:n, 0] = 1
    A[n:, 1] = 1
    A[:n, 2], A[n:, 2] = -y[m], x[m]
    A[:n, 3], A[n:, 3] = x[m], y[m]

    def roll_of(flow):
        b = np.concatenate([flow[0].ravel()[m], flow[1].ravel()[m]])
        return -np.degrees(np.linalg.lstsq(A, b, rcond=None)[0][2])

    for seq in a.sequences:
        k = read_intrinsics(os.path.join(seq, "intrinsics.yaml"))
        unit = k.get("depth_unit_m", 1e-3)
        gt = read_tum(os.path.join(seq, "groundtruth.txt"))
        rgb = sorted(glob.glob(os.path.join(seq, "rgb", "*.png")))
        dep = sorted(glob.glob(os.path.join(seq, "depth", "*.png")))

        def pose(i):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = quat_to_R(gt[i, 4:8]), gt[i, 1:4]
            return T

        firsts, seconds, flows, rolls = [], [], [], []
        for i in range(0, min(2 * a.pairs, len(rgb) - 1), 2):
            im = [torch.from_numpy(np.asarray(o3d.io.read_image(f), dtype=np.float32)[:, :, :3] / 255)
                  .permute(2, 0, 1)[None] for f in (rgb[i], rgb[i + 1])]
            (f1, s, x0, y0), (f2, _, _, _) = to_crop(im[0], "bilinear"), to_crop(im[1], "bilinear")
            z = to_crop(torch.from_numpy(np.asarray(o3d.io.read_image(dep[i]), dtype=np.float32) * unit)
                        [None, None], "nearest")[0][0, 0].numpy()
            fx, fy = k["fx"] * s, k["fy"] * s
            cx, cy = (k["cx"] + 0.5) * s - 0.5 - x0, (k["cy"] + 0.5) * s - 0.5 - y0
            K = np.array([[fx, 0, cx], [0, fy, cy], [0, 0, 1]])
            X = (np.linalg.inv(K) @ np.stack([xx.ravel(), yy.ravel(), np.ones(CROP * CROP)])) * z.ravel()
            T = np.linalg.inv(pose(i + 1)) @ pose(i)
            p = K @ (T[:3, :3] @ X + T[:3, 3:4])
            p = p[:2] / p[2]
            flows.append(np.stack([p[0] - xx.ravel(), p[1] - yy.ravel()]).reshape(2, CROP, CROP))
            rolls.append(np.degrees(rotation_vector(pose(i)[:3, :3].T @ pose(i + 1)[:3, :3]))[2])
            firsts.append(f1 * 2 - 1)
            seconds.append(f2 * 2 - 1)
        first, second = torch.cat(firsts), torch.cat(seconds)
        truth, rolls = np.array(flows), np.array(rolls)
        print(f"{seq}: {len(rolls)} pairs, true flow rms {np.sqrt((truth ** 2).sum(1).mean()):.2f} px, "
              f"true roll rms {np.sqrt((rolls ** 2).mean()):.2f} deg")
        for levels in a.levels:
            depths = [int(v) for v in levels.split(",")]
            est = peer.dense_flow(first, second, depths).numpy()
            err = np.median(np.linalg.norm(est - truth, axis=1))
            read = np.array([roll_of(f) for f in est])
            print(f"  flow_levels [{levels}]: median error {err:.2f} px, roll corr "
                  f"{np.corrcoef(rolls, read)[0, 1]:.2f} gain {np.polyfit(rolls, read, 1)[0]:.2f}")


if __name__ == "__main__":
    main()
