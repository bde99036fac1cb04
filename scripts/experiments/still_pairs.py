#!/usr/bin/python3
"""What does a pose network read on a frame paired with itself? It should read the identity: a
scope at rest has not moved. Builds SEQ's frames doubled (0, 0, 1, 1, ...: symbolic links) in
OUT/still, runs pose-only `bodyslam infer` with CHECKPOINT on it, and prints, over the still pairs
(k, k), the mean and rms rotation vector in the camera frame (pitch x, yaw y, roll z; degrees) and
the mean step length as a share of the median moving step. docs/cyclevo_training.md, "Passes" and
"The static pair".
  BODYSLAM=build/bodyslam /usr/bin/python3 scripts/experiments/still_pairs.py CHECKPOINT SEQ OUT \
      [--frames 150] [--set key=value ...]
"""
import argparse
import os
import subprocess
import sys

import numpy as np

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, ".."))
from pose_axes import rotation_vector  # noqa: E402
from pose_eval import quat_to_R, read_tum  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("sequence")
    ap.add_argument("out")
    ap.add_argument("--frames", type=int, default=150, help="source frames (each used twice)")
    ap.add_argument("--set", action="append", default=[], help="more infer overrides")
    a = ap.parse_args()
    root = os.path.abspath(os.path.join(here, "..", ".."))
    binary = os.environ.get("BODYSLAM", os.path.join(root, "build", "bodyslam"))
    seq, still = os.path.abspath(a.sequence), os.path.join(os.path.abspath(a.out), "still")
    os.makedirs(os.path.join(still, "rgb"), exist_ok=True)
    names = sorted(f for f in os.listdir(os.path.join(seq, "rgb")) if f.endswith(".png"))[: a.frames]
    gt = read_tum(os.path.join(seq, "groundtruth.txt"))
    with open(os.path.join(still, "groundtruth.txt"), "w") as g:
        for i, name in enumerate(names):
            for copy in range(2):
                k = 2 * i + copy
                link = os.path.join(still, "rgb", f"{k:06d}.png")
                if not os.path.lexists(link):
                    os.symlink(os.path.join(seq, "rgb", name), link)
                g.write(f"{k / 30.0:.9f} " + " ".join(f"{v:.17g}" for v in gt[i, 1:8]) + "\n")
    lines = [l for l in open(os.path.join(seq, "intrinsics.yaml")) if not l.startswith("num_frames")]
    with open(os.path.join(still, "intrinsics.yaml"), "w") as f:
        f.writelines(lines)
    run = os.path.join(os.path.abspath(a.out), "infer")
    cmd = [binary, "infer", "--config", os.path.join(root, "configs", "infer.yaml"), "--sequence", still,
           "--out", run, "--no-map", "--set", "depth.backend=none", "--set", f"pose.checkpoint={a.checkpoint}",
           "--set", "runtime.log_level=warning"]
    for s in a.set:
        cmd += ["--set", s]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    est = read_tum(os.path.join(run, "trajectory.txt"))
    rel = []
    for k in range(len(est) - 1):
        Ra, Rb = quat_to_R(est[k, 4:8]), quat_to_R(est[k + 1, 4:8])
        step = Ra.T @ (est[k + 1, 1:4] - est[k, 1:4])
        rel.append((k % 2 == 0, np.degrees(rotation_vector(Ra.T @ Rb)), np.linalg.norm(step)))
    still_rot = np.array([r for s, r, _ in rel if s])
    still_len = np.array([n for s, _, n in rel if s])
    moving_len = np.array([n for s, _, n in rel if not s])
    print(f"{a.checkpoint} on {a.sequence}: {len(still_rot)} still pairs (pitch / yaw / roll, deg)")
    print("  mean", np.round(still_rot.mean(0), 3), " rms", np.round(np.sqrt((still_rot ** 2).mean(0)), 3),
          f" step {100 * still_len.mean() / np.median(moving_len):.0f} % of the median moving step")


if __name__ == "__main__":
    main()
