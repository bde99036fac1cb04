#!/usr/bin/python3
"""Toy: does view synthesis alone teach E + P roll? A random-texture plane at constant depth seen
before and after a pure rotation (pitch, yaw, roll each up to +-DEG), optionally with a forward
step (--tz, model units at depth 5). Canvas/crop/focal from TS/TC/TF (default 136/96/67.5).
  TS=96 TC=64 TF=45 /usr/bin/python3 scripts/experiments/toy_vs.py --head moments --steps 500
(tests/models/cyclevo/roll_learning_test.cc is this toy in C++.)
"""
import os
import argparse, math, sys, time
import numpy as np
import torch, torch.nn.functional as F
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pose_probe import Net, predict_rv, textures  # noqa
import cyclevo_peer as peer

ap = argparse.ArgumentParser()
ap.add_argument("--head", default="mean")
ap.add_argument("--norm", default="instance")
ap.add_argument("--coords", type=int, default=0)
ap.add_argument("--steps", type=int, default=1600)
ap.add_argument("--deg", type=float, default=3.0)
ap.add_argument("--roll-only", type=int, default=0)
ap.add_argument("--lr", type=float, default=2e-4)
ap.add_argument("--tz", type=float, default=0.0)
o = ap.parse_args()
S, C, f = int(__import__("os").environ.get("TS", 136)), int(__import__("os").environ.get("TC", 96)), float(__import__("os").environ.get("TF", 67.5))
o.widths = [16, 32, 64]; o.pose_conv_width = 128; o.pose_hidden = 128; o.crop = C; o.corr = 0; o.init = "normal"
torch.set_num_threads(1)
torch.manual_seed(0)
vs = argparse.Namespace(scales=3, gain_compensation=True, ssim_weight=0.85, automask=True)


def rot(rv):
    a = rv.norm(dim=1, keepdim=True).clamp_min(1e-12)
    k = rv / a
    w = torch.cos(a / 2); xyz = k * torch.sin(a / 2)
    return torch.cat([w, xyz], 1)  # wxyz


def pair(n):
    tex = textures(n, S)
    rv = (torch.rand(n, 3) * 2 - 1) * math.radians(o.deg)
    if o.roll_only:
        rv[:, :2] = 0
    t = torch.zeros(n, 3); t[:, 2] = o.tz * (0.5 + torch.rand(n))
    p7 = torch.cat([t, rot(rv)], 1)
    depth = torch.full((n, 1, S, S), 5.0)
    k = torch.tensor([[f, f, (S - 1) / 2, (S - 1) / 2]]).repeat(n, 1)
    cur, _ = peer.warp_with_intrinsics(tex, depth, p7, k)  # cur sees prev through prev_from_cur
    m = (S - C) // 2
    return tex[:, :, m:m + C, m:m + C], cur[:, :, m:m + C, m:m + C], rv


net = Net(o)
opt = torch.optim.Adam(net.parameters(), lr=o.lr, betas=(0.9, 0.999))
ta, tb, trv = pair(256)
kc = torch.tensor([[f, f, (C - 1) / 2, (C - 1) / 2]]).repeat(8, 1)
dc = torch.full((8, 1, C, C), 5.0)
t0 = time.time()
for step in range(1, o.steps + 1):
    a, b, _ = pair(8)
    p = net(a, b)
    p7 = torch.cat([p["t"], p["q"]], 1)
    loss, _ = peer.view_synthesis_loss(a, b, dc, p7, kc, vs)
    opt.zero_grad(); loss.backward(); opt.step()
    if step % 100 == 0:
        with torch.no_grad():
            net.eval(); e = predict_rv(net(ta, tb)).numpy(); net.train()
        g = trv.numpy()
        s = " ".join(f"{n}:c{np.corrcoef(g[:,i], e[:,i])[0,1]:+.2f}/g{(g[:,i]*e[:,i]).sum()/(g[:,i]**2).sum():+.2f}" for i, n in enumerate("pyr"))
        print(f"{o.head} {o.norm} step {step} loss {loss.item():.4f} {s} {time.time()-t0:.0f}s", flush=True)
