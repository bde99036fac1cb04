#!/usr/bin/python3
"""Open3D's ScalableTSDFVolume on a sequence folder: the peer of `bodyslam bench tsdf`.

Reads SEQ/rgb/*.png, SEQ/depth/*.png (16-bit, metres = value * depth_unit_m), SEQ/groundtruth.txt
(TUM world_from_cam) and SEQ/intrinsics.yaml (the format of DESIGN.md), loads every frame into
memory first (ours does too), then times whole-sequence integrations into a fresh
ScalableTSDFVolume (after `--warmup` untimed ones) and extract_triangle_mesh on the last volume.

  /usr/bin/python3 bench/tsdf_peer.py --sequence SEQ --voxel-size 0.001 --sdf-trunc 0.004 \
      --depth-trunc 0.3 --warmup 1 --repeats 3 --threads 2 --mesh-out o3d.ply --json out.json

The mesh is written as a binary little-endian PLY (float x y z, uchar red green blue, face list
uchar int), the layout bodyslam's io::ReadPly reads, so the C++ side can measure the distance
between the two meshes. Peak RSS: /proc/self/clear_refs reset before the timed runs, VmHWM after.
Open3D parallelises with OpenMP: set OMP_NUM_THREADS (the harness sets it to --threads).
"""

import argparse
import glob
import json
import os
import time

import numpy as np
import open3d as o3d


def reset_peak_rss():
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def status_mb(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key + ":"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def read_intrinsics(path):
    """The flat `key: value` intrinsics.yaml (no PyYAML needed)."""
    values = {}
    with open(path) as f:
        for line in f:
            line = line.split("#", 1)[0].strip()
            if ":" not in line:
                continue
            key, value = (s.strip() for s in line.split(":", 1))
            try:
                values[key] = float(value)
            except ValueError:
                pass
    return values


def quaternion_to_matrix(qx, qy, qz, qw):
    q = np.array([qw, qx, qy, qz], dtype=np.float64)
    q /= np.linalg.norm(q)
    w, x, y, z = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def read_poses(path):
    poses = []
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            _, tx, ty, tz, qx, qy, qz, qw = (float(v) for v in line.split()[:8])
            T = np.eye(4)
            T[:3, :3] = quaternion_to_matrix(qx, qy, qz, qw)
            T[:3, 3] = [tx, ty, tz]
            poses.append(T)
    return poses


def write_ply(path, vertices, colors, triangles):
    vertices = np.asarray(vertices, dtype="<f4")
    triangles = np.asarray(triangles, dtype="<i4")
    has_color = colors is not None and len(colors) == len(vertices)
    header = ["ply", "format binary_little_endian 1.0", f"element vertex {len(vertices)}",
              "property float x", "property float y", "property float z"]
    if has_color:
        header += ["property uchar red", "property uchar green", "property uchar blue"]
    header += [f"element face {len(triangles)}", "property list uchar int vertex_indices",
               "end_header"]
    vdtype = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    if has_color:
        vdtype += [("r", "u1"), ("g", "u1"), ("b", "u1")]
    v = np.empty(len(vertices), dtype=vdtype)
    v["x"], v["y"], v["z"] = vertices[:, 0], vertices[:, 1], vertices[:, 2]
    if has_color:
        c = np.clip(np.round(np.asarray(colors) * 255.0), 0, 255).astype("u1")
        v["r"], v["g"], v["b"] = c[:, 0], c[:, 1], c[:, 2]
    f = np.empty(len(triangles), dtype=[("n", "u1"), ("i", "<i4", (3,))])
    f["n"] = 3
    f["i"] = triangles
    tmp = path + ".tmp"
    with open(tmp, "wb") as out:
        out.write(("\n".join(header) + "\n").encode("ascii"))
        out.write(v.tobytes())
        out.write(f.tobytes())
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sequence", required=True)
    ap.add_argument("--frames", type=int, default=0, help="0 = all")
    ap.add_argument("--voxel-size", type=float, required=True)
    ap.add_argument("--sdf-trunc", type=float, required=True)
    ap.add_argument("--depth-trunc", type=float, default=0.3)
    ap.add_argument("--block-resolution", type=int, default=16)
    ap.add_argument("--no-color", action="store_true")
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0, help="informational: set OMP_NUM_THREADS")
    ap.add_argument("--mesh-out", default="")
    ap.add_argument("--json", required=True)
    o = ap.parse_args()

    intr = read_intrinsics(os.path.join(o.sequence, "intrinsics.yaml"))
    width, height = int(intr["width"]), int(intr["height"])
    depth_unit = intr.get("depth_unit_m", 1e-4)
    camera = o3d.camera.PinholeCameraIntrinsic(width, height, intr["fx"], intr["fy"], intr["cx"],
                                               intr["cy"])
    rgb_files = sorted(glob.glob(os.path.join(o.sequence, "rgb", "*.png")))
    depth_files = sorted(glob.glob(os.path.join(o.sequence, "depth", "*.png")))
    poses = read_poses(os.path.join(o.sequence, "groundtruth.txt"))
    n = len(rgb_files) if o.frames <= 0 else min(o.frames, len(rgb_files))
    frames = []
    for i in range(n):
        color = o3d.io.read_image(rgb_files[i])
        depth = o3d.io.read_image(depth_files[i])
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            color, depth, depth_scale=1.0 / depth_unit, depth_trunc=o.depth_trunc,
            convert_rgb_to_intensity=False)
        frames.append((rgbd, np.linalg.inv(poses[i])))  # extrinsic = cam_from_world

    color_type = (o3d.pipelines.integration.TSDFVolumeColorType.NoColor if o.no_color
                  else o3d.pipelines.integration.TSDFVolumeColorType.RGB8)

    def integrate():
        volume = o3d.pipelines.integration.ScalableTSDFVolume(
            voxel_length=o.voxel_size, sdf_trunc=o.sdf_trunc, color_type=color_type,
            volume_unit_resolution=o.block_resolution)
        t0 = time.perf_counter()
        for rgbd, extrinsic in frames:
            volume.integrate(rgbd, camera, extrinsic)
        return volume, time.perf_counter() - t0

    for _ in range(o.warmup):
        integrate()
    reset_ok = reset_peak_rss()
    integrate_ms, mesh_ms = [], []
    mesh = None
    for _ in range(o.repeats):
        volume, seconds = integrate()
        integrate_ms.append(1000.0 * seconds / n)
        t0 = time.perf_counter()
        mesh = volume.extract_triangle_mesh()
        mesh_ms.append(1000.0 * (time.perf_counter() - t0))
    out = {
        "peer": "tsdf_peer.py", "open3d": o3d.__version__, "frames": n,
        "width": width, "height": height,
        "integrate_ms_per_frame_samples": integrate_ms, "mesh_ms_samples": mesh_ms,
        "mesh_vertices": len(mesh.vertices), "mesh_triangles": len(mesh.triangles),
        "peak_rss_mb": status_mb("VmHWM"),
        "peak_rss_method": "vmhwm_reset" if reset_ok else "process_peak",
        "omp_num_threads": os.environ.get("OMP_NUM_THREADS", ""),
    }
    if o.mesh_out:
        write_ply(o.mesh_out, np.asarray(mesh.vertices),
                  np.asarray(mesh.vertex_colors) if mesh.has_vertex_colors() else None,
                  np.asarray(mesh.triangles))
    tmp = o.json + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=2)
    os.replace(tmp, o.json)


if __name__ == "__main__":
    main()
