"""Equivalence zoo, blocks: independently written PyTorch forms of each block vilrt fuses.

Every block family has a canonical form (the one litevilnet.py uses, or torch's own module) and
variants written the way other authors and exporters write the same computation: other reshape
styles, Linear instead of a 1x1 conv, the attention scale on the scores, q or K, the pooled maps
concatenated or split differently, the gate blend rearranged, decomposed normalisations and
activations. Within a family every variant computes the same function of its inputs (up to FP32
rounding) and has the same parameter count, and vilrt must compile each into the same fused kernel
kinds as the canonical form (tests/zoo).

A block is built by `make(family, variant, channels)`; its inputs are `inputs(family, channels, h, w)`.
Weights are seeded by `init_block` (deterministic, BN statistics non-trivial).
"""

from __future__ import annotations

import math
from typing import Callable, Dict, List, Tuple

import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

import litevilnet as L

# --------------------------------------------------------------------------- attention
# softmax(s * q K^T) V with one pooled query: q from rgb, K and V from geo; returns rgb + LN(Wo ctx).


class AttnLinearTokens(nn.Module):
    """K, V by Linear on the token matrix (B,N,d); q from mean + Linear; scale on the scores;
    ctx = MatMul(attn, V)."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.query = nn.Linear(d, d)
        self.key = nn.Linear(d, d)
        self.value = nn.Linear(d, d)
        self.out = nn.Linear(d, d)
        self.ln = nn.LayerNorm(d)
        self.d = d

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        b, d = rgb.shape[0], rgb.shape[1]
        tokens = geo.flatten(2).transpose(1, 2)                 # B,N,d
        q = self.query(rgb.mean(dim=(2, 3))).unsqueeze(1)       # B,1,d
        k = self.key(tokens)                                    # B,N,d
        v = self.value(tokens)                                  # B,N,d
        s = torch.matmul(q, k.transpose(1, 2)) * (self.d ** -0.5)  # B,1,N
        a = s.softmax(dim=-1)
        ctx = torch.matmul(a, v).squeeze(1)                     # B,d
        return rgb + self.ln(self.out(ctx))[:, :, None, None]


class AttnScaleOnK(nn.Module):
    """1x1 conv K, V flattened; q from GAP + Linear; the scale on K; ctx = MatMul(V, attn^T)
    with attn^T by transpose."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.q_proj = nn.Linear(d, d)
        self.k_proj = nn.Conv2d(d, d, 1)
        self.v_proj = nn.Conv2d(d, d, 1)
        self.o_proj = nn.Linear(d, d)
        self.norm = nn.LayerNorm(d)
        self.scale = 1.0 / math.sqrt(d)

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        b, d, h, w = rgb.shape
        q = self.q_proj(torch.flatten(F.adaptive_avg_pool2d(rgb, (1, 1)), 1)).view(b, 1, d)
        k = torch.flatten(self.k_proj(geo), 2) * self.scale    # B,d,N
        v = torch.flatten(self.v_proj(geo), 2)                  # B,d,N
        a = F.softmax(torch.bmm(q, k), dim=2)                   # B,1,N
        ctx = torch.bmm(v, a.transpose(1, 2)).view(b, d)        # B,d
        return rgb + self.norm(self.o_proj(ctx)).view(b, d, 1, 1)


class AttnMatMulQuery(nn.Module):
    """q from ReduceMean + MatMul with explicit weight and bias parameters; scores divided by
    sqrt(d); ctx = MatMul(attn, V^T); LayerNorm written out."""

    # state_dict keys in the canonical block's order (bare parameters come first in a state_dict)
    CANONICAL_ORDER = ("wq", "bq", "wk.weight", "wk.bias", "wv.weight", "wv.bias", "wo.weight", "wo.bias",
                       "gamma", "beta")

    def __init__(self, d: int) -> None:
        super().__init__()
        self.wq = nn.Parameter(torch.zeros(d, d))  # seeded by init_block / networks._seeded
        self.bq = nn.Parameter(torch.zeros(d))
        self.wk = nn.Conv2d(d, d, 1)
        self.wv = nn.Conv2d(d, d, 1)
        self.wo = nn.Linear(d, d)
        self.gamma = nn.Parameter(torch.ones(d))
        self.beta = nn.Parameter(torch.zeros(d))
        self.d = d

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        b, d = rgb.shape[0], rgb.shape[1]
        q = torch.matmul(rgb.mean(dim=[2, 3]), self.wq.t()) + self.bq      # B,d
        k = self.wk(geo).reshape(b, d, -1)
        v = self.wv(geo).reshape(b, d, -1)
        scores = torch.matmul(q.unsqueeze(1), k) / math.sqrt(self.d)     # B,1,N
        attn = torch.softmax(scores, -1)
        ctx = torch.matmul(attn, v.permute(0, 2, 1)).reshape(b, d)       # B,d
        y = self.wo(ctx)
        mu = y.mean(-1, keepdim=True)
        var = ((y - mu) ** 2).mean(-1, keepdim=True)
        y = (y - mu) / torch.sqrt(var + 1e-5) * self.gamma + self.beta
        return rgb + y.reshape(b, d, 1, 1)


