#!/usr/bin/python3
"""CycleVO in PyTorch Python: the peer of `bodyslam bench train` and `bodyslam bench pose`.

The same architecture as src/bodyslam/models/cyclevo/networks.cc, layer by layer (encoder E,
pose tail P, pose conditioning, decoder G, PatchGAN discriminators), the same training step as
src/bodyslam/training/trainer.cc + models/cyclevo/losses.cc (generators with the discriminators
frozen, then the discriminators on pooled fakes, one Adam for both generators and one per
discriminator), and the same pose inference as models/posenet/pose_network.cc (uint8 crops ->
[-1, 1] floats -> E + P -> 4x4 motions -> float64 poses re-projected onto SO(3)).

Written as a researcher would write it in eager PyTorch (the authors' code is eager PyTorch too);
no TorchScript, no channels-last, no fusion. Run with Debian's interpreter:

  /usr/bin/python3 bench/cyclevo_peer.py train --crop 128 --batch 4 --warmup 1 --repeats 3 \
      --threads 2 --json /tmp/train.json
  /usr/bin/python3 bench/cyclevo_peer.py pose --crop 128 --batches 1,8 --iters 20 \
      --warmup 1 --repeats 5 --threads 2 --json /tmp/pose.json

Peak memory: /proc/self/clear_refs is written with 5 before each measurement (resets VmHWM to the
current RSS) and VmHWM is read after it, so each measurement's peak RSS is its own
("vmhwm_reset"); the whole process's ru_maxrss is reported too.
"""

import argparse
import json
import os
import resource
import sys
import time

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

POSE_DIMS = 7
IMAGE_CHANNELS = 3
LEAKY_SLOPE = 0.2
MAX_WIDTH_MULTIPLIER = 8
CHORDAL_EPS = 1e-12


# --------------------------------------------------------------------------------------------
# Memory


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


# --------------------------------------------------------------------------------------------
# Networks (mirror of networks.cc)


def norm_layer(norm, channels):
    if norm == "instance":
        return [nn.InstanceNorm2d(channels)]  # affine=False, no running stats (CycleGAN)
    if norm == "batch":
        return [nn.BatchNorm2d(channels)]
    return []


def use_bias(norm):
    return norm != "batch"


def normalize_quaternion(q, eps=1e-12):
    return q / q.norm(dim=-1, keepdim=True).clamp_min(eps)


def quaternion_wxyz_to_rotation(q):
    q = normalize_quaternion(q)
    w, x, y, z = q.unbind(-1)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    m = torch.stack([1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy),
                     2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx),
                     2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)], -1)
    return m.reshape(q.shape[:-1] + (3, 3))


def pose_from_vector7(raw):
    """raw [B, 7] -> dict(t, q, R, M) as PoseFromVector7."""
    t = raw[:, 0:3]
    q = normalize_quaternion(raw[:, 3:7])
    w = q[:, 0]
    sign = torch.where(w < 0, -torch.ones_like(w), torch.ones_like(w))
    q = q * sign.unsqueeze(1)
    R = quaternion_wxyz_to_rotation(q)
    top = torch.cat([R, t.unsqueeze(2)], 2)
    bottom = torch.zeros(raw.shape[0], 1, 4, dtype=raw.dtype, device=raw.device)
    bottom[:, :, 3] = 1.0
    M = torch.cat([top, bottom], 1)
    return {"t": t, "q": q, "R": R, "M": M}


FLOW_LEVELS, FLOW_ITERATIONS, FLOW_WINDOW, FLOW_DAMPING, FLOW_INPUT_SCALE = 3, 5, 7, 0.1, 0.5
FLOW_NORM_WINDOW, FLOW_NORM_EPSILON = 15, 0.01


