"""A small ONNX interpreter (torch functional ops) for the op set LiteViLNet exports.

Python has no onnxruntime here (and onnx 1.12 has no onnx.reference), so the tests run
the exported graphs with this to check that the export means what the model computes.
It implements ONNX semantics per node from the spec, independent of the exporter.
"""

import math

import numpy as np
import onnx
import onnx.numpy_helper
import torch
import torch.nn.functional as F


def _attrs(node):
    return {a.name: onnx.helper.get_attribute_value(a) for a in node.attribute}


def _conv(x, w, b, a):
    k = len(w.shape) - 2
    pads = a.get("pads", [0] * 2 * k)
    strides = a.get("strides", [1] * k)
    dil = a.get("dilations", [1] * k)
    g = a.get("group", 1)
    assert pads[:k] == pads[k:], "asymmetric pads not needed here"
    fn = F.conv1d if k == 1 else F.conv2d
    return fn(x, w, b, stride=strides, padding=pads[:k], dilation=dil, groups=g)


def _reshape(x, shape, allowzero):
    shape = [int(s) for s in shape]
    if not allowzero:
        shape = [x.shape[i] if s == 0 else s for i, s in enumerate(shape)]
    return x.reshape(shape)


def _resize(x, roi, scales, sizes, a):
    assert a.get("mode", b"nearest") in (b"linear", "linear")
    assert a.get("coordinate_transformation_mode") in (b"half_pixel", "half_pixel")
    s = [float(v) for v in scales]
    assert s[0] == 1 and s[1] == 1
    # half_pixel linear: x_in = (x_out + 0.5) / scale - 0.5, clamped at the borders
    return _bilinear_half_pixel(x, s[2], s[3])


def _bilinear_half_pixel(x, sh, sw):
    n, c, h, w = x.shape
    oh, ow = int(math.floor(h * sh)), int(math.floor(w * sw))

    def coords(o, i, s):
        src = (torch.arange(o, dtype=torch.float64) + 0.5) / s - 0.5
        src = src.clamp(min=0)
        i0 = src.floor().long().clamp(max=i - 1)
        i1 = (i0 + 1).clamp(max=i - 1)
        f = (src - i0.double()).clamp(0, 1)
        return i0, i1, f.to(x.dtype)

    y0, y1, fy = coords(oh, h, sh)
    x0, x1, fx = coords(ow, w, sw)
    top = x[:, :, y0, :] * (1 - fy)[:, None] + x[:, :, y1, :] * fy[:, None]
    return top[:, :, :, x0] * (1 - fx) + top[:, :, :, x1] * fx


def _slice(x, starts, ends, axes, steps):
    idx = [slice(None)] * x.dim()
    axes = axes if axes is not None else list(range(len(starts)))
    steps = steps if steps is not None else [1] * len(starts)
    for s, e, ax, st in zip(starts, ends, axes, steps):
        ax = int(ax) % x.dim()
        dim = x.shape[ax]
        s, e = int(s), int(e)
        s = max(0, min(dim, s + dim if s < 0 else s))
        e = max(0, min(dim, e + dim if e < 0 else e))
        idx[ax] = slice(s, e, int(st))
    return x[tuple(idx)]


def run(model: onnx.ModelProto, feeds: dict) -> dict:
    env = {t.name: torch.from_numpy(onnx.numpy_helper.to_array(t).copy())
           for t in model.graph.initializer}
    env.update({k: torch.as_tensor(v) for k, v in feeds.items()})
    env[""] = None
    for node in model.graph.node:
        a = _attrs(node)
        ins = [env[i] for i in node.input]
        op = node.op_type
        if op == "Constant":
            out = torch.from_numpy(onnx.numpy_helper.to_array(a["value"]).copy())
        elif op in ("Add", "Sub", "Mul", "Div", "Pow"):
            x, y = ins
            out = {"Add": torch.add, "Sub": torch.sub, "Mul": torch.mul, "Div": torch.div,
                   "Pow": torch.pow}[op](x, y)
        elif op == "Sqrt":
            out = torch.sqrt(ins[0])
        elif op == "Erf":
            out = torch.erf(ins[0])
        elif op == "Relu":
            out = torch.clamp(ins[0], min=0)
        elif op == "Sigmoid":
            out = 1 / (1 + torch.exp(-ins[0]))
        elif op == "HardSigmoid":
            out = torch.clamp(a.get("alpha", 0.2) * ins[0] + a.get("beta", 0.5), 0, 1)
        elif op == "HardSwish":
            out = ins[0] * torch.clamp(ins[0] / 6 + 0.5, 0, 1)
        elif op == "Concat":
            out = torch.cat(ins, dim=a["axis"])
        elif op == "Conv":
            out = _conv(ins[0], ins[1], ins[2] if len(ins) > 2 else None, a)
        elif op == "Gemm":
            x, w = ins[0], ins[1]
            if a.get("transA", 0):
                x = x.t()
            if a.get("transB", 0):
                w = w.t()
            out = a.get("alpha", 1.0) * (x @ w)
            if len(ins) > 2 and ins[2] is not None:
                out = out + a.get("beta", 1.0) * ins[2]
        elif op == "MatMul":
            out = torch.matmul(ins[0], ins[1])
        elif op == "GlobalAveragePool":
            out = ins[0].mean(dim=tuple(range(2, ins[0].dim())), keepdim=True)
        elif op == "ReduceMean":
            out = ins[0].mean(dim=tuple(a["axes"]), keepdim=bool(a.get("keepdims", 1)))
        elif op == "Reshape":
            out = _reshape(ins[0], ins[1].tolist(), a.get("allowzero", 0))
        elif op == "Resize":
            out = _resize(ins[0], ins[1], ins[2], ins[3] if len(ins) > 3 else None, a)
        elif op == "Slice":
            out = _slice(ins[0], ins[1].tolist(), ins[2].tolist(),
                         ins[3].tolist() if len(ins) > 3 else None,
                         ins[4].tolist() if len(ins) > 4 else None)
        elif op == "Softmax":
            x = ins[0]
            ax = a.get("axis", -1)
            e = torch.exp(x - x.amax(dim=ax, keepdim=True))
            out = e / e.sum(dim=ax, keepdim=True)
        elif op == "BatchNormalization":
            x, g, b, m, v = ins
            shp = (1, -1) + (1,) * (x.dim() - 2)
            out = (x - m.reshape(shp)) / torch.sqrt(v.reshape(shp) + a.get("epsilon", 1e-5)) \
                * g.reshape(shp) + b.reshape(shp)
        elif op == "LayerNormalization":
            x, g, b = ins[0], ins[1], ins[2] if len(ins) > 2 else None
            ax = a.get("axis", -1) % x.dim()
            dims = tuple(range(ax, x.dim()))
            mu = x.mean(dim=dims, keepdim=True)
            var = ((x - mu) ** 2).mean(dim=dims, keepdim=True)
            out = (x - mu) / torch.sqrt(var + a.get("epsilon", 1e-5)) * g
            if b is not None:
                out = out + b
        else:
            raise NotImplementedError(f"op {op} (node {node.name})")
        env[node.output[0]] = out
    return {o.name: env[o.name].numpy() for o in model.graph.output}
