"""Equivalence zoo, whole networks: LiteViLNet written by other hands.

Each variant has the architecture of models/python/litevilnet.py and its 14,039,247 parameters, but
its own module layout, names, reshape styles and Linear-vs-conv choices, and the blocks written in
one of the zoo forms (blocks.py). Weights: litevilnet.init_seeded (by module type, so any layout
gets a deterministic, well-scaled initialisation). forward(rgb, geo) -> logits (1,1,H,W), eval mode.
"""

from __future__ import annotations

import math
from typing import Dict, List

import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

import blocks as B
import blocks_forms as F_
import litevilnet as L


def _cbr(cin, cout, k, stride=1, groups=1, relu=True):
    m = [nn.Conv2d(cin, cout, k, stride, k // 2, groups=groups, bias=False), nn.BatchNorm2d(cout)]
    if relu:
        m.append(nn.ReLU())
    return nn.Sequential(*m)


def _erf_gelu(x):
    return 0.5 * x * (1.0 + torch.erf(x / math.sqrt(2.0)))


def _erf_gelu_mul(x):
    return x * (torch.erf(x * 0.7071067811865476) + 1.0) / 2.0


class Fusion(nn.Module):
    """One MSFM scale with pluggable block forms."""

    def __init__(self, c: int, eca, ca, attn, gate) -> None:
        super().__init__()
        d = c // 2
        self.squeeze = nn.Conv2d(c, d, 1)
        self.branch_rgb = _cbr(d, d, 3)
        self.branch_geo = _cbr(d, d, 3)
        self.channel_att = eca(d)
        self.coord_att = ca(d)
        self.cross = attn(d)
        self.blend = gate(d)
        self.out = _cbr(d, c, 3)

    def forward(self, fr, fg):
        r = self.channel_att(self.branch_rgb(self.squeeze(fr)))
        g = self.coord_att(self.branch_geo(self.squeeze(fg)))
        return self.out(self.blend(r, g) + self.cross(r, g))


class Up(nn.Module):
    def __init__(self, cin, cskip, cout):
        super().__init__()
        self.lateral = nn.Conv2d(cskip, cout, 1)
        self.body = nn.Sequential(_cbr(cin + cout, cout, 3), _cbr(cout, cout, 3))

    def forward(self, x, skip):
        x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
        return self.body(torch.cat((x, self.lateral(skip)), 1))


class NetA(nn.Module):
    """One backbone Sequential tapped by index; geo stream as a flat list; MSFM blocks in the
    official-code forms (ECA-Net, Hou et al. CA), attention with Linear K/V on tokens, gate as
    b + s(a - b); GELU written out (x / sqrt 2)."""

    ECA, CA, ATTN, GATE = B.EcaOfficial, B.CaPermuteSplit, B.AttnLinearTokens, B.GateLerp
    GELU = staticmethod(_erf_gelu)

    def __init__(self) -> None:
        super().__init__()
        self.backbone = torchvision.models.mobilenet_v3_large(weights=None).features[:17]
        w = L.WIDTHS
        geo: List[nn.Module] = [_cbr(3, w[0], 3, 2), _cbr(w[0], w[0], 3)]
        for cin, cout in zip(w[:-1], w[1:]):
            geo += [_cbr(cin, cin, 3, 2, groups=cin), _cbr(cin, cout, 1)]
        self.geometry = nn.ModuleList(geo)
        self.fusions = nn.ModuleList([Fusion(c, self.ECA, self.CA, self.ATTN, self.GATE) for c in w])
        cb = L.BRIDGE_WIDTH
        self.b_down = _cbr(w[-1], cb, 1, relu=False)
        self.b_dw = _cbr(cb, cb, L.BRIDGE_KERNEL, groups=cb, relu=False)
        self.b_up = _cbr(cb, w[-1], 1, relu=False)
        dw = L.DECODER_WIDTHS
        self.neck = nn.Conv2d(w[-1], dw[0], 1)
        self.ups = nn.ModuleList([Up(dw[i], w[3 - i], dw[i + 1]) for i in range(4)])
        self.classifier = nn.Conv2d(dw[-1], 1, 1)
        self.aux_heads = nn.ModuleList([nn.Conv2d(dw[i + 1], 1, 1) for i in L.AUX_BLOCKS])  # training only

    def forward(self, rgb, geo):
        taps, x = [], rgb
        for i, layer in enumerate(self.backbone):
            x = layer(x)
            if i + 1 in (2, 4, 7, 13, 17):
                taps.append(x)
        gtaps, y = [], geo
        for i, layer in enumerate(self.geometry):
            y = layer(y)
            if i % 2 == 1:
                gtaps.append(y)
        fused = [f(a, b) for f, a, b in zip(self.fusions, taps, gtaps)]
        z = fused[-1]
        t = self.GELU(self.b_down(z))
        t = self.GELU(self.b_dw(t))
        z = z + self.b_up(t)
        x = self.neck(z)
        for i, up in enumerate(self.ups):
            x = up(x, fused[3 - i])
        return F.interpolate(self.classifier(x), scale_factor=2.0, mode="bilinear", align_corners=False)


class NetB(NetA):
    """Same layout class, other block forms: ECA by Conv2d k x 1 on a permuted tensor, CA by
    slicing, attention with a MatMul query and LayerNorm written out, gate b(1-s) + as, GELU as
    x (erf(x c) + 1) / 2."""

    ECA, CA, ATTN, GATE = B.EcaConv2d, B.CaSlice, B.AttnMatMulQuery, B.GateSwapped
    GELU = staticmethod(_erf_gelu_mul)


class NetC(NetA):
    """Other exporters' ops in a whole network: attention by torch.einsum (ONNX Einsum), the gate
    by torch.lerp (torch.onnx's Where form), ECA by reshapes, CA by transpose / flatten."""

    ECA, CA, ATTN, GATE = B.EcaReshape, B.CaFlatten, F_.AttnEinsum, F_.GateTorchLerp


@torch.no_grad()
def _seeded(m: nn.Module) -> nn.Module:
    """init_seeded by module type, then the bare parameters a module type does not cover (the
    MatMul query's weight / bias, written-out LayerNorm affines) from one more seeded generator."""
    L.init_seeded(m, L.DEFAULT_SEED)
    g = torch.Generator().manual_seed(L.DEFAULT_SEED + 1)
    for mod in m.modules():
        if isinstance(mod, B.AttnMatMulQuery):
            d = mod.wq.shape[1]
            mod.wq.copy_(torch.randn(mod.wq.shape, generator=g) / math.sqrt(d))
            mod.bq.copy_((torch.rand(mod.bq.shape, generator=g) * 2 - 1) / math.sqrt(d))
            mod.gamma.copy_(torch.rand(mod.gamma.shape, generator=g) + 0.5)
            mod.beta.copy_((torch.rand(mod.beta.shape, generator=g) - 0.5) * 0.4)
    for name, p in m.named_parameters():
        if not torch.isfinite(p).all():
            raise RuntimeError(f"parameter {name} left uninitialised")
    return m.eval()


VARIANTS = {
    "canonical": lambda: L.build_model(),
    "net_a": lambda: _seeded(NetA()),
    "net_b": lambda: _seeded(NetB()),
    "net_c": lambda: _seeded(NetC()),
}