def dense_flow(first, second, levels=(FLOW_LEVELS,)):
    """DenseFlow (dense_flow.h): pyramidal Lucas-Kanade flow first -> second [B, 2, H, W], pixels.
    levels: the pyramid depths (model.flow_levels); with several, each pixel keeps the flow whose
    window residual |second(x + flow) - first| is lowest (the first depth on ties)."""
    def box_mean(t, side):
        r = side // 2
        return F.avg_pool2d(F.pad(t, (r, r, r, r), mode="replicate"), side, 1)

    def grey(x):  # locally normalised: the texture, not the shading
        g = x.float().mean(1, keepdim=True) + 1
        g = g / g.mean((2, 3), keepdim=True).clamp_min(1e-6)
        m = box_mean(g, FLOW_NORM_WINDOW)
        sd = (box_mean(g * g, FLOW_NORM_WINDOW) - m * m).clamp_min(0).sqrt()
        return (g - m) / (sd + FLOW_NORM_EPSILON)

    def box(t):
        return box_mean(t, FLOW_WINDOW)

    def sample_at(image, flow):  # bilinear at x + flow, coordinates clamped to the frame
        B, _, H, W = image.shape
        u = torch.arange(W, dtype=image.dtype, device=image.device).view(1, 1, W)
        v = torch.arange(H, dtype=image.dtype, device=image.device).view(1, H, 1)
        sx, sy = (2.0 / (W - 1) if W > 1 else 0.0), (2.0 / (H - 1) if H > 1 else 0.0)
        grid = torch.stack([(u + flow[:, 0]) * sx - 1, (v + flow[:, 1]) * sy - 1], 3)
        return F.grid_sample(image, grid, mode="bilinear", padding_mode="border", align_corners=True)

    def pyramid_flow(firsts, seconds):  # coarse to fine
        flow = None
        for I1, I2 in zip(reversed(firsts), reversed(seconds)):
            B, _, H, W = I1.shape
            if flow is None:
                flow = torch.zeros(B, 2, H, W, dtype=I1.dtype, device=I1.device)
            else:
                flow = 2 * F.interpolate(flow, size=(H, W), mode="bilinear", align_corners=False)
            P = F.pad(I1, (1, 1, 1, 1), mode="replicate")
            ix = (P[:, :, 1:-1, 2:] - P[:, :, 1:-1, :-2]) / 2
            iy = (P[:, :, 2:, 1:-1] - P[:, :, :-2, 1:-1]) / 2
            ixx, ixy, iyy = ix * ix, ix * iy, iy * iy  # once per level (dense_flow.cc)
            axx, axy, ayy = box(ixx) + FLOW_DAMPING, box(ixy), box(iyy) + FLOW_DAMPING
            det = axx * ayy - axy * axy
            for _ in range(FLOW_ITERATIONS):
                error = sample_at(I2, flow) - I1
                fu, fv = flow[:, 0:1], flow[:, 1:2]  # each pixel's own window (dense_flow.cc)
                bx = box(ix * error) - box(ixx * fu + ixy * fv) + (axx - FLOW_DAMPING) * fu + axy * fv
                by = box(iy * error) - box(ixy * fu + iyy * fv) + axy * fu + (ayy - FLOW_DAMPING) * fv
                du = -(ayy * bx - axy * by) / det
                dv = -(axx * by - axy * bx) / det
                flow = flow + torch.cat([du, dv], 1).clamp(-1, 1)
        return flow

    with torch.no_grad():
        firsts, seconds = [grey(first)], [grey(second)]
        while len(firsts) < max(levels) and min(firsts[-1].shape[2:]) >= 16:
            firsts.append(F.avg_pool2d(firsts[-1], 2))
            seconds.append(F.avg_pool2d(seconds[-1], 2))
        best = best_residual = None
        for depth in levels:
            flow = pyramid_flow(firsts[:depth], seconds[:depth])
            residual = box((sample_at(seconds[0], flow) - firsts[0]).abs())
            if best is None:
                best, best_residual = flow, residual
            else:
                better = residual < best_residual
                best = torch.where(better, flow, best)
                best_residual = torch.where(better, residual, best_residual)
        return best.to(first.dtype)


def encoder_input(pair, flow, coordinates=False, flow_levels=(FLOW_LEVELS,)):
    """EncoderInput (networks.h): the pair, its flow (model.flow_input, model.flow_levels), pixel
    coordinates."""
    parts = [pair]
    if flow:
        parts.append(dense_flow(pair[:, :IMAGE_CHANNELS], pair[:, IMAGE_CHANNELS:], flow_levels)
                     * FLOW_INPUT_SCALE)
    if coordinates:
        B, _, H, W = pair.shape
        parts.append(torch.cat([torch.linspace(-1, 1, W).view(1, 1, 1, W).expand(B, 1, H, W),
                                torch.linspace(-1, 1, H).view(1, 1, H, 1).expand(B, 1, H, W)], 1))
    return torch.cat(parts, 1) if len(parts) > 1 else pair


