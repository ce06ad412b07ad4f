"""PyTorch reference model of LiteViLNet (RGB + geometry road segmentation).

This module is the naming and structural truth for vilrt: the C++ builder
mirrors the module tree below and its parameter names, the ONNX importer is
tested against exports of it, and the weight dump (export_weights.py) uses the
same names.  See docs/model.md for the full description, every open choice and
its reading, the parameter table and the MAC count.

Module tree (parameter names are these paths + ".weight", ".bias", ...):

    rgb.stage{0..4}.<torchvision features index>...   MobileNetV3-Large features
                                                      split [0:2][2:4][4:7][7:13][13:17]
    geo.stem.{0,1,3,4}                                Conv3x3 s2 / BN / Conv3x3 / BN
    geo.stage{1..4}.{0,1,3,4}                         DW3x3 s2 / BN / PW1x1 / BN
    msfm.{0..4}.reduce                                shared Conv1x1 C->d (bias)
    msfm.{l}.rgb_conv.{0,1}, msfm.{l}.geo_conv.{0,1}  Conv3x3 d->d / BN (+ReLU)
    msfm.{l}.eca.conv                                 Conv1d 1->1, k in {3,5}, no bias
    msfm.{l}.ca.{conv1,bn1,conv_h,conv_w}             Coordinate Attention
    msfm.{l}.cma.{wq,wk,wv,wo,norm}                   global-query cross-modal attention
    msfm.{l}.gate.{0,1}                               Conv1x1 2d->d (no bias) / BN
    msfm.{l}.fuse.{0,1}                               Conv3x3 d->C / BN (+ReLU)
    bridge.down.{0,1}, bridge.dw.{0,1}, bridge.up.{0,1}
    decoder.bottleneck                                Conv1x1 960->128 (bias)
    decoder.up.{0..3}.skip                            Conv1x1 C_skip->C_out (bias)
    decoder.up.{0..3}.conv.{0,1,3,4}                  DoubleConv: Conv3x3/BN/Conv3x3/BN
    head                                              Conv1x1 16->1 (bias)
    aux.{0,1,2}                                       Conv1x1 64/32/16 -> 1 (bias)

Conv-BN-activation groups are nn.Sequential with index 0 = conv, 1 = BN,
2 = activation (torchvision's Conv2dNormActivation convention, which the RGB
stream uses internally as well).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from typing import Dict, Iterable, List, Optional, Tuple

import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

# Feature widths per scale (strides 2, 4, 8, 16, 32).
WIDTHS: Tuple[int, ...] = (16, 24, 40, 112, 960)
# Slices of torchvision's mobilenet_v3_large().features that make the 5 RGB stages.
RGB_SPLITS: Tuple[Tuple[int, int], ...] = ((0, 2), (2, 4), (4, 7), (7, 13), (13, 17))
# Decoder widths: bottleneck, then the outputs of the four UpBlocks.
DECODER_WIDTHS: Tuple[int, ...] = (128, 64, 32, 16, 16)
# UpBlocks after which an auxiliary head is evaluated (training only).
AUX_BLOCKS: Tuple[int, ...] = (0, 1, 2)
BRIDGE_WIDTH = 128
BRIDGE_KERNEL = 7
BRIDGE_DROPOUT = 0.2

# Numbers the reference must reproduce (paper + docs/model.md).
EXPECTED_PARAMS: Dict[str, int] = {
    "rgb": 2_971_952,
    "geo": 120_528,
    "bridge": 254_464,
    "aux": 115,
    "total": 14_039_247,
}


def eca_kernel_size(channels: int, gamma: int = 2, b: int = 1) -> int:
    """Adaptive ECA kernel size (ECA-Net, Wang et al. 2020): nearest odd |(log2 C + b)/gamma|."""
    t = int(abs((math.log2(channels) + b) / gamma))
    return t if t % 2 else t + 1


def coord_att_mip(channels: int) -> int:
    """Hidden width of Coordinate Attention: max(8, d // 16)."""
    return max(8, channels // 16)


def conv_bn_act(cin: int, cout: int, k: int, stride: int = 1, groups: int = 1,
                act: Optional[nn.Module] = None) -> nn.Sequential:
    """Conv (no bias) -> BN -> activation; children named 0, 1, 2."""
    layers: List[nn.Module] = [
        nn.Conv2d(cin, cout, k, stride=stride, padding=k // 2, groups=groups, bias=False),
        nn.BatchNorm2d(cout),
    ]
    if act is not None:
        layers.append(act)
    return nn.Sequential(*layers)


# --------------------------------------------------------------------------- encoders

class RGBStream(nn.Module):
    """MobileNetV3-Large features in 5 stages (taps at strides 2..32)."""

    def __init__(self) -> None:
        super().__init__()
        # ImageNet weights are loaded from a user checkpoint, never downloaded here.
        features = torchvision.models.mobilenet_v3_large(weights=None).features
        # Slicing an nn.Sequential keeps the original child names, so stage s holds
        # children named by their torchvision `features` index, e.g. rgb.stage1.2...
        for s, (a, b) in enumerate(RGB_SPLITS):
            self.add_module(f"stage{s}", features[a:b])

    def forward(self, x: torch.Tensor) -> List[torch.Tensor]:
        taps = []
        for s in range(len(RGB_SPLITS)):
            x = getattr(self, f"stage{s}")(x)
            taps.append(x)
        return taps


class GeoStream(nn.Module):
    """Two-conv stem + four depth-wise-separable stages, widths 16/24/40/112/960."""

    def __init__(self, in_ch: int = 3) -> None:
        super().__init__()
        c0 = WIDTHS[0]
        self.stem = nn.Sequential(
            nn.Conv2d(in_ch, c0, 3, stride=2, padding=1, bias=False),  # stem.0
            nn.BatchNorm2d(c0),                                        # stem.1
            nn.ReLU(inplace=True),                                     # stem.2
            nn.Conv2d(c0, c0, 3, stride=1, padding=1, bias=False),     # stem.3
            nn.BatchNorm2d(c0),                                        # stem.4
            nn.ReLU(inplace=True),                                     # stem.5
        )
        for s in range(1, len(WIDTHS)):
            cin, cout = WIDTHS[s - 1], WIDTHS[s]
            self.add_module(f"stage{s}", nn.Sequential(
                nn.Conv2d(cin, cin, 3, stride=2, padding=1, groups=cin, bias=False),  # .0 DW
                nn.BatchNorm2d(cin),                                                  # .1
                nn.ReLU(inplace=True),                                                # .2
                nn.Conv2d(cin, cout, 1, bias=False),                                  # .3 PW
                nn.BatchNorm2d(cout),                                                 # .4
                nn.ReLU(inplace=True),                                                # .5
            ))

    def forward(self, x: torch.Tensor) -> List[torch.Tensor]:
        x = self.stem(x)
        taps = [x]
        for s in range(1, len(WIDTHS)):
            x = getattr(self, f"stage{s}")(x)
            taps.append(x)
        return taps


# --------------------------------------------------------------------------- MSFM parts

class ECA(nn.Module):
    """Efficient Channel Attention: GAP -> Conv1d(k) over channels -> sigmoid -> scale."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        k = eca_kernel_size(channels)
        self.conv = nn.Conv1d(1, 1, k, padding=(k - 1) // 2, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c = x.shape[0], x.shape[1]
        y = F.adaptive_avg_pool2d(x, 1)               # B,C,1,1  (GlobalAveragePool)
        y = self.conv(y.reshape(b, 1, c))             # channels as the 1-D axis
        y = torch.sigmoid(y).reshape(b, c, 1, 1)
        return x * y


class CoordAtt(nn.Module):
    """Coordinate Attention, official layout (Hou et al. 2021), mip = max(8, d // 16).

    Directional means: x_h = mean over W (B,C,H,1), x_w = mean over H laid out as
    (B,C,W,1); concat on dim 2; 1x1 d->mip (bias) - BN - h_swish; split back;
    two 1x1 mip->d (bias) + sigmoid; out = x * a_w * a_h.
    """

    def __init__(self, channels: int) -> None:
        super().__init__()
        mip = coord_att_mip(channels)
        self.conv1 = nn.Conv2d(channels, mip, 1)
        self.bn1 = nn.BatchNorm2d(mip)
        self.act = nn.Hardswish()
        self.conv_h = nn.Conv2d(mip, channels, 1)
        self.conv_w = nn.Conv2d(mip, channels, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        x_h = x.mean(dim=3, keepdim=True)                       # B,C,H,1
        x_w = x.mean(dim=2, keepdim=True).reshape(b, c, w, 1)   # B,C,W,1 (== permute, size-1 axis)
        y = torch.cat([x_h, x_w], dim=2)                        # B,C,H+W,1
        y = self.act(self.bn1(self.conv1(y)))
        y_h, y_w = torch.split(y, [h, w], dim=2)
        a_h = torch.sigmoid(self.conv_h(y_h))                   # B,C,H,1
        a_w = torch.sigmoid(self.conv_w(y_w.reshape(b, -1, 1, w)))  # B,C,1,W
        return x * a_w * a_h


class CrossModalAttention(nn.Module):
    """Global-query CMA: one pooled RGB query attends over the N geometry positions.

    Q = Wq GAP(rgb) (B,1,d); K = Wk geo -> (B,d,N) (= K^T); V = Wv geo -> (B,d,N);
    alpha = softmax(Q K^T / sqrt(d)) over the last axis (B,1,N) -- no N x N matrix;
    c = LN(Wo (V alpha^T)); returns rgb + expand(c).
    The 1/sqrt(d) scale is applied to Q (d values) rather than to the N scores.
    """

    def __init__(self, channels: int) -> None:
        super().__init__()
        d = channels
        self.scale = 1.0 / math.sqrt(d)
        self.wq = nn.Linear(d, d)
        self.wk = nn.Conv2d(d, d, 1)
        self.wv = nn.Conv2d(d, d, 1)
        self.wo = nn.Linear(d, d)
        self.norm = nn.LayerNorm(d, eps=1e-5)

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        b, d, h, w = rgb.shape
        n = h * w
        q = self.wq(F.adaptive_avg_pool2d(rgb, 1).reshape(b, d)) * self.scale  # B,d
        k = self.wk(geo).reshape(b, d, n)                                      # B,d,N
        v = self.wv(geo).reshape(b, d, n)                                      # B,d,N
        scores = torch.matmul(q.reshape(b, 1, d), k)                           # B,1,N
        alpha = torch.softmax(scores, dim=-1)                                  # B,1,N
        ctx = torch.matmul(v, alpha.reshape(b, n, 1)).reshape(b, d)            # B,d
        c = self.norm(self.wo(ctx))                                            # B,d
        return rgb + c.reshape(b, d, 1, 1)


class MSFM(nn.Module):
    """Multi-Scale Feature Fusion Module at one scale (C channels, d = C/2)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        c, d = channels, channels // 2
        self.reduce = nn.Conv2d(c, d, 1)                         # shared by both modalities
        self.rgb_conv = conv_bn_act(d, d, 3, act=nn.ReLU(inplace=True))
        self.geo_conv = conv_bn_act(d, d, 3, act=nn.ReLU(inplace=True))
        self.eca = ECA(d)
        self.ca = CoordAtt(d)
        self.cma = CrossModalAttention(d)
        self.gate = conv_bn_act(2 * d, d, 1)                     # W_g, no bias, then BN
        self.fuse = conv_bn_act(d, c, 3, act=nn.ReLU(inplace=True))

    def forward(self, f_rgb: torch.Tensor, f_geo: torch.Tensor) -> torch.Tensor:
        r = self.eca(self.rgb_conv(self.reduce(f_rgb)))          # rgb_hat
        g = self.ca(self.geo_conv(self.reduce(f_geo)))           # geo_hat
        cross = self.cma(r, g)                                   # F_cross
        gate = torch.sigmoid(self.gate(torch.cat([r, g], dim=1)))
        m = gate * r + (1.0 - gate) * g
        return self.fuse(m + cross)


# --------------------------------------------------------------------------- bridge / decoder

class Bridge(nn.Module):
    """Large-kernel bridge on F_fused_4: F + BN(W_up Drop(GELU(BN(DW7x7(GELU(BN(W_down F)))))))."""

    def __init__(self, channels: int = WIDTHS[-1], width: int = BRIDGE_WIDTH,
                 kernel: int = BRIDGE_KERNEL, dropout: float = BRIDGE_DROPOUT) -> None:
        super().__init__()
        self.down = conv_bn_act(channels, width, 1, act=nn.GELU())                # down.0/1/2
        self.dw = nn.Sequential(                                                   # dw.0/1/2/3
            nn.Conv2d(width, width, kernel, padding=kernel // 2, groups=width, bias=False),
            nn.BatchNorm2d(width),
            nn.GELU(),
            nn.Dropout(dropout),
        )
        self.up = conv_bn_act(width, channels, 1)                                  # up.0/1

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.up(self.dw(self.down(x)))


class UpBlock(nn.Module):
    """D = DoubleConv([Up2x(D_prev); Conv1x1(skip)]); the skip is mapped to the output width."""

    def __init__(self, cin: int, cskip: int, cout: int) -> None:
        super().__init__()
        self.skip = nn.Conv2d(cskip, cout, 1)
        self.conv = nn.Sequential(
            nn.Conv2d(cin + cout, cout, 3, padding=1, bias=False),  # conv.0
            nn.BatchNorm2d(cout),                                   # conv.1
            nn.ReLU(inplace=True),                                  # conv.2
            nn.Conv2d(cout, cout, 3, padding=1, bias=False),        # conv.3
            nn.BatchNorm2d(cout),                                   # conv.4
            nn.ReLU(inplace=True),                                  # conv.5
        )

    def forward(self, x: torch.Tensor, skip: torch.Tensor) -> torch.Tensor:
        # H, W are multiples of 32, so the skip is exactly twice x's size: the bilinear
        # resize "to the skip's size" is a fixed x2 (ONNX Resize, scales 2, half_pixel).
        x = F.interpolate(x, scale_factor=2.0, mode="bilinear", align_corners=False)
        return self.conv(torch.cat([x, self.skip(skip)], dim=1))


class Decoder(nn.Module):
    def __init__(self) -> None:
        super().__init__()
        self.bottleneck = nn.Conv2d(WIDTHS[-1], DECODER_WIDTHS[0], 1)
        blocks = []
        for i in range(4):
            cin, cout = DECODER_WIDTHS[i], DECODER_WIDTHS[i + 1]
            cskip = WIDTHS[3 - i]
            blocks.append(UpBlock(cin, cskip, cout))
        self.up = nn.ModuleList(blocks)

    def forward(self, enh: torch.Tensor, fused: List[torch.Tensor]) -> List[torch.Tensor]:
        """Returns the outputs of the four UpBlocks (strides 16, 8, 4, 2)."""
        x = self.bottleneck(enh)
        outs = []
        for i, blk in enumerate(self.up):
            x = blk(x, fused[3 - i])
            outs.append(x)
        return outs


# --------------------------------------------------------------------------- network

class LiteViLNet(nn.Module):
    """LiteViLNet. forward(rgb, geo) -> logits (B,1,H,W); H, W multiples of 32.

    In training mode the result is (logits, [aux0, aux1, aux2]) with the auxiliary
    logits at the resolution of their decoder block (strides 16, 8, 4); in eval mode
    the auxiliary heads are bypassed and only logits are returned.
    """

    def __init__(self) -> None:
        super().__init__()
        self.rgb = RGBStream()
        self.geo = GeoStream()
        self.msfm = nn.ModuleList([MSFM(c) for c in WIDTHS])
        self.bridge = Bridge()
        self.decoder = Decoder()
        self.head = nn.Conv2d(DECODER_WIDTHS[-1], 1, 1)
        self.aux = nn.ModuleList([nn.Conv2d(DECODER_WIDTHS[i + 1], 1, 1) for i in AUX_BLOCKS])

    @staticmethod
    def check_input(rgb: torch.Tensor, geo: torch.Tensor) -> None:
        if torch.jit.is_tracing() or torch.jit.is_scripting():
            return
        if rgb.dim() != 4 or rgb.shape[1] != 3 or geo.shape != rgb.shape:
            raise ValueError(f"rgb and geo must both be Bx3xHxW, got {tuple(rgb.shape)}"
                             f" and {tuple(geo.shape)}")
        h, w = rgb.shape[-2:]
        if h % 32 or w % 32:
            raise ValueError(f"H and W must be multiples of 32, got {h}x{w}")

    def forward_features(self, rgb: torch.Tensor, geo: torch.Tensor) -> "OrderedDict[str, torch.Tensor]":
        """Every named intermediate, in execution order (used for I/O dumps)."""
        self.check_input(rgb, geo)
        t: "OrderedDict[str, torch.Tensor]" = OrderedDict()
        rgb_taps = self.rgb(rgb)
        geo_taps = self.geo(geo)
        fused = []
        for l in range(len(WIDTHS)):
            t[f"rgb.stage{l}"] = rgb_taps[l]
            t[f"geo.stage{l}" if l else "geo.stem"] = geo_taps[l]
        for l, m in enumerate(self.msfm):
            f = m(rgb_taps[l], geo_taps[l])
            t[f"msfm.{l}"] = f
            fused.append(f)
        enh = self.bridge(fused[-1])
        t["bridge"] = enh
        dec = self.decoder(enh, fused)
        for i, d in enumerate(dec):
            t[f"decoder.up.{i}"] = d
        y = self.head(dec[-1])
        t["head"] = y
        t["logits"] = F.interpolate(y, scale_factor=2.0, mode="bilinear", align_corners=False)
        if self.training:
            for j, i in enumerate(AUX_BLOCKS):
                t[f"aux.{j}"] = self.aux[j](dec[i])
        return t

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor):
        t = self.forward_features(rgb, geo)
        if self.training:
            return t["logits"], [t[f"aux.{j}"] for j in range(len(AUX_BLOCKS))]
        return t["logits"]


# --------------------------------------------------------------------------- init / loading

DEFAULT_SEED = 0
CONV_GAIN = 1.5  # conv weight variance = CONV_GAIN / fan_in


@torch.no_grad()
def init_seeded(model: nn.Module, seed: int = DEFAULT_SEED) -> nn.Module:
    """Deterministic initialisation with non-trivial normalisation statistics.

    One torch.Generator seeded with `seed` is consumed by the modules in
    `named_modules()` order:
      Conv1d/Conv2d  weight ~ N(0, 1.5/fan_in) (fan_in = Cin/groups*k*k; gain 1.5
                     keeps activations O(1) through the 40+ layers),
                     bias ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in))
      Linear         weight ~ N(0, 1/in), bias ~ U(-1/sqrt(in), 1/sqrt(in))
      BatchNorm2d    weight ~ U(0.5, 1.5), bias ~ U(-0.2, 0.2),
                     running_mean ~ U(-0.2, 0.2), running_var ~ U(0.5, 2.0),
                     num_batches_tracked = 0
      LayerNorm      weight ~ U(0.5, 1.5), bias ~ U(-0.2, 0.2)
    The result depends only on `seed` (and torch's CPU RNG algorithm), not on the
    global RNG state.
    """
    g = torch.Generator().manual_seed(int(seed))

    def normal_(t: torch.Tensor, std: float) -> None:
        t.copy_(torch.randn(t.shape, generator=g) * std)

    def uniform_(t: torch.Tensor, lo: float, hi: float) -> None:
        t.copy_(torch.rand(t.shape, generator=g) * (hi - lo) + lo)

    for _, m in model.named_modules():
        if isinstance(m, (nn.Conv1d, nn.Conv2d)):
            fan_in = m.weight[0].numel()
            normal_(m.weight, math.sqrt(CONV_GAIN / fan_in))
            if m.bias is not None:
                b = 1.0 / math.sqrt(fan_in)
                uniform_(m.bias, -b, b)
        elif isinstance(m, nn.Linear):
            normal_(m.weight, math.sqrt(1.0 / m.in_features))
            b = 1.0 / math.sqrt(m.in_features)
            uniform_(m.bias, -b, b)
        elif isinstance(m, nn.BatchNorm2d):
            uniform_(m.weight, 0.5, 1.5)
            uniform_(m.bias, -0.2, 0.2)
            uniform_(m.running_mean, -0.2, 0.2)
            uniform_(m.running_var, 0.5, 2.0)
            m.num_batches_tracked.zero_()
        elif isinstance(m, nn.LayerNorm):
            uniform_(m.weight, 0.5, 1.5)
            uniform_(m.bias, -0.2, 0.2)
    return model


def _unwrap_state_dict(obj) -> Dict[str, torch.Tensor]:
    if isinstance(obj, nn.Module):
        return obj.state_dict()
    if isinstance(obj, dict):
        for key in ("state_dict", "model_state_dict", "model", "net"):
            if key in obj and isinstance(obj[key], dict):
                return _unwrap_state_dict(obj[key])
        return obj
    raise TypeError(f"unsupported checkpoint object: {type(obj).__name__}")


def load_checkpoint(model: nn.Module, path: str, strict: bool = True,
                    strip_prefixes: Iterable[str] = ("module.", "model.")) -> nn.Module:
    """Load a user's state_dict checkpoint (torch.save of a state_dict, or a dict holding
    one under 'state_dict' / 'model_state_dict' / 'model' / 'net').

    Leading 'module.' (DataParallel) or 'model.' prefixes are stripped when every key has
    them. With strict=True any missing or unexpected key is an error that lists them.
    """
    obj = torch.load(path, map_location="cpu")
    sd = _unwrap_state_dict(obj)
    for p in strip_prefixes:
        if sd and all(k.startswith(p) for k in sd):
            sd = {k[len(p):]: v for k, v in sd.items()}
    own = model.state_dict()
    missing = [k for k in own if k not in sd]
    unexpected = [k for k in sd if k not in own]
    bad_shape = [k for k in own if k in sd and tuple(sd[k].shape) != tuple(own[k].shape)]
    if strict and (missing or unexpected or bad_shape):
        def head(xs):
            return ", ".join(xs[:8]) + (f", ... ({len(xs)} in all)" if len(xs) > 8 else "")
        msg = [f"checkpoint {path} does not match LiteViLNet:"]
        if missing:
            msg.append(f"  missing: {head(missing)}")
        if unexpected:
            msg.append(f"  unexpected: {head(unexpected)}")
        if bad_shape:
            msg.append("  shape mismatch: " + head(
                [f"{k} {tuple(sd[k].shape)} vs {tuple(own[k].shape)}" for k in bad_shape]))
        raise RuntimeError("\n".join(msg))
    model.load_state_dict({k: v for k, v in sd.items() if k in own and k not in bad_shape},
                          strict=False)
    return model


def build_model(checkpoint: Optional[str] = None, seed: int = DEFAULT_SEED,
                eval_mode: bool = True) -> LiteViLNet:
    """LiteViLNet with seeded weights, or with a checkpoint's weights when given."""
    model = LiteViLNet()
    if checkpoint:
        load_checkpoint(model, checkpoint)
    else:
        init_seeded(model, seed)
    return model.eval() if eval_mode else model


# --------------------------------------------------------------------------- counting

PARTS: Tuple[str, ...] = ("rgb", "geo", "msfm", "bridge", "decoder", "head", "aux")


def count_params(model: nn.Module) -> "OrderedDict[str, int]":
    """Trainable parameters per part (BN running stats excluded), plus per-scale MSFM.

    Keys: rgb, geo, msfm, msfm.0 .. msfm.4, bridge, decoder, head, aux, total.
    `head` (17) is reported on its own; decoder + head is the whole decoder side.
    """
    out: "OrderedDict[str, int]" = OrderedDict()
    for part in PARTS:
        mod = getattr(model, part)
        out[part] = sum(p.numel() for p in mod.parameters())
        if part == "msfm":
            for l, m in enumerate(mod):
                out[f"msfm.{l}"] = sum(p.numel() for p in m.parameters())
    out["total"] = sum(p.numel() for p in model.parameters())
    return out


MAC_TERMS: Tuple[str, ...] = ("conv", "linear", "matmul", "bn", "layernorm", "upsample", "pool")


def count_macs_by_part(model: LiteViLNet, height: int = 384, width: int = 1248
                       ) -> "OrderedDict[str, OrderedDict[str, int]]":
    """MACs of one eval forward pass at batch 1, per part and term, via forward hooks.

    Terms (fvcore's conventions, see docs/model.md):
      conv      Conv1d/Conv2d: Cout * Cin/groups * prod(k) * prod(out spatial) (no bias)
      linear    in * out per row
      matmul    the two CMA products: prod(A.shape) * B.shape[-1]
      bn        eval BatchNorm: 2 * input numel (affine)
      layernorm 5 * input numel
      upsample  bilinear: 4 * output numel
      pool      global / directional average pooling: input numel
                (ECA and CMA GAP, torchvision SE GAP, and Coordinate Attention's two
                directional means, which fvcore sees as adaptive_avg_pool2d in the
                official layout)
    Activations, softmax and element-wise ops count 0, as in fvcore. The auxiliary
    heads are bypassed in eval and count 0.
    """
    counts: "OrderedDict[str, OrderedDict[str, int]]" = OrderedDict(
        (p, OrderedDict((t, 0) for t in MAC_TERMS)) for p in PARTS)
    hooks = []

    def add(part: str, term: str, n: int) -> None:
        counts[part][term] += int(n)

    def make_hook(part: str, m: nn.Module):
        if isinstance(m, (nn.Conv1d, nn.Conv2d)):
            return lambda mod, inp, out: add(part, "conv", mod.weight.numel() * out[0, 0].numel() * out.shape[0])
        if isinstance(m, nn.Linear):
            return lambda mod, inp, out: add(part, "linear", inp[0].numel() * mod.out_features)
        if isinstance(m, nn.BatchNorm2d):
            return lambda mod, inp, out: add(part, "bn", inp[0].numel() * (2 if mod.affine else 1))
        if isinstance(m, nn.LayerNorm):
            return lambda mod, inp, out: add(part, "layernorm",
                                             inp[0].numel() * (5 if mod.elementwise_affine else 4))
        if isinstance(m, (ECA, torchvision.ops.misc.SqueezeExcitation)):
            # the module's forward starts with a global average pool of its input
            return lambda mod, inp, out: add(part, "pool", inp[0].numel())
        if isinstance(m, CoordAtt):
            # two directional means over the input
            return lambda mod, inp, out: add(part, "pool", 2 * inp[0].numel())
        if isinstance(m, CrossModalAttention):
            def cma(mod, inp, out):
                rgb = inp[0]
                add(part, "pool", rgb.numel())           # GAP for the query
                add(part, "matmul", 2 * rgb.numel())     # Q K^T (1xd @ dxN), V alpha^T (dxN @ Nx1)
            return cma
        if isinstance(m, UpBlock):
            # x2 bilinear of the block input: 4 * (4 * input numel)
            return lambda mod, inp, out: add(part, "upsample", 16 * inp[0].numel())
        return None

    for part in PARTS:
        for m in getattr(model, part).modules():
            h = make_hook(part, m)
            if h is not None:
                hooks.append(m.register_forward_hook(h))
    # final x2 bilinear of the head output: 4 * (4 * head output numel)
    hooks.append(model.head.register_forward_hook(
        lambda mod, inp, out: add("head", "upsample", 16 * out.numel())))
    was_training = model.training
    model.eval()
    try:
        with torch.no_grad():
            x = torch.zeros(1, 3, height, width)
            model(x, x)
    finally:
        for h in hooks:
            h.remove()
        model.train(was_training)
    for c in counts.values():
        c["conv_linear"] = c["conv"] + c["linear"]
        c["total"] = sum(c[t] for t in MAC_TERMS)
    return counts


def count_macs(model: LiteViLNet, height: int = 384, width: int = 1248) -> "OrderedDict[str, int]":
    """Whole-network MACs per term (see count_macs_by_part), plus conv_linear
    (conv + linear, the "core" figure) and total."""
    by_part = count_macs_by_part(model, height, width)
    res: "OrderedDict[str, int]" = OrderedDict(
        (t, sum(c[t] for c in by_part.values())) for t in MAC_TERMS)
    res["conv_linear"] = res["conv"] + res["linear"]
    res["total"] = sum(res[t] for t in MAC_TERMS)
    return res


def _fmt(n: int) -> str:
    return f"{n:,}"


def main() -> None:
    import argparse
    ap = argparse.ArgumentParser(description="LiteViLNet parameter and MAC counts")
    ap.add_argument("--height", type=int, default=384)
    ap.add_argument("--width", type=int, default=1248)
    ap.add_argument("--no-macs", action="store_true")
    args = ap.parse_args()
    model = build_model()
    for k, v in count_params(model).items():
        print(f"params {k:10s} {_fmt(v):>12s}")
    if not args.no_macs:
        by_part = count_macs_by_part(model, args.height, args.width)
        print(f"MACs at {args.height}x{args.width} (fvcore convention):")
        print(f"{'part':10s}" + "".join(f"{t:>15s}" for t in MAC_TERMS + ("total",)))
        for part, c in by_part.items():
            print(f"{part:10s}" + "".join(f"{_fmt(c[t]):>15s}" for t in MAC_TERMS + ("total",)))
        for k, v in count_macs(model, args.height, args.width).items():
            print(f"macs   {k:12s} {_fmt(v):>16s}  ({v / 1e9:.4f} G)")


if __name__ == "__main__":
    main()