class AttnColumn(nn.Module):
    """Scores as a column: bmm(K^T, q) (B,N,1), softmax over dim 1, ctx = bmm(V, attn)."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.to_q = nn.Linear(d, d)
        self.to_k = nn.Conv2d(d, d, kernel_size=1)
        self.to_v = nn.Conv2d(d, d, kernel_size=1)
        self.to_out = nn.Linear(d, d)
        self.ln = nn.LayerNorm(d, eps=1e-5)
        self.scale = d ** -0.5

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        b, d = rgb.shape[:2]
        q = self.to_q(F.adaptive_avg_pool2d(rgb, 1).view(b, d)).view(b, d, 1)
        k = self.to_k(geo).view(b, d, -1)
        v = self.to_v(geo).view(b, d, -1)
        attn = torch.softmax(torch.bmm(k.transpose(1, 2), q) * self.scale, dim=1)   # B,N,1
        ctx = torch.bmm(v, attn).view(b, d)
        return rgb + self.ln(self.to_out(ctx)).view(b, d, 1, 1)


# --------------------------------------------------------------------------- ECA


class EcaOfficial(nn.Module):
    """The ECA-Net code: Conv1d over squeeze(-1).transpose(-1, -2), sigmoid after the way back,
    x * y.expand_as(x) (an ONNX Expand of data)."""

    def __init__(self, d: int) -> None:
        super().__init__()
        k = L.eca_kernel_size(d)
        self.avg_pool = nn.AdaptiveAvgPool2d(1)
        self.conv = nn.Conv1d(1, 1, kernel_size=k, padding=(k - 1) // 2, bias=False)
        self.sigmoid = nn.Sigmoid()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.avg_pool(x)
        y = self.conv(y.squeeze(-1).transpose(-1, -2)).transpose(-1, -2).unsqueeze(-1)
        y = self.sigmoid(y)
        return x * y.expand_as(x)


class EcaConv2d(nn.Module):
    """Conv2d (k x 1) over the pooled channels laid out along H of a permuted tensor."""

    def __init__(self, d: int) -> None:
        super().__init__()
        k = L.eca_kernel_size(d)
        self.conv = nn.Conv2d(1, 1, (k, 1), padding=((k - 1) // 2, 0), bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = x.mean((2, 3), keepdim=True).permute(0, 3, 1, 2)   # B,1,C,1
        y = torch.sigmoid(self.conv(y)).permute(0, 2, 1, 3)     # B,C,1,1
        return y * x


class EcaReshape(nn.Module):
    """Reshape form: mean without keepdim, view to (B,1,C), view back to (B,C,1,1)."""

    def __init__(self, d: int) -> None:
        super().__init__()
        k = L.eca_kernel_size(d)
        self.conv = nn.Conv1d(1, 1, k, padding=k // 2, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c = x.shape[:2]
        y = self.conv(x.mean(dim=(-2, -1)).view(b, 1, c))
        return x * y.view(b, c, 1, 1).sigmoid()


# --------------------------------------------------------------------------- squeeze-excitation


class SeLinear(nn.Module):
    """Linear FCs on the flattened pool, ReLU, HardSigmoid."""

    def __init__(self, d: int, sq: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(d, sq)
        self.fc2 = nn.Linear(sq, d)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c = x.shape[:2]
        s = F.adaptive_avg_pool2d(x, 1).flatten(1)
        s = F.hardsigmoid(self.fc2(F.relu(self.fc1(s))))
        return x * s.view(b, c, 1, 1)


class SeConvSigmoid(nn.Module):
    """1x1 convs on mean(keepdim), ReLU, Sigmoid."""

    def __init__(self, d: int, sq: int) -> None:
        super().__init__()
        self.reduce = nn.Conv2d(d, sq, 1)
        self.expand = nn.Conv2d(sq, d, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        s = self.expand(torch.relu(self.reduce(x.mean((2, 3), keepdim=True))))
        return torch.sigmoid(s) * x


class SeLinearMean(nn.Module):
    """Linear FCs on mean (no keepdim), ReLU, Sigmoid, broadcast by indexing."""

    def __init__(self, d: int, sq: int) -> None:
        super().__init__()
        self.mlp = nn.Sequential(nn.Linear(d, sq), nn.ReLU(), nn.Linear(sq, d), nn.Sigmoid())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x * self.mlp(x.mean(dim=(2, 3)))[:, :, None, None]


class SeTorchvision(nn.Module):
    def __init__(self, d: int, sq: int) -> None:
        super().__init__()
        self.se = torchvision.ops.misc.SqueezeExcitation(d, sq, scale_activation=nn.Hardsigmoid)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.se(x)


# --------------------------------------------------------------------------- coordinate attention


class CaPermuteSplit(nn.Module):
    """Official Hou et al. code style: pooled maps permuted, split, permuted back; x * a_h * a_w;
    h_swish written as x * hardsigmoid(x)."""

    def __init__(self, d: int) -> None:
        super().__init__()
        mip = L.coord_att_mip(d)
        self.conv1 = nn.Conv2d(d, mip, 1, 1, 0)
        self.bn1 = nn.BatchNorm2d(mip)
        self.conv_h = nn.Conv2d(mip, d, 1, 1, 0)
        self.conv_w = nn.Conv2d(mip, d, 1, 1, 0)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        n, c, h, w = x.size()
        x_h = torch.mean(x, dim=3, keepdim=True)
        x_w = torch.mean(x, dim=2, keepdim=True).permute(0, 1, 3, 2)
        y = self.bn1(self.conv1(torch.cat([x_h, x_w], dim=2)))
        y = y * F.hardsigmoid(y)
        x_h, x_w = torch.split(y, [h, w], dim=2)
        x_w = x_w.permute(0, 1, 3, 2)
        a_h = self.conv_h(x_h).sigmoid()
        a_w = self.conv_w(x_w).sigmoid()
        return x * a_h * a_w


class CaSlice(nn.Module):
    """Pooled maps by mean without keepdim + unsqueeze; the shared map cut by slicing."""

    def __init__(self, d: int) -> None:
        super().__init__()
        mip = L.coord_att_mip(d)
        self.shared = nn.Sequential(nn.Conv2d(d, mip, 1), nn.BatchNorm2d(mip), nn.Hardswish())
        self.gate_h = nn.Conv2d(mip, d, 1)
        self.gate_w = nn.Conv2d(mip, d, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        ph = x.mean(3).unsqueeze(-1)                 # B,C,H,1
        pw = x.mean(2).unsqueeze(-1)                 # B,C,W,1
        y = self.shared(torch.cat((ph, pw), 2))
        ah = torch.sigmoid(self.gate_h(y[:, :, :h]))
        aw = torch.sigmoid(self.gate_w(y[:, :, h:].transpose(2, 3)))
        return aw * (x * ah)


class CaFlatten(nn.Module):
    """Width map by transpose of the H-mean; back by reshape; operand orders swapped."""

    def __init__(self, d: int) -> None:
        super().__init__()
        mip = L.coord_att_mip(d)
        self.conv1 = nn.Conv2d(d, mip, 1)
        self.bn1 = nn.BatchNorm2d(mip)
        self.act = nn.Hardswish()
        self.fh = nn.Conv2d(mip, d, 1)
        self.fw = nn.Conv2d(mip, d, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c, h, w = x.shape
        pw = x.mean(2, keepdim=True).transpose(2, 3)          # B,C,W,1
        y = self.act(self.bn1(self.conv1(torch.cat([x.mean(-1, keepdim=True), pw], 2))))
        yh, yw = y.split([h, w], 2)
        return (self.fw(yw.reshape(b, -1, 1, w)).sigmoid() * x) * self.fh(yh).sigmoid()


# --------------------------------------------------------------------------- gate blend
# s = sigmoid(BN(conv1x1(cat(a, b)))); out = s*a + (1-s)*b


class GateBase(nn.Module):
    def __init__(self, d: int) -> None:
        super().__init__()
        self.gate = L.conv_bn_act(2 * d, d, 1)

    def s(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        return torch.sigmoid(self.gate(torch.cat([a, b], dim=1)))


class GateCanonical(GateBase):
    def forward(self, a, b):
        s = self.s(a, b)
        return s * a + (1.0 - s) * b


class GateLerp(GateBase):
    """b + s * (a - b)"""

    def forward(self, a, b):
        return b + self.s(a, b) * (a - b)


class GateLerpSwapped(GateBase):
    """(a - b) * s + b"""

    def forward(self, a, b):
        return (a - b) * self.s(a, b) + b


class GateSwapped(GateBase):
    """b * (1 - s) + a * s"""

    def forward(self, a, b):
        s = self.s(a, b)
        return b * (1 - s) + a * s


# --------------------------------------------------------------------------- LayerNorm / GELU / HardSwish
# LayerNorm over the channels of a pooled vector, as in the attention block: x (B,C,H,W) ->
# LN(mean_hw(x)) (B,C) broadcast back onto x.


class LnBase(nn.Module):
    def __init__(self, d: int) -> None:
        super().__init__()
        self.proj = nn.Linear(d, d)

    def pooled(self, x):
        return self.proj(F.adaptive_avg_pool2d(x, 1).flatten(1))


class LnTorch(LnBase):
    def __init__(self, d):
        super().__init__(d)
        self.norm = nn.LayerNorm(d)

    def forward(self, x):
        return x + self.norm(self.pooled(x)).reshape(x.shape[0], -1, 1, 1)


class LnPow(LnBase):
    """mean / (x-mu)**2 / sqrt / div, affine after."""

    CANONICAL_ORDER = ("proj.weight", "proj.bias", "weight", "bias")

    def __init__(self, d):
        super().__init__(d)
        self.weight = nn.Parameter(torch.ones(d))
        self.bias = nn.Parameter(torch.zeros(d))

    def forward(self, x):
        y = self.pooled(x)
        mu = y.mean(-1, keepdim=True)
        var = (y - mu).pow(2).mean(-1, keepdim=True)
        y = (y - mu) / (var + 1e-5).sqrt()
        return x + (y * self.weight + self.bias).reshape(x.shape[0], -1, 1, 1)


class LnRsqrt(LnBase):
    """d * d for the variance, multiplied by rsqrt, affine as weight * y + bias."""

    CANONICAL_ORDER = ("proj.weight", "proj.bias", "g", "b")

    def __init__(self, d):
        super().__init__(d)
        self.g = nn.Parameter(torch.ones(d))
        self.b = nn.Parameter(torch.zeros(d))

    def forward(self, x):
        y = self.pooled(x)
        dv = y - y.mean(dim=1, keepdim=True)
        y = dv * torch.rsqrt((dv * dv).mean(dim=1, keepdim=True) + 1e-5)
        return x + (self.g * y + self.b)[:, :, None, None]


class ActBase(nn.Module):
    """conv1x1 -> BN -> activation (the activation then sits in the conv's epilogue)."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(d, d, 1, bias=False)
        self.bn = nn.BatchNorm2d(d)

    def pre(self, x):
        return self.bn(self.conv(x))


class GeluTorch(ActBase):
    def forward(self, x):
        return F.gelu(self.pre(x))


class GeluErfDiv(ActBase):
    """0.5 * x * (1 + erf(x / sqrt 2))"""

    def forward(self, x):
        y = self.pre(x)
        return 0.5 * y * (1.0 + torch.erf(y / math.sqrt(2.0)))


class GeluErfMul(ActBase):
    """x * (erf(x * 0.7071...) + 1) / 2"""

    def forward(self, x):
        y = self.pre(x)
        return y * (torch.erf(y * 0.7071067811865476) + 1.0) / 2.0


class HswishTorch(ActBase):
    def forward(self, x):
        return F.hardswish(self.pre(x))


class HswishHsig(ActBase):
    """x * hardsigmoid(x)"""

    def forward(self, x):
        y = self.pre(x)
        return y * F.hardsigmoid(y)


class HswishHsigSwapped(ActBase):
    """nn.Hardsigmoid()(x) * x"""

    def __init__(self, d):
        super().__init__(d)
        self.hs = nn.Hardsigmoid()

    def forward(self, x):
        y = self.pre(x)
        return self.hs(y) * y


# --------------------------------------------------------------------------- the table

SE_SQUEEZE = 8  # SE hidden width for the block tests (torchvision: _make_divisible(C // 4, 8))

# family -> (inputs, {variant: constructor(d)}); the first variant is the canonical one.
FAMILIES: Dict[str, Tuple[List[str], Dict[str, Callable[[int], nn.Module]]]] = {
    "attention": (["rgb", "geo"], {
        "canonical": L.CrossModalAttention,
        "linear_tokens": AttnLinearTokens,
        "scale_on_k": AttnScaleOnK,
        "matmul_query": AttnMatMulQuery,
        "column": AttnColumn,
    }),
    "eca": (["x"], {
        "canonical": L.ECA,
        "official": EcaOfficial,
        "conv2d_kx1": EcaConv2d,
        "reshape": EcaReshape,
    }),
    "se": (["x"], {
        "canonical": lambda d: SeTorchvision(d, SE_SQUEEZE),
        "linear": lambda d: SeLinear(d, SE_SQUEEZE),
        "conv_sigmoid": lambda d: SeConvSigmoid(d, SE_SQUEEZE),
        "linear_mean": lambda d: SeLinearMean(d, SE_SQUEEZE),
    }),
    "ca": (["x"], {
        "canonical": L.CoordAtt,
        "permute_split": CaPermuteSplit,
        "slice": CaSlice,
        "flatten": CaFlatten,
    }),
    "gate": (["a", "b"], {
        "canonical": GateCanonical,
        "lerp": GateLerp,
        "lerp_swapped": GateLerpSwapped,
        "swapped": GateSwapped,
    }),
    "layernorm": (["x"], {
        "canonical": LnTorch,
        "pow": LnPow,
        "rsqrt": LnRsqrt,
    }),
    "gelu": (["x"], {
        "canonical": GeluTorch,
        "erf_div": GeluErfDiv,
        "erf_mul": GeluErfMul,
    }),
    "hardswish": (["x"], {
        "canonical": HswishTorch,
        "hsig": HswishHsig,
        "hsig_swapped": HswishHsigSwapped,
    }),
}


def make(family: str, variant: str, d: int) -> nn.Module:
    return FAMILIES[family][1][variant](d)


def input_names(family: str) -> List[str]:
    return FAMILIES[family][0]


@torch.no_grad()
def init_block(m: nn.Module, seed: int) -> nn.Module:
    """Seeded weights by parameter order; BN statistics and LN affine non-trivial."""
    g = torch.Generator().manual_seed(seed)
    for name, p in m.named_parameters():
        fan_in = p[0].numel() if p.dim() > 1 else p.numel()
        if p.dim() > 1:
            p.copy_(torch.randn(p.shape, generator=g) * math.sqrt(1.5 / fan_in))
        elif name.endswith(("gamma", "g", "weight")) and "conv" not in name:
            p.copy_(torch.rand(p.shape, generator=g) + 0.5)
        else:
            p.copy_((torch.rand(p.shape, generator=g) - 0.5) * 0.4)
    for mod in m.modules():
        if isinstance(mod, nn.BatchNorm2d):
            mod.running_mean.copy_((torch.rand(mod.running_mean.shape, generator=g) - 0.5) * 0.4)
            mod.running_var.copy_(torch.rand(mod.running_var.shape, generator=g) * 1.5 + 0.5)
    return m.eval()


# Variants written with other exporters' ops (Clip, Einsum, lerp, written-out softmax / sigmoid,
# Gemm transA): models/python/zoo/blocks_forms.py adds them to the table.
import blocks_forms as _forms  # noqa: E402

_forms.extend(FAMILIES)
