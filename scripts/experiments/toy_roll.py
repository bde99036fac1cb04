#!/usr/bin/python3
"""Toy: can E + P regress a pure image rotation (a roll) with the true angle as the target?
Pairs: a random texture (default) or render frames of data/synth_vs (--renders 1), rotated by up
to +-4 deg and shifted by up to +-2 px. --head mean|moments (model.pose_pool).
  /usr/bin/python3 scripts/experiments/toy_roll.py --head mean --renders 1
"""
import os
import argparse, math, sys, time
import numpy as np
import torch, torch.nn.functional as F
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pose_probe import Net, predict_rv, textures  # noqa

ap = argparse.ArgumentParser()
ap.add_argument("--head", default="mean")
ap.add_argument("--norm", default="instance")
ap.add_argument("--coords", type=int, default=0)
ap.add_argument("--steps", type=int, default=800)
ap.add_argument("--renders", type=int, default=0)
o = ap.parse_args()
o.widths = [16, 32, 64]; o.pose_conv_width = 128; o.pose_hidden = 128; o.crop = 96; o.corr = 0; o.init = "normal"
torch.set_num_threads(1)
torch.manual_seed(0)


REN = None


def render_tex(n):
    global REN
    if REN is None:
        from pose_probe import Seq
        D = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "data", "synth_vs") + "/"
        seqs = [Seq(D + "train_%d" % i, 136) for i in (0, 1, 6, 9, 11)]
        REN = torch.cat([s.rgb[:, :, :, (s.rgb.shape[3] - 136) // 2:(s.rgb.shape[3] - 136) // 2 + 136] for s in seqs])
    return REN[torch.randint(len(REN), (n,))]


def pair(n):
    tex = render_tex(n) if o.renders else textures(n, 136)
    th = (torch.rand(n) * 2 - 1) * math.radians(4)
    sh = (torch.rand(n, 2) * 2 - 1) * 2.0 / 68  # +-2 px in normalised coords of the 136 image
    c, s = torch.cos(th), torch.sin(th)
    A = torch.zeros(n, 2, 3)
    A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1] = c, -s, s, c
    A[:, :, 2] = sh
    grid = F.affine_grid(A, tex.shape, align_corners=False)
    moved = F.grid_sample(tex, grid, align_corners=False, padding_mode="border")
    m = (136 - 96) // 2
    return tex[:, :, m:m + 96, m:m + 96], moved[:, :, m:m + 96, m:m + 96], th, sh * 68


net = Net(o)
opt = torch.optim.Adam(net.parameters(), lr=2e-4)
ta, tb, tth, tsh = pair(256)
t0 = time.time()
for step in range(1, o.steps + 1):
    a, b, th, sh = pair(8)
    p = net(a, b)
    rv = predict_rv(p)
    loss = (rv[:, 2] - th).abs().mean() * 57.3 + (p["t"][:, :2] - sh).abs().mean()
    opt.zero_grad(); loss.backward(); opt.step()
    if step % 200 == 0:
        with torch.no_grad():
            net.eval(); e = predict_rv(net(ta, tb))[:, 2].numpy(); net.train()
        g = tth.numpy()
        print(f"{o.head} {o.norm} coords{o.coords} step {step} loss {loss.item():.3f} roll corr {np.corrcoef(g, e)[0,1]:+.3f} gain {(g*e).sum()/(g*g).sum():+.3f} {time.time()-t0:.0f}s", flush=True)
