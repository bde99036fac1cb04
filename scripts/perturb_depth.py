# Usage: /usr/bin/python3 scripts/perturb_depth.py SEQ OUT SEED (Debian python3-open3d, numpy).
# Copies a sequence (rgb/ linked) with its depth maps perturbed like a monocular depth network's:
# per frame a random global scale (log-normal, sigma 5 %) and a random linear tilt of the scale
# across the image (+-5 % at the borders). Seeded (docs/slam_results.md).
import sys, os, shutil, numpy as np, open3d as o3d
src, dst, seed = sys.argv[1], sys.argv[2], int(sys.argv[3])
rng = np.random.default_rng(seed)
if os.path.exists(dst): shutil.rmtree(dst)
os.makedirs(os.path.join(dst, "depth"))
for f in ("groundtruth.txt", "intrinsics.yaml", "mesh.ply", "light_gain.txt"):
    if os.path.exists(os.path.join(src, f)): shutil.copy(os.path.join(src, f), dst)
os.symlink(os.path.abspath(os.path.join(src, "rgb")), os.path.join(dst, "rgb"))
names = sorted(os.listdir(os.path.join(src, "depth")))
for n in names:
    d = np.asarray(o3d.io.read_image(os.path.join(src, "depth", n))).astype(np.float64)
    h, w = d.shape
    y, x = np.mgrid[0:h, 0:w]
    s = np.exp(rng.normal(0, 0.05))
    gx, gy = rng.uniform(-0.05, 0.05, 2)
    field = s * (1 + gx * (x / w - 0.5) * 2) * (1 + gy * (y / h - 0.5) * 2)
    out = np.clip(np.round(d * field), 0, 65535).astype(np.uint16)
    out[d == 0] = 0
    o3d.io.write_image(os.path.join(dst, "depth", n), o3d.geometry.Image(out))
print("wrote", len(names), "depth maps to", dst)
