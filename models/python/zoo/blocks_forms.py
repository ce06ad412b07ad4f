"""Equivalence zoo, blocks written with the ops other authors and exporters produce.

Each class computes the same function as its family's canonical form in blocks.py, written with
an op the canonical export never contains: ONNX Clip (relu6, clamp, hardtanh), Einsum
(torch.einsum), the Where-based lerp torch.onnx writes for torch.lerp, a softmax written out
(exp(x - max) / sum), a sigmoid written out (1 / (1 + exp(-x))), Sub / Div with a constant first
input, and a Gemm with transA (the form onnxoptimizer's fuse_transpose_into_gemm writes; see
export_zoo.fuse_transpose_into_gemm). `extend(FAMILIES)` adds them to blocks.FAMILIES.

MIN_OPSET on a class: the lowest opset torch.onnx can export it at (Einsum: 12); export_zoo.py
raises a lower configuration to it and compares the plan with the canonical form's at the
configuration asked for.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

import blocks as B


# --------------------------------------------------------------------------- attention


class AttnEinsum(nn.Module):
    """Scores and context by torch.einsum keeping the query axis ('bqd,bdn->bqn', then
    'bqn,bdn->bqd'); q from mean + Linear; the scale on the scores."""

    MIN_OPSET = 12

    def __init__(self, d: int) -> None:
        super().__init__()
        self.q = nn.Linear(d, d)
        self.k = nn.Conv2d(d, d, 1)
        self.v = nn.Conv2d(d, d, 1)
        self.o = nn.Linear(d, d)
        self.ln = nn.LayerNorm(d)
        self.scale = d ** -0.5

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        q = self.q(rgb.mean(dim=(2, 3))).unsqueeze(1)          # B,1,d
        k = self.k(geo).flatten(2)                              # B,d,N
        v = self.v(geo).flatten(2)                              # B,d,N
        a = torch.einsum("bqd,bdn->bqn", q, k).mul(self.scale).softmax(-1)
        ctx = torch.einsum("bqn,bdn->bqd", a, v).flatten(1)     # B,d
        return rgb + self.ln(self.o(ctx)).unsqueeze(-1).unsqueeze(-1)


class AttnManualSoftmax(nn.Module):
    """The softmax written out: exp(s - max) / sum(exp(s - max)) over the positions (ReduceMax,
    Exp, ReduceSum, Div in ONNX); K, V by 1x1 conv; q from GAP + Linear scaled."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.wq = nn.Linear(d, d)
        self.wk = nn.Conv2d(d, d, 1)
        self.wv = nn.Conv2d(d, d, 1)
        self.wo = nn.Linear(d, d)
        self.norm = nn.LayerNorm(d)
        self.d = d

    def forward(self, rgb: torch.Tensor, geo: torch.Tensor) -> torch.Tensor:
        b, d = rgb.shape[:2]
        q = self.wq(F.adaptive_avg_pool2d(rgb, 1).flatten(1)) / math.sqrt(self.d)
        k = self.wk(geo).reshape(b, d, -1)
        v = self.wv(geo).reshape(b, d, -1)
        s = torch.matmul(q.reshape(b, 1, d), k)                  # B,1,N
        e = torch.exp(s - s.amax(dim=-1, keepdim=True))
        a = e / e.sum(dim=-1, keepdim=True)
        ctx = torch.matmul(v, a.transpose(1, 2)).reshape(b, d)
        return rgb + self.norm(self.wo(ctx)).reshape(b, d, 1, 1)


# --------------------------------------------------------------------------- squeeze-excitation


class SeGemmTransA(nn.Module):
    """Linear FCs written with addmm on the pooled channels taken as a column (C,1) of the one
    image (batch 1), HardSigmoid: the first FC's transpose of the column becomes Gemm transA once
    fuse_transpose_into_gemm runs (export_zoo)."""

    CANONICAL_ORDER = ("w1", "b1", "w2", "b2")
    FUSE_TRANSPOSE_INTO_GEMM = True

    def __init__(self, d: int, sq: int) -> None:
        super().__init__()
        self.w1 = nn.Parameter(torch.zeros(sq, d))
        self.b1 = nn.Parameter(torch.zeros(sq))
        self.w2 = nn.Parameter(torch.zeros(d, sq))
        self.b2 = nn.Parameter(torch.zeros(d))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, c = x.shape[:2]
        col = x.mean(dim=(2, 3), keepdim=True)[0, :, :, 0]        # C,1 (batch 1)
        h = F.relu(torch.addmm(self.b1, col.t(), self.w1.t()))
        s = F.hardsigmoid(torch.addmm(self.b2, h, self.w2.t()))
        return x * s.reshape(b, c, 1, 1)


# --------------------------------------------------------------------------- gate blend


class GateTorchLerp(B.GateBase):
    """torch.lerp(b, a, s) (torch.onnx: Where(|s| < 0.5, b + s(a - b), a - (a - b)(1 - s)))"""

    def forward(self, a, b):
        return torch.lerp(b, a, self.s(a, b))


class GateManualSigmoid(nn.Module):
    """The gate's sigmoid written out, 1 / (1 + exp(-z)) (Div with a constant first input), and
    (1 - s) as Sub with a constant first input."""

    def __init__(self, d: int) -> None:
        super().__init__()
        self.gate = B.L.conv_bn_act(2 * d, d, 1)

    def forward(self, a, b):
        s = 1.0 / (1.0 + torch.exp(-self.gate(torch.cat([a, b], dim=1))))
        return a * s + (1.0 - s) * b


# --------------------------------------------------------------------------- HardSwish


class HswishRelu6(B.ActBase):
    """x * relu6(x + 3) / 6 (ONNX Clip with min / max inputs)"""

    def forward(self, x):
        y = self.pre(x)
        return y * F.relu6(y + 3.0) / 6.0


class HswishHardtanh(B.ActBase):
    """x * (hardtanh(x + 3, 0, 6) / 6)"""

    def forward(self, x):
        y = self.pre(x)
        return y * (F.hardtanh(y + 3.0, 0.0, 6.0) / 6.0)


class HswishClampDiv(B.ActBase):
    """x / 6 * clamp(x + 3, 0, 6)"""

    def forward(self, x):
        y = self.pre(x)
        return y / 6.0 * torch.clamp(y + 3.0, min=0.0, max=6.0)


def extend(families) -> None:
    families["attention"][1].update(einsum=AttnEinsum, manual_softmax=AttnManualSoftmax)
    families["se"][1].update(gemm_transa=lambda d: SeGemmTransA(d, B.SE_SQUEEZE))
    families["gate"][1].update(torch_lerp=GateTorchLerp, manual_sigmoid=GateManualSigmoid)
    families["hardswish"][1].update(relu6=HswishRelu6, hardtanh=HswishHardtanh, clamp_div=HswishClampDiv)
