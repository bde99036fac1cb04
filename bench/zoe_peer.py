#!/usr/bin/python3
"""ZoeD_N (and ZoeD_K) in plain PyTorch: the Python peer of the C++ port (src/bodyslam/models/zoe).

Our own implementation of the same architecture the C++ port implements -- timm's BEiT-L/16 as
MiDaS uses it (relative position bias per block, resized to the input grid; q/v biases; layer
scale), the MiDaS DPT decoder and head, and ZoeDepth's metric head (seed bin regressor,
projectors, attractors, conditional log-binomial) with its `infer()` (reflect padding, flip
averaging, bicubic upsampling). No timm or ZoeDepth code is imported: Debian's python3-torch 1.13
is all it needs. Module and parameter names mirror the official state-dict keys, so an official
checkpoint (`{"model": OrderedDict}`) loads with `load_state_dict(strict=True)`.

Uses:
  /usr/bin/python3 bench/zoe_peer.py --check-fixture ../shared/fixtures/zoe/tiny_ZoeD_N
      Builds the model from the fixture's config.json, loads its checkpoint and compares every
      recorded tensor of every input (max|py - ref| <= 1e-4 max|ref|, PROVENANCE.md). Exit 0 when
      all pass, 1 otherwise. DIR may also be a fixtures root: every ZoeD_N/ZoeD_K set in it.
  /usr/bin/python3 bench/zoe_peer.py --variant N --height 384 --width 512 --warmup 1 --repeats 3 \
      --threads 2 --json OUT.json [--mode forward|infer] [--weights ZoeD_M12_N.pt]
      Times the full-size model (random weights unless --weights) at HxW. Writes
      {"ms_samples": [...], "ms_median": x, "peak_rss_mb": y, "params": n, ...}.
      mode forward (default): one network pass model(x) on a (1,3,H,W) input;
      mode infer: model.infer(x) with its defaults (padding + flip: two network passes).
  /usr/bin/python3 bench/zoe_peer.py --save-random-checkpoint OUT.pt --manifest manifest_ZoeD_N.txt
      Writes a full-size random-weight checkpoint in the official trainer format, with exactly the
      manifest's keys in its order (for load-memory and timing tests; keep it out of the repo).
"""

import argparse
import collections
import json
import math
import os
import resource
import statistics
import sys
import time


def _skip_code(argv):
    """The --skip-code value when given (checked before torch is imported)."""
    for i, a in enumerate(argv):
        if a == "--skip-code" and i + 1 < len(argv):
            return int(argv[i + 1])
        if a.startswith("--skip-code="):
            return int(a.split("=", 1)[1])
    return None


try:
    import numpy as np
    import torch
    import torch.nn as nn
    import torch.nn.functional as F
except ImportError as _error:  # e.g. run by an interpreter without Debian's python3-torch
    print("zoe_peer: %s cannot import torch/numpy (%s)" % (sys.executable, _error))
    sys.exit(_skip_code(sys.argv[1:]) or 1)

REL_TOLERANCE = 1e-4  # PROVENANCE.md: 50x the thread noise, 5x the float64 differences