def moments_pool(z):
    """MomentsPool (networks.h): per channel mean(z), mean(x z), mean(y z), x, y in [-1, 1]."""
    W, H = z.shape[3], z.shape[2]
    xs = torch.linspace(-1, 1, W, dtype=z.dtype, device=z.device).view(1, 1, 1, W)
    ys = torch.linspace(-1, 1, H, dtype=z.dtype, device=z.device).view(1, 1, H, 1)
    return torch.cat([z.mean((2, 3)), (z * xs).mean((2, 3)), (z * ys).mean((2, 3))], 1)


class ResidualBlock(nn.Module):
    def __init__(self, channels, norm):
        super().__init__()
        layers = [nn.ReflectionPad2d(1), nn.Conv2d(channels, channels, 3, 1, 0, bias=use_bias(norm))]
        layers += norm_layer(norm, channels) + [nn.ReLU()]
        layers += [nn.ReflectionPad2d(1), nn.Conv2d(channels, channels, 3, 1, 0, bias=use_bias(norm))]
        layers += norm_layer(norm, channels)
        self.block = nn.Sequential(*layers)

    def forward(self, x):
        return x + self.block(x)


class Encoder(nn.Module):
    def __init__(self, o):
        super().__init__()
        w = o.widths
        b = use_bias(o.norm)
        self.flow = getattr(o, "flow_input", 0)
        self.flow_levels = [int(l) for l in str(getattr(o, "flow_levels", FLOW_LEVELS)).split(",")]
        inputs = 2 * IMAGE_CHANNELS + (2 if self.flow else 0)
        layers = [nn.ReflectionPad2d(3), nn.Conv2d(inputs, w[0], 7, 1, 0, bias=b)]
        layers += norm_layer(o.norm, w[0]) + [nn.ReLU()]
        for i in range(1, len(w)):
            layers += [nn.Conv2d(w[i - 1], w[i], 3, 2, 1, bias=b)]
            layers += norm_layer(o.norm, w[i]) + [nn.ReLU()]
        self.layers = nn.Sequential(*layers)

    def forward(self, pair):
        return self.layers(encoder_input(pair, self.flow, flow_levels=self.flow_levels))


class PoseTail(nn.Module):
    def __init__(self, o):
        super().__init__()
        self.moments = getattr(o, "pose_pool", "mean") == "moments"
        self.conv = nn.Conv2d(o.widths[-1], o.pose_conv_width, 3, 2, 1, bias=True)
        self.hidden = nn.Linear(o.pose_conv_width * (3 if self.moments else 1), o.pose_hidden)
        self.out = nn.Linear(o.pose_hidden, POSE_DIMS)
        self.reset_output_bias()

    def reset_output_bias(self):
        with torch.no_grad():
            self.out.bias.zero_()
            self.out.bias[3] = 1.0  # identity rotation

    def forward(self, z):
        x = torch.relu(self.conv(z))
        x = moments_pool(x) if self.moments else x.mean((2, 3))
        x = torch.relu(self.hidden(x))
        return pose_from_vector7(self.out(x))


class PoseConditioning(nn.Module):
    def __init__(self, o):
        super().__init__()
        width = o.widths[-1]
        self.fuse = nn.Conv2d(width + POSE_DIMS, width, 1, 1, 0, bias=True)

    def forward(self, z, pose7):
        tiled = pose7.to(z.dtype).view(z.shape[0], POSE_DIMS, 1, 1).expand(-1, -1, z.shape[2], z.shape[3])
        return self.fuse(torch.cat([z, tiled], 1))


