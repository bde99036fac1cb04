#!/usr/bin/python3
"""Can the CycleVO pose network learn roll? A PyTorch probe on `bodyslam synth` sequences.

E + P at configs/cyclevo_vs.yaml's size (the peer's layers, bench/cyclevo_peer.py), trained on
pairs of the --train sequences (centre crop after resizing the shorter side to --crop) with the
view-synthesis loss (--loss vs: the preset's SSIM + L1, 3 scales, auto-mask, gain) or with the
true relative poses as targets (--loss sup). Prints, every --eval-every steps, the per-axis
correlation and gain (slope) of the predicted rotation vector against the truth on each --test
sequence: p = pitch (x), y = yaw (y), r = roll (z, the view axis), camera frame.
  /usr/bin/python3 scripts/experiments/pose_probe.py --loss vs --head moments \
      --train data/synth_vs/train_{0..11} --test data/synth_vs/val_0 data/synth_vs/val_1
Options: --head mean|moments|flatten (model.pose_pool), --corr R (a correlation layer of +-R px
at half size), --highpass K (high-pass channels), --roll-aug DEG with --circle 1 (an exact extra
roll of each current frame and its depth; both frames masked to the inscribed circle).
Results: docs/cyclevo_training.md, "Where roll is lost".
"""
import argparse, math, os, sys, time
import numpy as np
import torch, torch.nn as nn, torch.nn.functional as F
import open3d as o3d

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "bench"))
import cyclevo_peer as peer  # noqa: E402
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from pose_axes import rotation_vector as rotvec  # noqa: E402
from pose_eval import quat_to_R, read_tum  # noqa: E402


def read_intrinsics(path):
    out = {}
    for line in open(path):
        line = line.split("#")[0].strip()
        if ":" in line:
            k, v = line.split(":", 1)
            try:
                out[k.strip()] = float(v)
            except ValueError:
                pass
    return out