# ---------------------------------------------------------------------------------------------
# Configuration (the sizes of config.json, or the official full-size model)
# ---------------------------------------------------------------------------------------------
class Config:
    def __init__(self):
        # BEiT
        self.patch_size = 16
        self.in_chans = 3
        self.embed_dim = 1024
        self.depth = 24
        self.num_heads = 16
        self.mlp_hidden = 4096
        self.layer_norm_eps = 1e-6
        self.pretrain_window = (24, 24)
        self.hooks = (5, 11, 17, 23)
        self.head_classes = 1000  # BEiT classification head (unused, kept for the keys)
        # DPT
        self.reassemble_features = (256, 512, 1024, 1024)
        self.features = 256
        self.head_features_2 = 32
        self.non_negative = True
        # PrepForMidas
        self.net_hw = (384, 512)
        self.keep_aspect_ratio = True
        self.ensure_multiple_of = 32
        self.resize_method = "minimal"
        self.mean = (0.5, 0.5, 0.5)
        self.std = (0.5, 0.5, 0.5)
        # Metric head
        self.bin_centers_type = "softplus"
        self.n_bins = 64
        self.min_depth = 1e-3
        self.max_depth = 10.0
        self.bin_embedding_dim = 128
        self.seed_mlp_dim = 256
        self.projector_mlp_dim = 128
        self.attractor_mlp_dim = 128
        self.n_attractors = (16, 8, 4, 1)
        self.attractor_kind = "mean"
        self.attractor_type = "inv"
        # The official layers call inv_attractor(dx) without alpha/gamma: the defaults apply.
        self.attractor_alpha = 300.0
        self.attractor_gamma = 2
        self.clb_bottleneck_factor = 2
        self.min_temp = 0.0212
        self.max_temp = 50.0
        self.inverse_midas = False
        # infer()
        self.pad_input = True
        self.fh = 3.0
        self.fw = 3.0
        self.with_flip_aug = True

    @staticmethod
    def official(variant):
        c = Config()
        if variant == "N":
            return c
        if variant == "K":
            c.net_hw = (384, 768)
            c.bin_centers_type = "normed"
            c.max_depth = 80.0
            return c
        raise SystemExit("zoe_peer: variant %r is not implemented (N and K are)" % variant)

    @staticmethod
    def from_fixture_json(path):
        with open(path) as f:
            j = json.load(f)
        variant = j["variant"]
        if variant not in ("ZoeD_N", "ZoeD_K"):
            raise SystemExit("%s: variant %s is not implemented by the peer (ZoeD_N, ZoeD_K are)"
                             % (path, variant))
        c = Config()
        b, d, m, mh, inf = j["beit"], j["dpt"], j["midas_core"], j["metric_head"], j["infer"]
        c.patch_size, c.in_chans = b["patch_size"], b["in_chans"]
        c.embed_dim, c.depth, c.num_heads = b["embed_dim"], b["depth"], b["num_heads"]
        c.mlp_hidden, c.layer_norm_eps = b["mlp_hidden"], b["layer_norm_eps"]
        c.pretrain_window = tuple(b["pretrain_window"])
        c.hooks = tuple(b["hooks"])
        c.head_classes = b["head_out"]
        c.reassemble_features = tuple(d["reassemble_features"])
        c.features = d["head_features_1"]
        c.head_features_2 = d["head_features_2"]
        c.non_negative = d["non_negative"]
        p = m["prep"]
        c.net_hw = tuple(p["net_hw"])
        c.keep_aspect_ratio = p["keep_aspect_ratio"]
        c.ensure_multiple_of = p["ensure_multiple_of"]
        c.resize_method = p["resize_method"]
        c.mean, c.std = tuple(p["normalize_mean"]), tuple(p["normalize_std"])
        c.bin_centers_type = mh["bin_centers_type"]
        c.n_bins, c.min_depth, c.max_depth = mh["n_bins"], mh["min_depth"], mh["max_depth"]
        c.bin_embedding_dim = mh["bin_embedding_dim"]
        c.seed_mlp_dim = mh["seed_mlp_dim"]
        c.projector_mlp_dim = mh["projector_mlp_dim"]
        c.attractor_mlp_dim = mh["attractor_mlp_dim"]
        c.n_attractors = tuple(mh["attractor_n_attractors"])
        c.attractor_kind, c.attractor_type = mh["attractor_kind"], mh["attractor_type"]
        c.clb_bottleneck_factor = mh["clb_bottleneck_factor"]
        c.min_temp, c.max_temp = mh["min_temp"], mh["max_temp"]
        c.inverse_midas = mh["inverse_midas"]
        c.pad_input, c.fh, c.fw = inf["pad_input"], inf["fh"], inf["fw"]
        c.with_flip_aug = inf["with_flip_aug"]
        return c


def resize_size(c, in_h, in_w):
    """The official Resize(..., ensure_multiple_of, resize_method).get_size: (h, w)."""
    scale_h, scale_w = c.net_hw[0] / in_h, c.net_hw[1] / in_w
    if c.keep_aspect_ratio:
        if c.resize_method == "lower_bound":
            scale_h = scale_w = max(scale_h, scale_w)
        elif c.resize_method == "upper_bound":
            scale_h = scale_w = min(scale_h, scale_w)
        elif abs(1 - scale_w) < abs(1 - scale_h):
            scale_h = scale_w
        else:
            scale_w = scale_h

    def constrain(x, min_val=0, max_val=None):
        m = c.ensure_multiple_of
        y = int(np.round(x / m) * m)  # half to even, as the official code
        if max_val is not None and y > max_val:
            y = int(np.floor(x / m) * m)
        if y < min_val:
            y = int(np.ceil(x / m) * m)
        return y

    if c.resize_method == "lower_bound":
        return (constrain(scale_h * in_h, min_val=c.net_hw[0]),
                constrain(scale_w * in_w, min_val=c.net_hw[1]))
    if c.resize_method == "upper_bound":
        return (constrain(scale_h * in_h, max_val=c.net_hw[0]),
                constrain(scale_w * in_w, max_val=c.net_hw[1]))
    return constrain(scale_h * in_h), constrain(scale_w * in_w)


def bilinear_ac(x, size):
    return F.interpolate(x, size=tuple(int(s) for s in size), mode="bilinear", align_corners=True)


def record(trace, name, t):
    if trace is not None:
        trace[name] = t.detach()