class Decoder(nn.Module):
    def __init__(self, o):
        super().__init__()
        w = o.widths
        layers = [ResidualBlock(w[-1], o.norm) for _ in range(o.residual_blocks)]
        for i in range(len(w) - 1, 0, -1):
            layers += [nn.Upsample(scale_factor=2.0, mode="nearest"),
                       nn.Conv2d(w[i], w[i - 1], 3, 1, 1, bias=True), nn.ReLU()]
        layers += [nn.ReflectionPad2d(3), nn.Conv2d(w[0], IMAGE_CHANNELS, 7, 1, 0, bias=True), nn.Tanh()]
        self.layers = nn.Sequential(*layers)

    def forward(self, z):
        return self.layers(z)


def init_weights(module, gain):
    with torch.no_grad():
        for m in module.modules():
            if isinstance(m, (nn.Conv2d, nn.Linear)):
                m.weight.normal_(0.0, gain)
                if m.bias is not None:
                    m.bias.zero_()
            elif isinstance(m, nn.BatchNorm2d):
                m.weight.normal_(1.0, gain)
                m.bias.zero_()


class Generator(nn.Module):
    def __init__(self, o):
        super().__init__()
        self.encoder = Encoder(o)
        self.pose_tail = PoseTail(o)
        if o.translate == "decoder":  # translate `depth` has no decoder: G is the depth warp
            self.conditioning = PoseConditioning(o)
            self.decoder = Decoder(o)
        init_weights(self, o.init_gain)
        self.pose_tail.reset_output_bias()

    def pose(self, first, second):
        return self.pose_tail(self.encoder(torch.cat([first, second], 1)))

    def translate(self, frame, pose):
        pose7 = torch.cat([pose["t"], pose["q"]], 1)
        z = self.encoder(torch.cat([frame, frame], 1))
        return self.decoder(self.conditioning(z, pose7))


class PoseNet(nn.Module):
    """E + P as the exported pose file holds them."""

    def __init__(self, o):
        super().__init__()
        self.encoder = Encoder(o)
        self.pose_tail = PoseTail(o)
        init_weights(self, o.init_gain)
        self.pose_tail.reset_output_bias()

    def forward(self, pair):
        return self.pose_tail(self.encoder(pair))["M"]


class Discriminator(nn.Module):
    """CycleGAN's NLayerDiscriminator (variant `patchgan`), LSGAN (no sigmoid)."""

    def __init__(self, o):
        super().__init__()
        n = o.d_layers
        width = lambda i: o.d_base * min(1 << i, MAX_WIDTH_MULTIPLIER)
        b = use_bias(o.norm)
        layers = [nn.Conv2d(IMAGE_CHANNELS, width(0), 4, 2, 1, bias=True), nn.LeakyReLU(LEAKY_SLOPE)]
        for i in range(1, n):
            layers += [nn.Conv2d(width(i - 1), width(i), 4, 2, 1, bias=b)]
            layers += norm_layer(o.norm, width(i)) + [nn.LeakyReLU(LEAKY_SLOPE)]
        layers += [nn.Conv2d(width(n - 1), width(n), 4, 1, 1, bias=b)]
        layers += norm_layer(o.norm, width(n)) + [nn.LeakyReLU(LEAKY_SLOPE)]
        layers += [nn.Conv2d(width(n), 1, 4, 1, 1, bias=True)]
        self.layers = nn.Sequential(*layers)
        init_weights(self, o.init_gain)

    def forward(self, image):
        return self.layers(image)


def count_params(module):
    return int(sum(p.numel() for p in module.parameters()))


# --------------------------------------------------------------------------------------------
# Losses (mirror of losses.cc, paper defaults: chordal + L1, no identity loss)


def lsgan(prediction, target_real):
    return (prediction - (1.0 if target_real else 0.0)).square().mean()


def discriminator_loss(pred_real, pred_fake):
    return 0.5 * (lsgan(pred_real, True) + lsgan(pred_fake, False))


def image_l1(recovered, real):
    return (recovered - real).abs().mean()


def chordal(R, R_hat):
    return ((R - R_hat).square().sum((1, 2)) + CHORDAL_EPS).sqrt().mean()


def translation_l1(t, t_hat):
    return (t - t_hat).abs().sum(1).mean()


