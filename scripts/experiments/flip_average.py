#!/usr/bin/python3
"""Does a pose network's error change sign when its input is mirrored? If it does, averaging the
estimate of a pair with the un-mirrored estimate of the mirrored pair cancels that part.
Builds SEQ mirrored left-right (h), top-bottom (v) and both (hv: a half turn about the view axis)
in OUT/<flip>/ (frames, depth, principal point and ground truth mirrored together), runs
pose-only `bodyslam infer` with CHECKPOINT on each and on SEQ, turns each mirrored relative pose
back (prev_from_cur = D prev_from_cur' D, D = diag(-1, 1, 1), diag(1, -1, 1) or diag(-1, -1, 1)),
averages the relative poses of each combination (rotation vectors and steps), and scores every
combination with scripts/pose_eval.py (Sim3). docs/cyclevo_training.md, "Mirrored inputs".
  BODYSLAM=build/bodyslam /usr/bin/python3 scripts/experiments/flip_average.py CHECKPOINT SEQ OUT \
      [--set key=value ...]
"""
import argparse
import os
import subprocess
import sys

import numpy as np
import open3d as o3d

here = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(here, ".."))
from pose_axes import rotation_vector  # noqa: E402
from pose_eval import poses, read_tum, write_tum  # noqa: E402

MIRRORS = {"h": np.diag([-1.0, 1.0, 1.0]), "v": np.diag([1.0, -1.0, 1.0]), "hv": np.diag([-1.0, -1.0, 1.0])}
COMBOS = [("none",), ("h",), ("v",), ("hv",), ("none", "h"), ("none", "hv"), ("none", "h", "v", "hv")]


def mirror_image(src, dst, flip):
    a = np.asarray(o3d.io.read_image(src))
    if "h" in flip:
        a = a[:, ::-1]
    if "v" in flip:
        a = a[::-1]
    o3d.io.write_image(dst, o3d.geometry.Image(np.ascontiguousarray(a)))


def mirror_sequence(seq, dst, flip):
    """SEQ seen through a mirror: the pixels, the principal point and the poses (D T D)."""
    if os.path.exists(os.path.join(dst, "groundtruth.txt")):
        return
    for sub in ("rgb", "depth"):
        if not os.path.isdir(os.path.join(seq, sub)):
            continue
        os.makedirs(os.path.join(dst, sub), exist_ok=True)
        for name in sorted(os.listdir(os.path.join(seq, sub))):
            if name.endswith(".png"):
                mirror_image(os.path.join(seq, sub, name), os.path.join(dst, sub, name), flip)
    lines = open(os.path.join(seq, "intrinsics.yaml")).read().splitlines()
    size = {k: float(v) for k, v in (l.split(":", 1) for l in lines if l.split(":")[0] in ("width", "height"))}
    out = []
    for line in lines:
        key = line.split(":", 1)[0].strip()
        if key == "cx" and "h" in flip:
            line = f"cx: {size['width'] - 1 - float(line.split(':', 1)[1]):.17g}"
        if key == "cy" and "v" in flip:
            line = f"cy: {size['height'] - 1 - float(line.split(':', 1)[1]):.17g}"
        out.append(line)
    open(os.path.join(dst, "intrinsics.yaml"), "w").write("\n".join(out) + "\n")
    D = np.eye(4)
    D[:3, :3] = MIRRORS[flip]
    gt = read_tum(os.path.join(seq, "groundtruth.txt"))
    write_tum(os.path.join(dst, "groundtruth.txt"), gt[:, 0], [D @ T @ D for T in poses(gt)])


def exp_so3(w):
    angle = np.linalg.norm(w)
    if angle < 1e-12:
        return np.eye(3)
    k = w / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("checkpoint")
    ap.add_argument("sequence")
    ap.add_argument("out")
    ap.add_argument("--set", action="append", default=[], help="more infer overrides")
    a = ap.parse_args()
    root = os.path.abspath(os.path.join(here, "..", ".."))
    binary = os.environ.get("BODYSLAM", os.path.join(root, "build", "bodyslam"))
    seq, out = os.path.abspath(a.sequence), os.path.abspath(a.out)
    rel = {}
    for flip in ("none", "h", "v", "hv"):
        src = seq if flip == "none" else os.path.join(out, flip, "sequence")
        if flip != "none":
            mirror_sequence(seq, src, flip)
        run = os.path.join(out, flip, "infer")
        if not os.path.exists(os.path.join(run, "trajectory.txt")):
            cmd = [binary, "infer", "--config", os.path.join(root, "configs", "infer.yaml"), "--sequence", src,
                   "--out", run, "--no-map", "--set", "depth.backend=none", "--set",
                   f"pose.checkpoint={a.checkpoint}", "--set", "runtime.log_level=warning"]
            for s in a.set:
                cmd += ["--set", s]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        T = poses(read_tum(os.path.join(run, "trajectory.txt")))
        D = np.eye(4) if flip == "none" else np.diag([*np.diag(MIRRORS[flip]), 1.0])
        rel[flip] = [D @ (np.linalg.inv(T[k]) @ T[k + 1]) @ D for k in range(len(T) - 1)]
    gt_path = os.path.join(seq, "groundtruth.txt")
    stamps = read_tum(gt_path)[:, 0]
    specs = []
    for combo in COMBOS:
        Ts = [np.eye(4)]
        for k in range(len(rel["none"])):
            step = np.eye(4)
            step[:3, :3] = exp_so3(np.mean([rotation_vector(rel[f][k][:3, :3]) for f in combo], axis=0))
            step[:3, 3] = np.mean([rel[f][k][:3, 3] for f in combo], axis=0)
            Ts.append(Ts[-1] @ step)
        name = "+".join(combo)
        path = os.path.join(out, f"trajectory_{name}.txt")
        write_tum(path, stamps[: len(Ts)], Ts)
        specs.append(f"{name}={gt_path}:{path}")
    subprocess.run(["/usr/bin/python3", os.path.join(root, "scripts", "pose_eval.py"), binary,
                    os.path.join(out, "table.md"), *specs], check=True, stdout=subprocess.DEVNULL)
    for line in open(os.path.join(out, "table.md")):
        cells = line.split("|")
        print("|".join(cells[i] for i in (1, 3, 7, 9)))


if __name__ == "__main__":
    main()