def textures(n, size):
    """Random textures in [-1, 1] [n, 3, size, size]: fine noise plus a coarse pattern (the toys)."""
    x = torch.randn(n, 3, size, size)
    x = F.avg_pool2d(x, 5, 1, 2) * 3 + F.interpolate(torch.randn(n, 3, size // 8, size // 8), size=(size, size),
                                                     mode="bilinear", align_corners=False)
    return x.clamp(-3, 3) / 3


class Seq:
    def __init__(self, d, shorter):
        names = sorted(f for f in os.listdir(os.path.join(d, "rgb")) if f.endswith(".png"))
        K = read_intrinsics(os.path.join(d, "intrinsics.yaml"))
        rgb = np.stack([np.asarray(o3d.io.read_image(os.path.join(d, "rgb", n))) for n in names])
        dep = np.stack([np.asarray(o3d.io.read_image(os.path.join(d, "depth", n))) for n in names])
        h, w = rgb.shape[1:3]
        s = shorter / min(h, w)
        nh, nw = round(h * s), round(w * s)
        x = torch.from_numpy(rgb).permute(0, 3, 1, 2).float().div(127.5).sub(1)
        self.rgb = F.interpolate(x, size=(nh, nw), mode="area")
        dm = torch.from_numpy(dep.astype(np.float32) * K.get("depth_unit_m", 0.001) / 0.01)
        self.depth = F.interpolate(dm.unsqueeze(1), size=(nh, nw), mode="nearest")
        self.k = np.array([K["fx"] * s, K["fy"] * s, (K["cx"] + 0.5) * s - 0.5, (K["cy"] + 0.5) * s - 0.5])
        gt = read_tum(os.path.join(d, "groundtruth.txt"))
        T = []
        for r in gt:
            M = np.eye(4)
            M[:3, :3] = quat_to_R(r[4:8])
            M[:3, 3] = r[1:4]
            T.append(M)
        rel = [np.linalg.inv(T[i]) @ T[i + 1] for i in range(len(T) - 1)]  # prev_from_cur
        self.rv = torch.tensor(np.array([rotvec(M[:3, :3]) for M in rel]), dtype=torch.float32)
        self.t = torch.tensor(np.array([M[:3, 3] for M in rel]) / 0.01, dtype=torch.float32)
        self.n = len(rel)
        self.name = os.path.basename(d.rstrip("/"))


CIRCLE = [False]


def circle_mask(n):
    v, u = torch.meshgrid(torch.arange(n, dtype=torch.float32), torch.arange(n, dtype=torch.float32), indexing="ij")
    c = (n - 1) / 2
    return (((u - c) ** 2 + (v - c) ** 2) <= (n / 2) ** 2).float().view(1, 1, n, n)


def roll_image(img, depth, k, theta):
    """img [B,3,H,W], depth [B,1,H,W] seen from a camera rolled by theta about the optical axis."""
    B, _, H, W = img.shape
    v, u = torch.meshgrid(torch.arange(H, dtype=torch.float32), torch.arange(W, dtype=torch.float32), indexing="ij")
    x = (u.reshape(1, -1) - k[:, 2:3]) / k[:, 0:1]
    y = (v.reshape(1, -1) - k[:, 3:4]) / k[:, 1:2]
    c, s = torch.cos(theta).view(-1, 1), torch.sin(theta).view(-1, 1)
    xs, ys = c * x - s * y, s * x + c * y
    us, vs = xs * k[:, 0:1] + k[:, 2:3], ys * k[:, 1:2] + k[:, 3:4]
    grid = torch.stack([2 * us / (W - 1) - 1, 2 * vs / (H - 1) - 1], 2).view(B, H, W, 2)
    return (F.grid_sample(img, grid, mode="bilinear", padding_mode="zeros", align_corners=True),
            F.grid_sample(depth, grid, mode="nearest", padding_mode="zeros", align_corners=True))


def crop(seq, idx, x0, crop):
    a = seq.rgb[idx, :, :crop, x0:x0 + crop]
    b = seq.rgb[idx + 1, :, :crop, x0:x0 + crop]
    if CIRCLE[0]:
        m = circle_mask(crop)[0, 0]
        a, b = (a + 1) * m - 1, (b + 1) * m - 1
    d1 = seq.depth[idx, :, :crop, x0:x0 + crop]
    d2 = seq.depth[idx + 1, :, :crop, x0:x0 + crop]
    k = torch.tensor([seq.k[0], seq.k[1], seq.k[2] - x0, seq.k[3]], dtype=torch.float32)
    return a, b, d1, d2, k


class Net(nn.Module):
    def __init__(self, o):
        super().__init__()
        self.o = o
        inp = 6 + (2 if o.coords else 0) + (2 if getattr(o, "flow", 0) else 0) + (6 if getattr(o, "highpass", 0) else 0)
        w = o.widths
        b = o.norm == "none"
        L = [nn.ReflectionPad2d(3), nn.Conv2d(inp, w[0], 7, 1, 0, bias=b)] + peer.norm_layer(o.norm, w[0]) + [nn.ReLU()]
        for i in range(1, len(w)):
            L += [nn.Conv2d(w[i - 1], w[i], 3, 2, 1, bias=b)] + peer.norm_layer(o.norm, w[i]) + [nn.ReLU()]
        self.enc = nn.Sequential(*L)
        if o.corr:
            # Siamese stem per frame (7x7 s1 + 3x3 s2), correlation at 1/2 res over +-R px,
            # then the encoder's later layers on [corr, stem features of frame a]
            R = o.corr
            self.R = R
            self.stem = nn.Sequential(nn.ReflectionPad2d(3), nn.Conv2d(3, w[0], 7, 1, 0), nn.ReLU(),
                                      nn.Conv2d(w[0], w[1], 3, 2, 1), nn.ReLU(), nn.Conv2d(w[1], w[1], 3, 1, 1))
            n_corr = (2 * R + 1) ** 2
            L2 = [nn.Conv2d(n_corr + w[1], w[1], 3, 1, 1)] + peer.norm_layer(o.norm, w[1]) + [nn.ReLU()]
            for i in range(2, len(w)):
                L2 += [nn.Conv2d(w[i - 1], w[i], 3, 2, 1, bias=b)] + peer.norm_layer(o.norm, w[i]) + [nn.ReLU()]
            self.enc = nn.Sequential(*L2)
        self.conv = nn.Conv2d(w[-1], o.pose_conv_width, 3, 2, 1)
        side = int(math.ceil(o.crop / 2 ** (len(w) - 1) / 2))
        n_in = o.pose_conv_width * (side * side if o.head == "flatten" else 1)
        if o.head == "moments":
            n_in = o.pose_conv_width * 3  # mean, mean*x, mean*y
        self.hidden = nn.Linear(n_in, o.pose_hidden)
        self.out = nn.Linear(o.pose_hidden, 7)
        if o.init == "normal":
            peer.init_weights(self, 0.02)
        with torch.no_grad():
            self.out.bias.zero_()
            self.out.bias[3] = 1.0

    def correlate(self, a, b):
        fa, fb = self.stem(a), self.stem(b)
        fa = fa / (fa.norm(dim=1, keepdim=True) + 1e-6)
        fb = fb / (fb.norm(dim=1, keepdim=True) + 1e-6)
        R = self.R
        pb = F.pad(fb, (R, R, R, R))
        H, W = fa.shape[2:]
        out = [(fa * pb[:, :, R + dy:R + dy + H, R + dx:R + dx + W]).sum(1, keepdim=True)
               for dy in range(-R, R + 1) for dx in range(-R, R + 1)]
        return torch.cat(out + [fa], 1)

    def forward(self, a, b):
        if self.o.corr:
            z = torch.relu(self.conv(self.enc(self.correlate(a, b))))
            return self.pool(z)
        x = torch.cat([a, b], 1)
        if getattr(self.o, "flow", 0):
            with torch.no_grad():
                x = torch.cat([x, peer.dense_flow(a, b) * self.o.flow_scale], 1)
        if getattr(self.o, "highpass", 0):
            k = self.o.highpass
            blur = F.avg_pool2d(F.pad(x, (k // 2,) * 4, mode="replicate"), k, 1)
            hp = x - blur
            std = F.avg_pool2d(F.pad(hp * hp, (k // 2,) * 4, mode="replicate"), k, 1).add(1e-4).sqrt()
            x = torch.cat([x, hp / std.mean((1,), keepdim=True)], 1)
        if self.o.coords:
            B, _, H, W = x.shape
            xs = torch.linspace(-1, 1, W).view(1, 1, 1, W).expand(B, 1, H, W)
            ys = torch.linspace(-1, 1, H).view(1, 1, H, 1).expand(B, 1, H, W)
            x = torch.cat([x, xs, ys], 1)
        z = torch.relu(self.conv(self.enc(x)))
        return self.pool(z)

    def pool(self, z):
        if self.o.head == "flatten":
            f = z.flatten(1) / z.shape[2]
        elif self.o.head == "moments":
            f = peer.moments_pool(z)
        else:
            f = z.mean((2, 3))
        raw = self.out(torch.relu(self.hidden(f)))
        scale = getattr(self.o, "rotation_scale", 1.0)
        if scale != 1.0:  # more leverage for the rotation outputs (x, y, z of the quaternion)
            raw = torch.cat([raw[:, :4], raw[:, 4:7] * scale], 1)
        return peer.pose_from_vector7(raw)


def predict_rv(pose):
    q = pose["q"]  # wxyz, w >= 0
    s = q[:, 1:4].norm(dim=1, keepdim=True).clamp_min(1e-12)
    ang = 2 * torch.atan2(s, q[:, 0:1])
    return q[:, 1:4] / s * ang


def synthetic_roll_response(net, seq, crop_size, deg):
    """Correlation and gain of (roll of (prev, rolled cur)) - (roll of (prev, cur)) on the extra
    roll theta (an exact roll of the current frame about the principal point)."""
    net.eval()
    x0 = (seq.rgb.shape[3] - crop_size) // 2
    idx = torch.arange(0, seq.n)
    a, b, _, d2, k = crop(seq, idx, x0, crop_size)
    k = k.unsqueeze(0).repeat(len(idx), 1)
    g = torch.Generator().manual_seed(7)
    theta = (torch.rand(len(idx), generator=g) * 2 - 1) * math.radians(deg)
    with torch.no_grad():
        rb, _ = roll_image(b + 1, d2, k, theta)
        rb = rb - 1
        if CIRCLE[0]:
            m = circle_mask(crop_size)
            rb = (rb + 1) * m - 1
        d = (predict_rv(net(a, rb))[:, 2] - predict_rv(net(a, b))[:, 2]).numpy()
    net.train()
    t = theta.numpy()
    return np.corrcoef(t, d)[0, 1], (t * d).sum() / (t * t).sum()


def evaluate(net, seq, crop_size):
    net.eval()
    x0 = (seq.rgb.shape[3] - crop_size) // 2
    est = []
    with torch.no_grad():
        for i0 in range(0, seq.n, 64):
            idx = torch.arange(i0, min(seq.n, i0 + 64))
            a, b, _, _, _ = crop(seq, idx, x0, crop_size)
            est.append(predict_rv(net(a, b)))
    net.train()
    e = torch.cat(est).numpy()
    g = seq.rv.numpy()
    out = []
    for ax in range(3):
        gg, ee = g[:, ax], e[:, ax]
        corr = np.corrcoef(gg, ee)[0, 1] if ee.std() > 1e-12 else 0.0
        gain = (gg * ee).sum() / (gg * gg).sum()
        out.append((corr, gain, np.sqrt((ee - gg) ** 2).mean() * 57.3, np.sqrt((gg ** 2).mean()) * 57.3))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--train", nargs="+", required=True)
    ap.add_argument("--test", nargs="+", required=True)
    ap.add_argument("--loss", default="sup", choices=["sup", "vs"])
    ap.add_argument("--head", default="mean", choices=["mean", "flatten", "moments"])
    ap.add_argument("--norm", default="instance", choices=["instance", "batch", "none"])
    ap.add_argument("--init", default="normal", choices=["normal", "torch"])
    ap.add_argument("--coords", type=int, default=0)
    ap.add_argument("--corr", type=int, default=0)
    ap.add_argument("--roll-weight", type=float, default=1.0)
    ap.add_argument("--roll-aug", type=float, default=0.0)
    ap.add_argument("--circle", type=int, default=0)
    ap.add_argument("--highpass", type=int, default=0)
    ap.add_argument("--flow", type=int, default=0, help="append the dense flow a -> b (peer.dense_flow, model.flow_input) to the input")
    ap.add_argument("--flow-scale", type=float, default=0.5)
    ap.add_argument("--rotation-scale", type=float, default=1.0)
    ap.add_argument("--automask", type=int, default=1)
    ap.add_argument("--gain", type=int, default=1, help="gain compensation")
    ap.add_argument("--scales", type=int, default=3)
    ap.add_argument("--ssim-weight", type=float, default=0.85)
    ap.add_argument("--widths", default="16,32,64")
    ap.add_argument("--pose-conv-width", type=int, default=128)
    ap.add_argument("--pose-hidden", type=int, default=128)
    ap.add_argument("--crop", type=int, default=96)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--lr", type=float, default=2e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--eval-every", type=int, default=500)
    ap.add_argument("--threads", type=int, default=1)
    o = ap.parse_args()
    o.widths = [int(w) for w in o.widths.split(",")]
    torch.set_num_threads(o.threads)
    torch.manual_seed(o.seed)
    rng = np.random.default_rng(o.seed)
    CIRCLE[0] = bool(o.circle)
    train = [Seq(d, o.crop) for d in o.train]
    test = [Seq(d, o.crop) for d in o.test]
    net = Net(o)
    opt = torch.optim.Adam(net.parameters(), lr=o.lr, betas=(0.9, 0.999))
    vs = argparse.Namespace(scales=o.scales, gain_compensation=bool(o.gain), ssim_weight=o.ssim_weight,
                            automask=bool(o.automask))
    t0 = time.time()
    for step in range(1, o.steps + 1):
        A, B, D1, D2, K, RV, T = [], [], [], [], [], [], []
        for _ in range(o.batch):
            s = train[rng.integers(len(train))]
            i = int(rng.integers(s.n))
            x0 = (s.rgb.shape[3] - o.crop) // 2
            a, b, d1, d2, k = crop(s, i, x0, o.crop)
            A.append(a); B.append(b); D1.append(d1); D2.append(d2); K.append(k)
            RV.append(s.rv[i]); T.append(s.t[i])
        a, b, d2, k = torch.stack(A), torch.stack(B), torch.stack(D2), torch.stack(K)
        if o.roll_aug > 0:
            theta = (torch.rand(o.batch) * 2 - 1) * math.radians(o.roll_aug)
            b, d2 = roll_image(b + 1, d2, k, theta)
            b = b - 1
            if o.circle:
                m = circle_mask(o.crop)
                b, d2 = (b + 1) * m - 1, d2 * m
        pose = net(a, b)
        if o.loss == "sup":
            w = torch.tensor([1.0, 1.0, o.roll_weight])
            loss = ((predict_rv(pose) - torch.stack(RV)).abs() * w).mean() * 57.3 + (pose["t"] - torch.stack(T)).abs().mean()
        else:
            p7 = torch.cat([pose["t"], pose["q"]], 1)
            loss, _ = peer.view_synthesis_loss(a, b, d2, p7, k, vs)
        opt.zero_grad()
        loss.backward()
        opt.step()
        if step % o.eval_every == 0 or step == o.steps:
            line = [f"step {step} loss {loss.item():.4f} {time.time() - t0:.0f}s"]
            for s in test:
                r = evaluate(net, s, o.crop)
                line.append(s.name + " " + " ".join(f"{n}:c{c:+.2f}/g{g:+.2f}" for n, (c, g, _, _) in zip("pyr", r)))
                if o.roll_aug > 0:
                    c, g = synthetic_roll_response(net, s, o.crop, o.roll_aug)
                    line.append(f"synthetic roll c{c:+.2f}/g{g:+.2f}")
            print(" | ".join(line), flush=True)


if __name__ == "__main__":
    main()