def generator_losses(g_ab, g_ba, d_a, d_b, f1, f2, lambda1, lambda2, adversarial_weight):
    for p in list(d_a.parameters()) + list(d_b.parameters()):
        p.requires_grad_(False)
    pose12 = g_ab.pose(f1, f2)
    pose21 = g_ba.pose(f2, f1)
    fake2 = g_ab.translate(f1, pose12)
    fake1 = g_ba.translate(f2, pose21)
    rec1 = g_ba.translate(fake2, pose21)
    rec2 = g_ab.translate(fake1, pose12)
    adv_ab = lsgan(d_b(fake2), True)
    adv_ba = lsgan(d_a(fake1), True)
    image_cycle = image_l1(rec1, f1) + image_l1(rec2, f2)
    pose12_hat = g_ab.pose(rec1, f2)
    pose21_hat = g_ba.pose(rec2, f1)
    pose_cycle = (chordal(pose12["R"], pose12_hat["R"]) + translation_l1(pose12["t"], pose12_hat["t"]) +
                  chordal(pose21["R"], pose21_hat["R"]) + translation_l1(pose21["t"], pose21_hat["t"]))
    total = adversarial_weight * (adv_ab + adv_ba) + lambda1 * image_cycle + lambda2 * pose_cycle
    for p in list(d_a.parameters()) + list(d_b.parameters()):
        p.requires_grad_(True)
    return total, fake1, fake2


# View synthesis (mirror of ViewSynthesisLoss and WarpWithIntrinsics): model.translate depth


def warp_with_intrinsics(source, target_depth, pose7, k):
    """source [B, C, H, W] inversely warped into the target view; (image, valid [B, 1, H, W])."""
    b, _, h, w = source.shape
    t = pose7[:, 0:3]
    R = quaternion_wxyz_to_rotation(pose7[:, 3:7])
    fx, fy, cx, cy = k[:, 0:1], k[:, 1:2], k[:, 2:3], k[:, 3:4]
    v, u = torch.meshgrid(torch.arange(h, dtype=source.dtype), torch.arange(w, dtype=source.dtype),
                          indexing="ij")
    u, v = u.reshape(1, -1), v.reshape(1, -1)
    rays = torch.stack([(u - cx) / fx, (v - cy) / fy, torch.ones(b, h * w, dtype=source.dtype)], 1)
    points = rays * target_depth.view(b, 1, -1)
    moved = torch.bmm(R, points) + t.unsqueeze(2)
    z = moved[:, 2].clamp_min(1e-3)
    us = fx * moved[:, 0] / z + cx
    vs = fy * moved[:, 1] / z + cy
    grid = torch.stack([2.0 * us / max(w - 1, 1) - 1.0, 2.0 * vs / max(h - 1, 1) - 1.0], 2)
    image = F.grid_sample(source, grid.view(b, h, w, 2), mode="bilinear", padding_mode="border",
                          align_corners=True)
    with torch.no_grad():
        inside = ((us >= 0) & (us <= w - 1) & (vs >= 0) & (vs <= h - 1) & (moved[:, 2] > 1e-3) &
                  (target_depth.view(b, -1) > 0))
        valid = inside.to(source.dtype).view(b, 1, h, w)
    return image, valid


def ssim(a, b):
    pa, pb = F.pad(a, (1, 1, 1, 1), mode="reflect"), F.pad(b, (1, 1, 1, 1), mode="reflect")
    pool = lambda x: F.avg_pool2d(x, 3, 1)
    mu_a, mu_b = pool(pa), pool(pb)
    var_a = pool(pa * pa) - mu_a * mu_a
    var_b = pool(pb * pb) - mu_b * mu_b
    cov = pool(pa * pb) - mu_a * mu_b
    c1, c2 = 0.01 ** 2, 0.03 ** 2
    num = (2 * mu_a * mu_b + c1) * (2 * cov + c2)
    den = (mu_a * mu_a + mu_b * mu_b + c1) * (var_a + var_b + c2)
    return (num / den).clamp(-1, 1)


def photometric_error(a, b, ssim_weight):
    l1 = (a - b).abs().mean(1, keepdim=True)
    if ssim_weight == 0:
        return l1
    return ssim_weight * ((1 - ssim(a, b)) / 2).mean(1, keepdim=True) + (1 - ssim_weight) * l1