# ---------------------------------------------------------------------------------------------
# BEiT
# ---------------------------------------------------------------------------------------------
def relative_position_index(h, w):
    """timm gen_relative_position_index for an h x w window: (h*w+1)^2 int64."""
    coords = torch.stack(torch.meshgrid(torch.arange(h), torch.arange(w), indexing="ij")).flatten(1)
    rel = (coords[:, :, None] - coords[:, None, :]).permute(1, 2, 0).contiguous()
    rel[:, :, 0] += h - 1
    rel[:, :, 1] += w - 1
    rel[:, :, 0] *= 2 * w - 1
    n = h * w
    num_relative_distance = (2 * h - 1) * (2 * w - 1) + 3
    index = torch.zeros((n + 1, n + 1), dtype=torch.long)
    index[1:, 1:] = rel.sum(-1)
    index[0, 0:] = num_relative_distance - 3
    index[0:, 0] = num_relative_distance - 2
    index[0, 0] = num_relative_distance - 1
    return index


class Attention(nn.Module):
    def __init__(self, c):
        super().__init__()
        e = c.embed_dim
        self.num_heads = c.num_heads
        self.scale = (e // c.num_heads) ** -0.5
        self.window = tuple(c.pretrain_window)
        self.qkv = nn.Linear(e, 3 * e, bias=False)
        self.q_bias = nn.Parameter(torch.empty(e))
        self.register_buffer("k_bias", torch.zeros(e), persistent=False)
        self.v_bias = nn.Parameter(torch.empty(e))
        rows = (2 * self.window[0] - 1) * (2 * self.window[1] - 1) + 3
        self.relative_position_bias_table = nn.Parameter(torch.empty(rows, c.num_heads))
        self.register_buffer("relative_position_index", relative_position_index(*self.window))
        self.proj = nn.Linear(e, e)
        self._index_cache = {}

    def rel_pos_bias(self, gh, gw):
        """MiDaS _get_rel_pos_bias: the pretrain table bilinearly resized to the grid."""
        old_h, old_w = 2 * self.window[0] - 1, 2 * self.window[1] - 1
        new_h, new_w = 2 * gh - 1, 2 * gw - 1
        table = self.relative_position_bias_table
        old_sub = table[: old_h * old_w].reshape(1, old_w, old_h, -1).permute(0, 3, 1, 2)
        new_sub = F.interpolate(old_sub, size=(new_h, new_w), mode="bilinear")
        new_sub = new_sub.permute(0, 2, 3, 1).reshape(new_h * new_w, -1)
        new_table = torch.cat([new_sub, table[old_h * old_w:]])
        key = (gh, gw)
        if key not in self._index_cache:
            self._index_cache[key] = relative_position_index(gh, gw).to(table.device)
        n = gh * gw + 1
        bias = new_table[self._index_cache[key].view(-1)].view(n, n, -1)
        return bias.permute(2, 0, 1).contiguous().unsqueeze(0)

    def forward(self, x, gh, gw):
        b, n, _ = x.shape
        qkv_bias = torch.cat((self.q_bias, self.k_bias, self.v_bias))
        qkv = F.linear(x, self.qkv.weight, qkv_bias)
        q, k, v = qkv.reshape(b, n, 3, self.num_heads, -1).permute(2, 0, 3, 1, 4).unbind(0)
        attn = (q * self.scale) @ k.transpose(-2, -1)
        attn = (attn + self.rel_pos_bias(gh, gw)).softmax(dim=-1)
        return self.proj((attn @ v).transpose(1, 2).reshape(b, n, -1))


class Mlp(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.fc1 = nn.Linear(c.embed_dim, c.mlp_hidden)
        self.fc2 = nn.Linear(c.mlp_hidden, c.embed_dim)

    def forward(self, x):
        return self.fc2(F.gelu(self.fc1(x)))


class Block(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.norm1 = nn.LayerNorm(c.embed_dim, eps=c.layer_norm_eps)
        self.attn = Attention(c)
        self.norm2 = nn.LayerNorm(c.embed_dim, eps=c.layer_norm_eps)
        self.mlp = Mlp(c)
        self.gamma_1 = nn.Parameter(torch.empty(c.embed_dim))
        self.gamma_2 = nn.Parameter(torch.empty(c.embed_dim))

    def forward(self, x, gh, gw):
        x = x + self.gamma_1 * self.attn(self.norm1(x), gh, gw)
        return x + self.gamma_2 * self.mlp(self.norm2(x))


class PatchEmbed(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.proj = nn.Conv2d(c.in_chans, c.embed_dim, c.patch_size, stride=c.patch_size)


class Beit(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        self.cls_token = nn.Parameter(torch.empty(1, 1, c.embed_dim))
        self.patch_embed = PatchEmbed(c)
        self.blocks = nn.ModuleList([Block(c) for _ in range(c.depth)])
        self.fc_norm = nn.LayerNorm(c.embed_dim, eps=c.layer_norm_eps)  # unused
        self.head = nn.Linear(c.embed_dim, c.head_classes)  # unused

    def forward(self, x):
        gh, gw = x.shape[2] // self.c.patch_size, x.shape[3] // self.c.patch_size
        t = self.patch_embed.proj(x).flatten(2).transpose(1, 2)
        t = torch.cat((self.cls_token.expand(t.shape[0], -1, -1), t), dim=1)
        hooked = {}
        for i in range(max(self.c.hooks) + 1):
            t = self.blocks[i](t, gh, gw)
            if i in self.c.hooks:
                hooked[i] = t
        return [hooked[h] for h in self.c.hooks]


# ---------------------------------------------------------------------------------------------
# MiDaS DPT
# ---------------------------------------------------------------------------------------------
class ProjectReadout(nn.Module):
    def __init__(self, e):
        super().__init__()
        self.project = nn.Sequential(nn.Linear(2 * e, e), nn.GELU())

    def forward(self, t):
        patches = t[:, 1:]
        cls = t[:, 0].unsqueeze(1).expand_as(patches)
        return self.project(torch.cat((patches, cls), -1))


class Identity(nn.Module):
    def forward(self, x):
        return x


def reassemble(stage, e, f):
    """act_postprocessN: readout (0), transpose (1), unflatten (2), 1x1 conv (3), resample (4)."""
    resample = {1: nn.ConvTranspose2d(f, f, 4, stride=4), 2: nn.ConvTranspose2d(f, f, 2, stride=2),
                3: Identity(), 4: nn.Conv2d(f, f, 3, stride=2, padding=1)}[stage]
    return nn.ModuleList([ProjectReadout(e), Identity(), Identity(), nn.Conv2d(e, f, 1), resample])


class ResidualConvUnit(nn.Module):
    def __init__(self, f):
        super().__init__()
        self.conv1 = nn.Conv2d(f, f, 3, padding=1)
        self.conv2 = nn.Conv2d(f, f, 3, padding=1)

    def forward(self, x):
        return self.conv2(F.relu(self.conv1(F.relu(x)))) + x


class FeatureFusionBlock(nn.Module):
    def __init__(self, f):
        super().__init__()
        self.out_conv = nn.Conv2d(f, f, 1)
        self.resConfUnit1 = ResidualConvUnit(f)
        self.resConfUnit2 = ResidualConvUnit(f)

    def forward(self, x0, x1=None, size=None):
        out = x0 if x1 is None else x0 + self.resConfUnit1(x1)
        out = self.resConfUnit2(out)
        if size is None:
            out = F.interpolate(out, scale_factor=2, mode="bilinear", align_corners=True)
        else:
            out = bilinear_ac(out, size)
        return self.out_conv(out)


class Pretrained(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.model = Beit(c)
        for i in range(4):
            setattr(self, "act_postprocess%d" % (i + 1),
                    reassemble(i + 1, c.embed_dim, c.reassemble_features[i]))


class Scratch(nn.Module):
    def __init__(self, c):
        super().__init__()
        f = c.features
        for i in range(4):
            setattr(self, "layer%d_rn" % (i + 1),
                    nn.Conv2d(c.reassemble_features[i], f, 3, padding=1, bias=False))
        for i in range(4):
            setattr(self, "refinenet%d" % (i + 1), FeatureFusionBlock(f))
        self.output_conv = nn.Sequential(
            nn.Conv2d(f, f // 2, 3, padding=1), Identity(),
            nn.Conv2d(f // 2, c.head_features_2, 3, padding=1), nn.ReLU(),
            nn.Conv2d(c.head_features_2, 1, 1), nn.ReLU() if c.non_negative else Identity(),
            Identity())


class Dpt(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        self.pretrained = Pretrained(c)
        self.scratch = Scratch(c)

    def forward(self, x, trace=None):
        c = self.c
        gh, gw = x.shape[2] // c.patch_size, x.shape[3] // c.patch_size
        tokens = self.pretrained.model(x)
        rn = []
        for i in range(4):
            record(trace, "beit_tokens_block%02d" % c.hooks[i], tokens[i])
            ops = getattr(self.pretrained, "act_postprocess%d" % (i + 1))
            y = ops[0](tokens[i]).transpose(1, 2)
            y = y.reshape(y.shape[0], y.shape[1], gh, gw)
            y = ops[4](ops[3](y))
            record(trace, "reassembled_%d" % (i + 1), y)
            r = getattr(self.scratch, "layer%d_rn" % (i + 1))(y)
            record(trace, "layer%d_rn" % (i + 1), r)
            rn.append(r)
        s = self.scratch
        path4 = s.refinenet4(rn[3], size=rn[2].shape[2:])
        path3 = s.refinenet3(path4, rn[2], size=rn[1].shape[2:])
        path2 = s.refinenet2(path3, rn[1], size=rn[0].shape[2:])
        path1 = s.refinenet1(path2, rn[0])
        for name, t in (("refinenet4", path4), ("refinenet3", path3), ("refinenet2", path2),
                        ("refinenet1", path1)):
            record(trace, name, t)
        oc = s.output_conv
        h = oc[0](path1)
        h = F.interpolate(h, scale_factor=2, mode="bilinear", align_corners=True)
        out_conv = oc[3](oc[2](h))
        record(trace, "head_out_conv", out_conv)
        rel = oc[5](oc[4](out_conv)).squeeze(1)
        record(trace, "rel_depth", rel)
        return rel, out_conv, rn[3], (path4, path3, path2, path1)


class Holder(nn.Module):
    pass


# ---------------------------------------------------------------------------------------------
# ZoeDepth metric head
# ---------------------------------------------------------------------------------------------
class Mlp1x1(nn.Module):
    def __init__(self, cin, hidden, cout):
        super().__init__()
        self._net = nn.Sequential(nn.Conv2d(cin, hidden, 1), nn.ReLU(), nn.Conv2d(hidden, cout, 1))

    def forward(self, x):
        return self._net(x)


def inv_attractor(dx, alpha=300, gamma=2):
    return dx.div(1 + alpha * dx.pow(gamma))


def exp_attractor(dx, alpha=300, gamma=2):
    return torch.exp(-alpha * (torch.abs(dx) ** gamma)) * dx


class LogBinomialTransform(nn.Module):
    def __init__(self, n_classes):
        super().__init__()
        self.register_buffer("k_idx", torch.arange(0, n_classes).view(1, -1, 1, 1))
        self.register_buffer("K_minus_1", torch.Tensor([n_classes - 1]).view(1, -1, 1, 1))


class ConditionalLogBinomial(nn.Module):
    def __init__(self, cin, cond, n_classes, bottleneck_factor, min_temp, max_temp):
        super().__init__()
        self.log_binomial_transform = LogBinomialTransform(n_classes)
        bottleneck = (cin + cond) // bottleneck_factor
        self.mlp = nn.Sequential(nn.Conv2d(cin + cond, bottleneck, 1), nn.GELU(),
                                 nn.Conv2d(bottleneck, 4, 1), nn.Softplus())
        self.p_eps, self.min_temp, self.max_temp = 1e-4, min_temp, max_temp

    def forward(self, x, cond, trace=None):
        pt = self.mlp(torch.cat((x, cond), dim=1))
        p, t = pt[:, :2, ...], pt[:, 2:, ...]
        p = p + self.p_eps
        p = p[:, 0, ...] / (p[:, 0, ...] + p[:, 1, ...])
        t = t + self.p_eps
        t = (t[:, 0, ...] / (t[:, 0, ...] + t[:, 1, ...])).unsqueeze(1)
        t = (self.max_temp - self.min_temp) * t + self.min_temp
        record(trace, "clb_p", p)
        record(trace, "clb_t", t)
        # LogBinomial with ZoeDepth's Stirling log_binom.
        lb = self.log_binomial_transform
        k, n_minus_1 = lb.k_idx, lb.K_minus_1
        x = p.unsqueeze(1)
        one_minus = torch.clamp(1 - x, 1e-4, 1)
        x = torch.clamp(x, 1e-4, 1)
        n, kk = n_minus_1 + 1e-7, k + 1e-7
        log_binom = n * torch.log(n) - kk * torch.log(kk) - (n - kk) * torch.log(n - kk + 1e-7)
        y = log_binom + k * torch.log(x) + (n_minus_1 - k) * torch.log(one_minus)
        return torch.softmax(y / t, dim=1)


class ZoeDepth(nn.Module):
    def __init__(self, c):
        super().__init__()
        self.c = c
        normed = c.bin_centers_type == "normed"
        self.core = Holder()
        self.core.core = Dpt(c)
        f, emb = c.features, c.bin_embedding_dim
        self.conv2 = nn.Conv2d(f, f, 1)
        self.seed_bin_regressor = Mlp1x1(f, c.seed_mlp_dim, c.n_bins)
        self.seed_projector = Mlp1x1(f, c.projector_mlp_dim, emb)
        self.projectors = nn.ModuleList([Mlp1x1(f, c.projector_mlp_dim, emb) for _ in range(4)])
        self.attractors = nn.ModuleList([
            Mlp1x1(emb, c.attractor_mlp_dim, (2 if normed else 1) * na) for na in c.n_attractors])
        self.conditional_log_binomial = ConditionalLogBinomial(
            c.head_features_2 + 1, emb, c.n_bins, c.clb_bottleneck_factor, c.min_temp, c.max_temp)

    def prep(self, x):
        c = self.c
        y = bilinear_ac(x, resize_size(c, x.shape[2], x.shape[3]))
        mean = torch.tensor(c.mean, dtype=y.dtype, device=y.device).view(1, 3, 1, 1)
        std = torch.tensor(c.std, dtype=y.dtype, device=y.device).view(1, 3, 1, 1)
        return (y - mean) / std

    def _seed(self, x0):
        c = self.c
        a = self.seed_bin_regressor(x0)
        if c.bin_centers_type != "normed":
            centers = F.softplus(a)
            return centers, centers
        b = F.relu(a) + 1e-3
        widths_normed = b / b.sum(dim=1, keepdim=True)
        widths = (c.max_depth - c.min_depth) * widths_normed
        widths = F.pad(widths, (0, 0, 0, 0, 1, 0), mode="constant", value=c.min_depth)
        edges = torch.cumsum(widths, dim=1)
        return widths_normed, 0.5 * (edges[:, :-1] + edges[:, 1:])

    def _attract(self, i, x, b_prev, prev_embedding):
        c = self.c
        normed = c.bin_centers_type == "normed"
        x = x + bilinear_ac(prev_embedding, x.shape[2:])
        a = self.attractors[i](x)
        na = c.n_attractors[i]
        if normed:
            a = F.relu(a) + 1e-3
            points = a.view(a.shape[0], na, 2, a.shape[-2], a.shape[-1])[:, :, 0]
        else:
            points = F.softplus(a)
        b_centers = bilinear_ac(b_prev, points.shape[-2:])
        dist = inv_attractor if c.attractor_type == "inv" else exp_attractor
        d = dist(points.unsqueeze(2) - b_centers.unsqueeze(1), c.attractor_alpha,
                 c.attractor_gamma)
        delta = d.mean(dim=1) if c.attractor_kind == "mean" else d.sum(dim=1)
        b_new = b_centers + delta
        if not normed:
            return b_new, b_new
        centers = (c.max_depth - c.min_depth) * b_new + c.min_depth
        centers, _ = torch.sort(centers, dim=1)
        return b_new, torch.clip(centers, c.min_depth, c.max_depth)

    def forward(self, x, trace=None):
        c = self.c
        normed = c.bin_centers_type == "normed"
        x = self.prep(x)
        record(trace, "prep", x)
        rel, out_conv, l4_rn, levels = self.core.core(x, trace)
        x0 = self.conv2(l4_rn)
        record(trace, "conv2", x0)
        first, seed_centers = self._seed(x0)
        record(trace, "seed_bin_centers", seed_centers)
        if normed:
            record(trace, "seed_bin_widths_normed", first)
        b_prev = ((seed_centers - c.min_depth) / (c.max_depth - c.min_depth) if normed
                  else seed_centers)
        prev_embedding = self.seed_projector(x0)
        record(trace, "seed_projector", prev_embedding)
        for i in range(4):
            embedding = self.projectors[i](levels[i])
            record(trace, "projector_%d" % i, embedding)
            b, centers = self._attract(i, embedding, b_prev, prev_embedding)
            record(trace, "attractor_%d_centers" % i, centers)
            if normed:
                record(trace, "attractor_%d_b" % i, b)
            b_prev, prev_embedding = b, embedding
        last = out_conv
        h, w = last.shape[2:]
        if c.inverse_midas:
            rel = 1.0 / (rel + 1e-6)
            rel = (rel - rel.min()) / (rel.max() - rel.min())
        last = torch.cat((last, bilinear_ac(rel.unsqueeze(1), (h, w))), dim=1)
        embedding = bilinear_ac(embedding, (h, w))
        probs = self.conditional_log_binomial(last, embedding, trace)
        centers = bilinear_ac(centers, probs.shape[-2:])
        depth = torch.sum(probs * centers, dim=1, keepdim=True)
        record(trace, "metric_depth", depth)
        return depth

    def _infer_pass(self, x, pad_input):
        c = self.c
        pad_h = int(np.sqrt(x.shape[2] / 2) * c.fh) if pad_input else 0
        pad_w = int(np.sqrt(x.shape[3] / 2) * c.fw) if pad_input else 0
        if pad_h > 0 or pad_w > 0:
            x = F.pad(x, [pad_w, pad_w, pad_h, pad_h], mode="reflect")
        out = self.forward(x)
        if out.shape[-2:] != x.shape[-2:]:
            out = F.interpolate(out, size=(x.shape[2], x.shape[3]), mode="bicubic",
                                align_corners=False)
        if pad_h > 0:
            out = out[:, :, pad_h:-pad_h, :]
        if pad_w > 0:
            out = out[:, :, :, pad_w:-pad_w]
        return out

    def infer(self, x, with_flip_aug=True, pad_input=True):
        out = self._infer_pass(x, pad_input)
        if not with_flip_aug:
            return out
        out_flip = self._infer_pass(torch.flip(x, dims=[3]), pad_input)
        return (out + torch.flip(out_flip, dims=[3])) / 2


def randomize(model, seed):
    """Seeded random weights of a plausible scale (the fixture's rules, PROVENANCE.md)."""
    g = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for name, p in model.named_parameters():
            if name.endswith("gamma_1") or name.endswith("gamma_2"):
                p.copy_(torch.rand(p.shape, generator=g) * 0.4 + 0.1)
            elif name.endswith("relative_position_bias_table"):
                p.copy_(torch.randn(p.shape, generator=g))
            elif p.dim() >= 2:
                p.copy_(torch.randn(p.shape, generator=g) / math.sqrt(p[0].numel()))
            elif "norm" in name and name.endswith("weight"):
                p.copy_(1 + 0.1 * torch.randn(p.shape, generator=g))
            else:
                p.copy_(0.1 * torch.randn(p.shape, generator=g))


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux


# ---------------------------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------------------------
def read_bin(path, meta):
    data = np.fromfile(path, dtype="<f4")
    return torch.from_numpy(data.copy()).view(meta["shape"])


def check_fixture(folder):
    folder = os.path.abspath(folder)
    cfg_path = os.path.join(folder, "config.json")
    with open(cfg_path) as f:
        cfg_json = json.load(f)
    c = Config.from_fixture_json(cfg_path)
    model = ZoeDepth(c)
    ckpt = torch.load(os.path.join(folder, cfg_json["checkpoint"]["file"]), map_location="cpu")
    missing, unexpected = model.load_state_dict(ckpt["model"], strict=True)
    model.eval()
    with open(os.path.join(folder, "index.json")) as f:
        index = json.load(f)
    name = os.path.basename(folder)
    failures, compared = 0, 0
    with torch.no_grad():
        for input_name, meta in index["inputs"].items():
            x = read_bin(os.path.join(folder, "inputs", input_name + ".bin"), meta)
            trace = {}
            model(x, trace)
            trace["infer"] = model.infer(x)
            trace["infer_noflip"] = model.infer(x, with_flip_aug=False)
            worst, worst_name = 0.0, ""
            for tname, tmeta in index["expected"][input_name].items():
                ref = read_bin(os.path.join(folder, "expected", input_name, tname + ".bin"), tmeta)
                compared += 1
                if tname not in trace:
                    print("[zoe peer] %s/%s/%s: not produced by the peer FAIL"
                          % (name, input_name, tname))
                    failures += 1
                    continue
                got = trace[tname]
                if tuple(got.shape) != tuple(ref.shape):
                    print("[zoe peer] %s/%s/%s: shape %s, expected %s FAIL"
                          % (name, input_name, tname, tuple(got.shape), tuple(ref.shape)))
                    failures += 1
                    continue
                max_ref = ref.abs().max().item()
                err = (got - ref).abs().max().item()
                rel = err / max(max_ref, 1e-30)
                ok = rel <= REL_TOLERANCE
                failures += 0 if ok else 1
                print("[zoe peer] %-12s %-5s %-22s max_abs_err %.3e  max|ref| %.3e  rel %.3e  %s"
                      % (name, input_name, tname, err, max_ref, rel, "ok" if ok else "FAIL"))
                if rel > worst:
                    worst, worst_name = rel, tname
            print("[zoe peer] %s/%s: worst relative error %.3e (%s)"
                  % (name, input_name, worst, worst_name))
    print("[zoe peer] %s: %d tensors compared, %d failed" % (name, compared, failures))
    return 0 if failures == 0 and compared > 0 else 1


def fixture_sets(folder):
    """A set folder (with config.json) itself, or the sets (subfolders with one) of a root."""
    if os.path.exists(os.path.join(folder, "config.json")):
        return [folder]
    return sorted(os.path.join(folder, d) for d in os.listdir(folder)
                  if os.path.exists(os.path.join(folder, d, "config.json")))


def check_fixtures(folder, skip_code):
    if not os.path.isdir(folder):
        print("zoe_peer: fixture folder %s is absent" % folder)
        return skip_code if skip_code is not None else 1
    sets = fixture_sets(folder)
    if not sets:
        print("zoe_peer: no fixture set (a folder with config.json) in %s" % folder)
        return 1
    status, checked = 0, 0
    for s in sets:
        with open(os.path.join(s, "config.json")) as f:
            variant = json.load(f)["variant"]
        if variant not in ("ZoeD_N", "ZoeD_K"):
            print("[zoe peer] %s: %s is not implemented by the peer; not checked"
                  % (os.path.basename(s), variant))
            continue
        status |= check_fixture(s)
        checked += 1
    if checked == 0:
        print("zoe_peer: no ZoeD_N/ZoeD_K set in %s" % folder)
        return 1
    return status


def read_manifest(path):
    keys = []
    with open(path) as f:
        for line in f:
            line = line.rstrip("\n")
            if line:
                key, shape, dtype = line.split("\t")
                shape = [int(d) for d in shape.strip("[]").split(",") if d]
                keys.append((key, shape, dtype))
    return keys


def save_random_checkpoint(out, manifest, variant, seed):
    model = ZoeDepth(Config.official(variant))
    randomize(model, seed)
    state = model.state_dict()
    ordered = collections.OrderedDict()
    for key, shape, dtype in read_manifest(manifest):
        if key not in state:
            raise SystemExit("%s: key %s is not in the peer model" % (manifest, key))
        t = state.pop(key)
        if list(t.shape) != shape or str(t.dtype).replace("torch.", "") != dtype:
            raise SystemExit("%s: %s is %s %s in the peer, %s %s in the manifest"
                             % (manifest, key, list(t.shape), t.dtype, shape, dtype))
        ordered[key] = t
    if state:
        raise SystemExit("peer keys not in %s: %s" % (manifest, sorted(state)[:5]))
    del model
    torch.save({"model": ordered, "optimizer": None, "epoch": 0}, out)
    print("wrote %s: %d entries, %d bytes" % (out, len(ordered), os.path.getsize(out)))
    return 0


def bench(args):
    torch.set_num_threads(args.threads)
    model = ZoeDepth(Config.official(args.variant))
    if args.weights:
        model.load_state_dict(torch.load(args.weights, map_location="cpu")["model"], strict=True)
    else:
        randomize(model, args.seed)
    model.eval()
    params = sum(p.numel() for p in model.parameters())
    x = torch.rand((1, 3, args.height, args.width), generator=torch.Generator().manual_seed(1))
    samples, cpu_samples = [], []
    with torch.no_grad():
        run = (lambda: model(x)) if args.mode == "forward" else (lambda: model.infer(x))
        for _ in range(args.warmup):
            run()
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            out = run()
            cpu_samples.append(1000.0 * (time.process_time() - c0))
            samples.append(1000.0 * (time.perf_counter() - t0))
    result = {
        "ms_samples": samples,
        "ms_median": statistics.median(samples) if samples else None,
        # process CPU time of each sample (all threads): robust on a shared, busy machine
        "cpu_ms_samples": cpu_samples,
        "peak_rss_mb": peak_rss_mb(),
        "params": params,
        "variant": "ZoeD_" + args.variant,
        "mode": args.mode,
        "height": args.height,
        "width": args.width,
        "threads": torch.get_num_threads(),
        "torch": torch.__version__,
        "output_shape": list(out.shape) if samples else None,
    }
    text = json.dumps(result, indent=1)
    if args.json:
        tmp = args.json + ".tmp"
        with open(tmp, "w") as f:
            f.write(text + "\n")
        os.replace(tmp, args.json)
    print(text)
    return 0


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check-fixture", metavar="DIR",
                    help="compare against a fixture set, or every N/K set of a fixtures folder")
    ap.add_argument("--check-fixtures-default", metavar="DIR",
                    help="as --check-fixture on $BODYSLAM_ZOE_FIXTURES, else DIR")
    ap.add_argument("--skip-code", type=int,
                    help="exit code when torch or the fixtures are absent (CTest's skip)")
    ap.add_argument("--save-random-checkpoint", metavar="OUT", help="write a random checkpoint")
    ap.add_argument("--manifest", help="key manifest for --save-random-checkpoint")
    ap.add_argument("--variant", default="N", choices=["N", "K"])
    ap.add_argument("--height", type=int, default=384)
    ap.add_argument("--width", type=int, default=512)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--mode", default="forward", choices=["forward", "infer"])
    ap.add_argument("--weights", help="official checkpoint instead of random weights")
    ap.add_argument("--seed", type=int, default=20240601)
    ap.add_argument("--json", metavar="OUT", help="write the timing result here")
    args = ap.parse_args(argv)
    if args.check_fixtures_default:
        args.check_fixture = os.environ.get("BODYSLAM_ZOE_FIXTURES") or args.check_fixtures_default
    if args.check_fixture:
        return check_fixtures(args.check_fixture, args.skip_code)
    if args.save_random_checkpoint:
        if not args.manifest:
            ap.error("--save-random-checkpoint needs --manifest")
        return save_random_checkpoint(args.save_random_checkpoint, args.manifest, args.variant,
                                      args.seed)
    return bench(args)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
