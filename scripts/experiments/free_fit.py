#!/usr/bin/python3
"""Is the motion in the images and in the objective? For each sequence, the 12 pairs with the
largest true roll (or, with --sideways, the largest sideways step), a free pose (no network)
fitted by Adam to the view-synthesis loss alone, and the least-squares slope of the fitted roll,
pitch and yaw, and of the fitted translation's x, y, z, on the truth (docs/cyclevo_training.md).
  /usr/bin/python3 scripts/experiments/free_fit.py [--sideways] data/synth_vs/train_0 ...
"""
import os
import sys, argparse, numpy as np, torch
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pose_probe import Seq, crop, predict_rv
import cyclevo_peer as peer
torch.set_num_threads(1)
vs = argparse.Namespace(scales=3, gain_compensation=True, ssim_weight=0.85, automask=True)
sideways = "--sideways" in sys.argv[1:]
for name in [a for a in sys.argv[1:] if a != "--sideways"]:
    s = Seq(name, 96)
    key = s.t[:, :2].norm(dim=1) if sideways else s.rv[:, 2].abs()
    idx = torch.argsort(key, descending=True)[:12]
    x0 = (s.rgb.shape[3] - 96) // 2
    a, b, d1, d2, k = crop(s, idx, x0, 96)
    k = k.unsqueeze(0).repeat(len(idx), 1)
    raw = torch.zeros(len(idx), 7); raw[:, 3] = 1; raw[:, 2] = 0.25; raw.requires_grad_(True)
    opt = torch.optim.Adam([raw], lr=2e-3)
    for it in range(400):
        P = peer.pose_from_vector7(raw)
        L, _ = peer.view_synthesis_loss(a, b, d2, torch.cat([P["t"], P["q"]], 1), k, vs)
        opt.zero_grad(); L.backward(); opt.step()
    e = predict_rv(peer.pose_from_vector7(raw)).detach().numpy() * 57.3
    g = s.rv[idx].numpy() * 57.3
    t_fit, t_true = peer.pose_from_vector7(raw)["t"].detach().numpy(), s.t[idx].numpy()
    slope = lambda a, b, i: (a[:, i] * b[:, i]).sum() / (a[:, i] ** 2).sum()
    print(s.name, "roll gt", g[:, 2].round(1)[:6], "fit", e[:, 2].round(1)[:6],
          "slope r %.2f p %.2f y %.2f" % (slope(g, e, 2), slope(g, e, 0), slope(g, e, 1)),
          "t x %.2f y %.2f z %.2f" % tuple(slope(t_true, t_fit, i) for i in range(3)), flush=True)