def gain_ratio(image, target, mask):
    num = (target * mask).sum((2, 3), keepdim=True)
    den = (image * mask).sum((2, 3), keepdim=True)
    return torch.where(den > 1e-6, num / den.clamp_min(1e-6), torch.ones_like(den))


def view_synthesis_loss(source, target, target_depth, pose7, k, o):
    src01, tgt01 = (source + 1) / 2, (target + 1) / 2
    total = torch.zeros(())
    warped_full = None
    for s in range(o.scales):
        f = 1 << s
        src = src01 if s == 0 else F.avg_pool2d(src01, f)
        tgt = tgt01 if s == 0 else F.avg_pool2d(tgt01, f)
        depth, ks = target_depth, k
        if s > 0:
            with torch.no_grad():
                has = (target_depth > 0).to(target_depth.dtype)
                covered = F.avg_pool2d(has, f)
                depth = torch.where(covered > 0.999,
                                    F.avg_pool2d(target_depth * has, f) / covered.clamp_min(1e-6),
                                    torch.zeros_like(covered))
                ks = torch.cat([k[:, 0:2] / f, (k[:, 2:4] + 0.5) / f - 0.5], 1)
        image, valid = warp_with_intrinsics(src, depth, pose7, ks)
        if s == 0:
            warped_full = image * 2 - 1
        warped, unwarped = image, src
        if o.gain_compensation:
            with torch.no_grad():
                ratio = gain_ratio(image, tgt, valid)
                ratio_id = gain_ratio(src, tgt, torch.ones_like(valid))
            warped, unwarped = image * ratio, src * ratio_id
        error = photometric_error(warped, tgt, o.ssim_weight)
        with torch.no_grad():
            identity = photometric_error(unwarped, tgt, o.ssim_weight)
            if o.automask:
                valid = valid * (error < identity).to(error.dtype)
        # pixels left out are charged the error of no motion (losses.cc)
        has_depth = (depth > 0).to(error.dtype)
        charged = valid * error + (has_depth - valid) * identity
        total = total + charged.sum() / has_depth.sum().clamp_min(1.0)
    return total / o.scales, warped_full


def depth_generator_losses(g_ab, g_ba, f1, f2, geometry, o):
    """ComputeGeneratorLosses with model.translate: depth (no discriminator terms at weight 0)."""
    depth1, depth2, k = geometry
    pose12 = g_ab.pose(f1, f2)
    pose21 = g_ba.pose(f2, f1)
    p12 = torch.cat([pose12["t"], pose12["q"]], 1)
    p21 = torch.cat([pose21["t"], pose21["q"]], 1)
    vs2, fake2 = view_synthesis_loss(f1, f2, depth2, p12, k, o)
    vs1, fake1 = view_synthesis_loss(f2, f1, depth1, p21, k, o)
    photometric = vs2 + vs1
    with torch.set_grad_enabled(o.lambda1 != 0 or o.lambda2 != 0):
        rec1 = warp_with_intrinsics(fake2, depth1, p21, k)[0]
        rec2 = warp_with_intrinsics(fake1, depth2, p12, k)[0]
    image_cycle = image_l1(rec1, f1) + image_l1(rec2, f2)
    with torch.set_grad_enabled(o.lambda2 != 0):
        pose12_hat = g_ab.pose(rec1, f2)
        pose21_hat = g_ba.pose(rec2, f1)
        pose_cycle = (chordal(pose12["R"], pose12_hat["R"]) + translation_l1(pose12["t"], pose12_hat["t"]) +
                      chordal(pose21["R"], pose21_hat["R"]) + translation_l1(pose21["t"], pose21_hat["t"]))
    total = o.lambda1 * image_cycle + o.photometric_weight * photometric
    if o.lambda2 != 0:
        total = total + o.lambda2 * pose_cycle
    return total, fake1, fake2


class ImagePool:
    """CycleGAN's image pool (capacity 50), as the trainer's."""

    def __init__(self, capacity, seed):
        self.capacity = capacity
        self.stored = []
        self.rng = np.random.default_rng(seed)

    def query(self, images):
        if self.capacity == 0:
            return images
        out = []
        for i in range(images.shape[0]):
            image = images[i].detach().clone()
            if len(self.stored) < self.capacity:
                self.stored.append(image)
                out.append(image)
            elif self.rng.integers(2) == 0:
                k = int(self.rng.integers(len(self.stored)))
                out.append(self.stored[k])
                self.stored[k] = image
            else:
                out.append(image)
        return torch.stack(out)


