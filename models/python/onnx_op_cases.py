#!/usr/bin/python3
"""Per-op ONNX test cases for the vilrt ONNX frontend (tests/onnx/test_onnx_ops.cpp).

    /usr/bin/python3 models/python/onnx_op_cases.py --out DIR [--only NAME]

Exports tiny torch modules (odd channel counts, small random shapes) at opsets 11, 13 and 17 and
writes, per case and opset, DIR/<case>_op<N>.onnx, raw little-endian float32 inputs and the outputs
PyTorch computed, and DIR/manifest.json describing them (input/output names, shapes, files,
tolerances, the IR ops the import must produce). Seeded: the same files every run.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import warnings

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

import onnx

OPSETS = (11, 13, 17)


class Lambda(nn.Module):
    def __init__(self, fn, *mods):
        super().__init__()
        self.fn = fn
        self.mods = nn.ModuleList(mods)

    def forward(self, *xs):
        return self.fn(self.mods, *xs)


def seeded_bn(c):
    bn = nn.BatchNorm2d(c)
    with torch.no_grad():
        bn.weight.uniform_(0.5, 1.5)
        bn.bias.uniform_(-0.5, 0.5)
        bn.running_mean.uniform_(-0.5, 0.5)
        bn.running_var.uniform_(0.5, 2.0)
    return bn


def seeded_ln(c):
    ln = nn.LayerNorm(c)
    with torch.no_grad():
        ln.weight.uniform_(0.5, 1.5)
        ln.bias.uniform_(-0.5, 0.5)
    return ln


def cases():
    """(name, module, input shapes, export kwargs, IR ops the import must contain)."""
    c = []

    def add(name, mod, shapes, ops=(), keep_bn=False, fold=True, positive=False, opsets=OPSETS):
        c.append(dict(name=name, mod=mod, shapes=shapes, ops=list(ops), keep_bn=keep_bn, fold=fold,
                      positive=positive, opsets=opsets))

    add("conv2d", nn.Conv2d(3, 13, 3, stride=2, padding=1), [(1, 3, 11, 9)], ["Conv"])
    add("conv2d_group_dilation", nn.Conv2d(12, 24, 3, padding=2, dilation=2, groups=3, bias=False),
        [(2, 12, 10, 7)], ["Conv"])
    add("conv2d_depthwise_rect", nn.Conv2d(13, 13, (3, 5), stride=(1, 2), padding=(1, 2), groups=13),
        [(1, 13, 7, 11)], ["Conv"])
    add("conv1d_eca", nn.Conv1d(1, 1, 3, padding=1, bias=False), [(1, 1, 13)], ["Conv"])
    add("batchnorm", seeded_bn(13), [(2, 13, 5, 7)], ["BatchNorm"], keep_bn=True)
    add("conv_bn_folded", nn.Sequential(nn.Conv2d(3, 13, 3, padding=1), seeded_bn(13)), [(1, 3, 8, 9)], ["Conv"])
    add("relu", nn.ReLU(), [(2, 13, 3, 5)], ["Relu"])
    add("sigmoid", nn.Sigmoid(), [(2, 13, 3, 5)], ["Sigmoid"])
    add("hardsigmoid", nn.Hardsigmoid(), [(2, 13, 3, 5)], ["HardSigmoid"])
    add("hardswish", nn.Hardswish(), [(2, 13, 3, 5)], ["HardSwish"])
    add("erf", Lambda(lambda m, x: torch.erf(x)), [(2, 13, 5)], ["Erf"])
    add("sqrt", Lambda(lambda m, x: torch.sqrt(x)), [(3, 13)], ["Sqrt"], positive=True)
    add("gelu", nn.GELU(), [(2, 13, 3, 5)], ["Gelu"])
    add("dropout_eval", nn.Sequential(nn.Dropout(0.3), nn.ReLU()), [(2, 13)], ["Relu"])
    add("binary_broadcast", Lambda(lambda m, x, y: (x + y) * (x - 0.5) / (y * y + 1.0) - y),
        [(2, 13, 4, 5), (13, 1, 1)], ["Add", "Sub", "Mul", "Div"])
    add("pow", Lambda(lambda m, x: torch.pow(x, 2) + torch.pow(x, 3.0)), [(2, 13, 3)], ["Pow"])
    add("pow_tensor", Lambda(lambda m, x, y: torch.pow(x, y)), [(2, 13, 3), (13, 3)], ["Pow"], positive=True)
    add("reduce_mean", Lambda(lambda m, x: x.mean(dim=(2, 3), keepdim=True) + x.mean(dim=-1, keepdim=True)),
        [(2, 13, 4, 5)], ["ReduceMean"])
    add("reduce_mean_nokeep", Lambda(lambda m, x: x.mean(dim=1)), [(2, 13, 5)], ["ReduceMean"])
    add("global_avg_pool", nn.AdaptiveAvgPool2d(1), [(2, 13, 5, 7)], ["GlobalAveragePool"])
    add("flatten_gemm", nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Linear(13, 7)),
        [(2, 13, 5, 3)], ["Gemm"])
    add("linear_3d", nn.Linear(13, 5), [(2, 7, 13)], ["MatMul"])
    add("matmul", Lambda(lambda m, x, y: torch.matmul(x, y)), [(2, 3, 5), (2, 5, 7)], ["MatMul"])
    add("softmax_last", nn.Softmax(dim=-1), [(2, 3, 13)], ["Softmax"])
    add("softmax_dim1", nn.Softmax(dim=1), [(2, 13, 3, 5)], ["Softmax"])
    add("reshape", Lambda(lambda m, x: x.view(x.size(0), -1, 5) * 2.0), [(2, 13, 3, 5)], ["Reshape"])
    add("reshape_shape_chain", Lambda(lambda m, x: x.reshape(x.shape[0], x.shape[1] * x.shape[2], -1) + 1.0),
        [(2, 13, 3, 5)], ["Reshape"], fold=False)
    add("transpose", Lambda(lambda m, x: x.permute(0, 2, 3, 1) + 0.0), [(2, 13, 3, 5)], ["Transpose"])
    add("slice", Lambda(lambda m, x: x[:, 1:10:2, :, -3:] * 1.5), [(2, 13, 4, 5)], ["Slice"])
    add("slice_split", Lambda(lambda m, x: torch.split(x, [5, 8], dim=1)[1] * torch.split(x, [5, 8], dim=1)[0].mean()),
        [(1, 13, 3)], ["Slice"])
    add("chunk", Lambda(lambda m, x: torch.chunk(x, 3, dim=2)[2] - torch.chunk(x, 3, dim=2)[0]), [(1, 3, 9, 5)], ["Slice"])
    add("gather_index", Lambda(lambda m, x: x[:, 2] + x[:, -1]), [(2, 13, 5)], ["Slice", "Reshape"])
    add("squeeze_unsqueeze", Lambda(lambda m, x: x.unsqueeze(1).squeeze(-1) * 3.0), [(2, 13, 5, 1)], ["Reshape"])
    add("concat", Lambda(lambda m, x, y: torch.cat([x, y, x * 2.0], dim=1)), [(2, 13, 3), (2, 3, 3)], ["Concat"])
    add("resize_bilinear_x2", Lambda(lambda m, x: F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=False)),
        [(1, 13, 5, 7)], ["Resize"])
    add("resize_bilinear_align", Lambda(lambda m, x: F.interpolate(x, scale_factor=2, mode="bilinear", align_corners=True)),
        [(1, 13, 5, 7)], ["Resize"])
    add("resize_bilinear_size", Lambda(lambda m, x: F.interpolate(x, size=(9, 13), mode="bilinear", align_corners=False)),
        [(1, 3, 5, 7)], ["Resize"])
    add("resize_bilinear_size_chain",
        Lambda(lambda m, x: F.interpolate(x, size=(x.shape[2] * 2, x.shape[3] * 2), mode="bilinear", align_corners=False)),
        [(1, 3, 5, 7)], ["Resize"], fold=False)
    add("resize_bilinear_down", Lambda(lambda m, x: F.interpolate(x, scale_factor=0.5, mode="bilinear", align_corners=False)),
        [(1, 13, 8, 10)], ["Resize"])
    add("resize_nearest_x2", Lambda(lambda m, x: F.interpolate(x, scale_factor=2, mode="nearest")), [(1, 13, 3, 5)],
        ["Resize"])
    add("layernorm", seeded_ln(13), [(2, 7, 13)], ["LayerNorm"])
    add("layernorm_2d", seeded_ln([5, 13]), [(2, 5, 13)], ["LayerNorm"])
    return c


def to_f32(path, a):
    np.ascontiguousarray(a, dtype="<f4").tofile(path)


def export_case(case, opset, out_dir, rng):
    torch.manual_seed(1000 + len(case["name"]) * 7 + opset)
    mod = case["mod"].eval()
    inputs = []
    for s in case["shapes"]:
        t = torch.from_numpy(rng.standard_normal(s).astype(np.float32))
        if case["positive"]:
            t = t.abs() + 0.25
        inputs.append(t)
    names = ["x", "y", "z"][: len(inputs)]
    with torch.no_grad():
        out = mod(*inputs)
    outs = out if isinstance(out, (tuple, list)) else (out,)
    out_names = [f"out{k}" for k in range(len(outs))]
    kw = dict(input_names=names, output_names=out_names, opset_version=opset,
              do_constant_folding=case["fold"])
    if case["keep_bn"]:
        kw["training"] = torch.onnx.TrainingMode.PRESERVE
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(mod, tuple(inputs), buf, **kw)
    proto = onnx.load_from_string(buf.getvalue())
    onnx.checker.check_model(proto)
    stem = f"{case['name']}_op{opset}"
    with open(os.path.join(out_dir, stem + ".onnx"), "wb") as f:
        f.write(buf.getvalue())
    entry = dict(name=case["name"], opset=opset, file=stem + ".onnx", ir_ops=case["ops"],
                 onnx_ops=sorted({n.op_type for n in proto.graph.node}), inputs=[], outputs=[],
                 atol=1e-5, rtol=1e-5)
    for n, t in zip(names, inputs):
        fn = f"{stem}.{n}.f32"
        to_f32(os.path.join(out_dir, fn), t.numpy())
        entry["inputs"].append(dict(name=n, shape=list(t.shape), file=fn))
    for n, t in zip(out_names, outs):
        fn = f"{stem}.{n}.f32"
        to_f32(os.path.join(out_dir, fn), t.detach().numpy())
        entry["outputs"].append(dict(name=n, shape=list(t.shape), file=fn))
    return entry


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True)
    ap.add_argument("--only", help="export only this case")
    args = ap.parse_args(argv)
    os.makedirs(args.out, exist_ok=True)
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    manifest = dict(format="vilrt-onnx-op-cases", version=1, torch=torch.__version__, onnx=onnx.__version__,
                    cases=[])
    for case in cases():
        if args.only and case["name"] != args.only:
            continue
        for opset in case["opsets"]:
            manifest["cases"].append(export_case(case, opset, args.out, rng))
    with open(os.path.join(args.out, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
        f.write("\n")
    print(f"wrote {len(manifest['cases'])} cases to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
