#!/usr/bin/python3
"""The peer of the SLAM loop's comparison (scripts/slam_compare.sh): Open3D's hybrid RGB-D odometry
(Steinbruecker et al. 2011 photometric term + Park et al. 2017 geometric term,
open3d.pipelines.odometry.compute_rgbd_odometry with RGBDOdometryJacobianFromHybridTerm), the
translation source of the BodySLAM authors' pipeline, chained frame to frame on a sequence folder
(rgb/, depth/, intrinsics.yaml, groundtruth.txt for the timestamps) with the same depth maps.

  /usr/bin/python3 scripts/open3d_rgbd_odometry.py SEQ OUT/trajectory.txt [--max-depth 0.3]

Writes a TUM trajectory (world = the first camera, first pose identity; timestamps those of
groundtruth.txt, else index / fps). Where Open3D reports failure for a pair, the previous step is
repeated (constant velocity, as the loop's feature odometry does) and the pair is counted.
Open3D's OdometryOption defaults otherwise (depth_diff_max 0.03 m, 20/10/5 iterations).
"""
import argparse
import os
import sys

import numpy as np
import open3d as o3d


def quaternion_xyzw(R):
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    tr = np.trace(R)
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i] = 0.25 * s
        q[j] = (R[j, i] + R[i, j]) / s
        q[k] = (R[k, i] + R[i, k]) / s
    q = np.array(q)
    return q / np.linalg.norm(q)


def read_intrinsics(path):
    values = {}
    for line in open(path):
        line = line.split("#")[0].strip()
        if ":" not in line:
            continue
        key, value = line.split(":", 1)
        values[key.strip()] = value.strip()
    need = ["width", "height", "fx", "fy", "cx", "cy"]
    missing = [k for k in need if k not in values]
    if missing:
        sys.exit(f"{path}: missing {', '.join(missing)}")
    return values


def timestamps(seq, n, fps):
    gt = os.path.join(seq, "groundtruth.txt")
    if os.path.exists(gt):
        t = [float(l.split()[0]) for l in open(gt) if l.strip() and not l.startswith("#")]
        if len(t) >= n:
            return t[:n]
    return [i / fps for i in range(n)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("sequence")
    ap.add_argument("out")
    ap.add_argument("--max-depth", type=float, default=0.3, help="metres (as scale.max_depth)")
    args = ap.parse_args()
    intr = read_intrinsics(os.path.join(args.sequence, "intrinsics.yaml"))
    unit = float(intr.get("depth_unit_m", 1e-3))
    w, h = int(intr["width"]), int(intr["height"])
    camera = o3d.camera.PinholeCameraIntrinsic(w, h, float(intr["fx"]), float(intr["fy"]),
                                               float(intr["cx"]), float(intr["cy"]))
    names = sorted(os.listdir(os.path.join(args.sequence, "rgb")))
    dnames = sorted(os.listdir(os.path.join(args.sequence, "depth")))
    if len(names) != len(dnames) or not names:
        sys.exit(f"{args.sequence}: {len(names)} rgb and {len(dnames)} depth frames")

    def frame(i):
        color = o3d.io.read_image(os.path.join(args.sequence, "rgb", names[i]))
        depth = o3d.io.read_image(os.path.join(args.sequence, "depth", dnames[i]))
        return o3d.geometry.RGBDImage.create_from_color_and_depth(
            color, depth, depth_scale=1.0 / unit, depth_trunc=args.max_depth,
            convert_rgb_to_intensity=True)

    option = o3d.pipelines.odometry.OdometryOption()
    option.depth_max = args.max_depth
    jacobian = o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm()
    world_from_cam = [np.eye(4)]
    step = np.eye(4)  # prev_from_cur of the last successful pair
    failures = 0
    prev = frame(0)
    for i in range(1, len(names)):
        cur = frame(i)
        # source = current, target = previous: the result maps current-camera points into the
        # previous camera, i.e. prev_from_cur.
        ok, T, _ = o3d.pipelines.odometry.compute_rgbd_odometry(cur, prev, camera, np.eye(4),
                                                                jacobian, option)
        if ok:
            step = T
        else:
            failures += 1
        world_from_cam.append(world_from_cam[-1] @ step)
        prev = cur
    ts = timestamps(args.sequence, len(names), float(intr.get("fps", 30)))
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w") as f:
        f.write("# Open3D hybrid RGB-D odometry, frame to frame; %d failed pairs\n" % failures)
        for t, T in zip(ts, world_from_cam):
            q = quaternion_xyzw(T[:3, :3])
            f.write("%.9f %.9g %.9g %.9g %.9g %.9g %.9g %.9g\n" % (t, *T[:3, 3], *q))
    print(f"{args.out}: {len(names)} poses, {failures} failed pairs")


if __name__ == "__main__":
    main()