def all_finite(params):
    return all(bool(torch.isfinite(p.grad).all()) for p in params if p.grad is not None)


# --------------------------------------------------------------------------------------------
# Benchmarks


def run_train(o):
    torch.manual_seed(0)
    g_ab, g_ba = Generator(o), Generator(o)
    d_a, d_b = Discriminator(o), Discriminator(o)
    adam = dict(lr=o.lr, betas=(o.beta1, o.beta2))
    opt_g = torch.optim.Adam(list(g_ab.parameters()) + list(g_ba.parameters()), **adam)
    opt_d_a = torch.optim.Adam(d_a.parameters(), **adam)
    opt_d_b = torch.optim.Adam(d_b.parameters(), **adam)
    pool_a, pool_b = ImagePool(o.pool, 1), ImagePool(o.pool, 2)
    g_params = list(g_ab.parameters()) + list(g_ba.parameters())
    d_params = list(d_a.parameters()) + list(d_b.parameters())
    f1 = torch.rand(o.batch, 3, o.crop, o.crop) * 2 - 1
    f2 = torch.rand(o.batch, 3, o.crop, o.crop) * 2 - 1
    geometry = None
    if o.translate == "depth":  # random depth of 3-8 cm in the model's unit, centred intrinsics
        depth = lambda: (0.03 + 0.05 * torch.rand(o.batch, 1, o.crop, o.crop)) / o.translation_unit
        f, c = 0.7 * o.crop, (o.crop - 1) / 2.0
        geometry = (depth(), depth(), torch.tensor([[f, f, c, c]]).repeat(o.batch, 1))

    def step():
        opt_g.zero_grad()
        if geometry is None:
            total, fake1, fake2 = generator_losses(g_ab, g_ba, d_a, d_b, f1, f2, o.lambda1, o.lambda2,
                                                   o.adversarial_weight)
        else:
            total, fake1, fake2 = depth_generator_losses(g_ab, g_ba, f1, f2, geometry, o)
        assert np.isfinite(total.item())
        total.backward()
        all_finite(g_params)
        if o.adversarial_weight == 0:  # the trainer skips the discriminator step
            opt_g.step()
            return
        opt_d_a.zero_grad()
        opt_d_b.zero_grad()
        fake2p = pool_b.query(fake2.detach())
        fake1p = pool_a.query(fake1.detach())
        loss_d_b = discriminator_loss(d_b(f2), d_b(fake2p))
        loss_d_a = discriminator_loss(d_a(f1), d_a(fake1p))
        loss_d = loss_d_a + loss_d_b
        assert np.isfinite(loss_d.item())
        loss_d.backward()
        all_finite(d_params)
        opt_g.step()
        opt_d_a.step()
        opt_d_b.step()

    for _ in range(o.warmup):
        step()
    samples = []
    reset_ok = reset_peak_rss()
    for _ in range(o.repeats):
        t0 = time.perf_counter()
        step()
        samples.append(time.perf_counter() - t0)
    return {
        "params": {"generator": count_params(g_ab), "discriminator": count_params(d_a),
                   "pose_network": count_params(g_ab.encoder) + count_params(g_ab.pose_tail)},
        "step_s_samples": samples,
        "pairs_per_step": o.batch,
        "peak_rss_mb": status_mb("VmHWM"),
        "peak_rss_method": "vmhwm_reset" if reset_ok else "process_peak",
    }


def orthonormalize(M):
    """float64 [4, 4] with the rotation re-projected onto SO(3) (SVD), as geometry::Orthonormalize."""
    U, _, Vt = np.linalg.svd(M[:3, :3])
    R = U @ Vt
    if np.linalg.det(R) < 0:
        U[:, -1] *= -1
        R = U @ Vt
    out = M.copy()
    out[:3, :3] = R
    return out


def run_pose(o):
    torch.manual_seed(0)
    net = PoseNet(o).eval()
    rng = np.random.default_rng(0)
    results = {}
    for batch in o.batches:
        prev = rng.integers(0, 256, size=(batch, o.crop, o.crop, 3), dtype=np.uint8)
        cur = rng.integers(0, 256, size=(batch, o.crop, o.crop, 3), dtype=np.uint8)

        def estimate():
            with torch.inference_mode():
                a = torch.from_numpy(prev).permute(0, 3, 1, 2).float().div(127.5).sub(1.0)
                b = torch.from_numpy(cur).permute(0, 3, 1, 2).float().div(127.5).sub(1.0)
                M = net(torch.cat([a, b], 1).contiguous())
            m64 = M.double().numpy()
            return [orthonormalize(m) for m in m64]

        for _ in range(o.warmup):
            estimate()
        reset_ok = reset_peak_rss()
        samples = []
        for _ in range(o.repeats):
            t0 = time.perf_counter()
            for _ in range(o.iters):
                estimate()
            samples.append(1000.0 * (time.perf_counter() - t0) / (o.iters * batch))
        results[str(batch)] = {"ms_per_frame_samples": samples,
                               "peak_rss_mb": status_mb("VmHWM"),
                               "peak_rss_method": "vmhwm_reset" if reset_ok else "process_peak"}
    return {"params": {"pose_network": count_params(net)}, "batches": results}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("mode", choices=["train", "pose"])
    ap.add_argument("--crop", type=int, default=128)
    ap.add_argument("--batch", type=int, default=4, help="train: pairs per step")
    ap.add_argument("--batches", default="1,8", help="pose: comma-separated batch sizes")
    ap.add_argument("--iters", type=int, default=10, help="pose: calls per sample")
    ap.add_argument("--widths", default="64,128,256")
    ap.add_argument("--residual-blocks", type=int, default=9)
    ap.add_argument("--pose-conv-width", type=int, default=512)
    ap.add_argument("--pose-hidden", type=int, default=128)
    ap.add_argument("--d-base", type=int, default=64)
    ap.add_argument("--d-layers", type=int, default=3)
    ap.add_argument("--norm", default="instance", choices=["instance", "batch", "none"])
    ap.add_argument("--init-gain", type=float, default=0.02)
    ap.add_argument("--pose-pool", default="mean", choices=["mean", "moments"])
    ap.add_argument("--flow-input", type=int, default=0)
    ap.add_argument("--flow-levels", default=str(FLOW_LEVELS), help="model.flow_levels, e.g. 3,4")
    ap.add_argument("--pool", type=int, default=50)
    ap.add_argument("--translate", default="decoder", choices=["decoder", "depth"],
                    help="train: model.translate (depth = view synthesis with the data's depth)")
    ap.add_argument("--lambda1", type=float, default=10.0)
    ap.add_argument("--lambda2", type=float, default=10.0)
    ap.add_argument("--adversarial-weight", type=float, default=1.0)
    ap.add_argument("--photometric-weight", type=float, default=0.0)
    ap.add_argument("--ssim-weight", type=float, default=0.85)
    ap.add_argument("--scales", type=int, default=3)
    ap.add_argument("--automask", type=int, default=1)
    ap.add_argument("--gain-compensation", type=int, default=1)
    ap.add_argument("--translation-unit", type=float, default=1.0)
    ap.add_argument("--lr", type=float, default=2e-4)
    ap.add_argument("--beta1", type=float, default=0.5)
    ap.add_argument("--beta2", type=float, default=0.999)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=0, help="0 = all cores")
    ap.add_argument("--json", required=True)
    o = ap.parse_args()
    o.widths = [int(w) for w in o.widths.split(",")]
    o.batches = [int(b) for b in o.batches.split(",")]
    torch.set_num_threads(o.threads if o.threads > 0 else os.cpu_count())
    out = run_train(o) if o.mode == "train" else run_pose(o)
    out.update({"peer": "cyclevo_peer.py", "mode": o.mode, "torch": torch.__version__,
                "python": sys.version.split()[0], "threads": torch.get_num_threads(),
                "process_max_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0})
    tmp = o.json + ".tmp"
    with open(tmp, "w") as f:
        json.dump(out, f, indent=2)
    os.replace(tmp, o.json)


if __name__ == "__main__":
    main()
