#!/usr/bin/python3
"""Dump LiteViLNet's state_dict for C++ (format "vilrt-weights" v1, see docs/model.md).

    /usr/bin/python3 models/python/export_weights.py -o litevilnet.weights.bin \
        [--checkpoint trained.pth | --seed 0]

writes two files:
  litevilnet.weights.bin   every tensor as raw little-endian float32 (C order),
                           each starting at a multiple of 64 bytes, zero padding between
  litevilnet.weights.json  the index: {"tensors": {name: {"offset", "shape", "numel"}}, ...}
                           plus per-module hyper-parameters (stride, padding, groups, eps ...)

Every state_dict entry is included (parameters, BatchNorm running_mean/running_var,
the auxiliary heads) except the int64 `num_batches_tracked` counters, which
inference never reads.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import sys
from collections import OrderedDict
from typing import Dict, Optional, Tuple

import numpy as np
import torch
import torch.nn as nn

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import litevilnet as L  # noqa: E402

FORMAT = "vilrt-weights"
VERSION = 1
ALIGNMENT = 64


def module_meta(model: nn.Module) -> "OrderedDict[str, Dict]":
    """Hyper-parameters of every module that owns tensors in the dump."""
    meta: "OrderedDict[str, Dict]" = OrderedDict()
    for name, m in model.named_modules():
        if isinstance(m, (nn.Conv1d, nn.Conv2d)):
            meta[name] = {
                "type": type(m).__name__,
                "in_channels": m.in_channels, "out_channels": m.out_channels,
                "kernel_size": list(m.kernel_size), "stride": list(m.stride),
                "padding": list(m.padding), "dilation": list(m.dilation),
                "groups": m.groups, "bias": m.bias is not None,
            }
        elif isinstance(m, nn.Linear):
            meta[name] = {"type": "Linear", "in_features": m.in_features,
                          "out_features": m.out_features, "bias": m.bias is not None}
        elif isinstance(m, nn.BatchNorm2d):
            meta[name] = {"type": "BatchNorm2d", "num_features": m.num_features,
                          "eps": m.eps, "affine": m.affine}
        elif isinstance(m, nn.LayerNorm):
            meta[name] = {"type": "LayerNorm", "normalized_shape": list(m.normalized_shape),
                          "eps": m.eps, "elementwise_affine": m.elementwise_affine}
    return meta


def dump(model: nn.Module, bin_path: str, json_path: Optional[str] = None,
         source: str = "") -> Tuple[str, Dict]:
    """Write the blob and its index; returns (json_path, index)."""
    if json_path is None:
        root, ext = os.path.splitext(bin_path)
        json_path = (root if ext == ".bin" else bin_path) + ".json"
    tensors: "OrderedDict[str, Dict]" = OrderedDict()
    sha = hashlib.sha256()
    offset = 0
    with open(bin_path, "wb") as f:
        for name, t in model.state_dict().items():
            if name.endswith("num_batches_tracked"):
                continue
            a = t.detach().cpu().contiguous().numpy().astype("<f4")
            pad = (-offset) % ALIGNMENT
            if pad:
                f.write(b"\0" * pad)
                sha.update(b"\0" * pad)
                offset += pad
            raw = a.tobytes(order="C")
            f.write(raw)
            sha.update(raw)
            tensors[name] = {"offset": offset, "shape": list(a.shape), "numel": int(a.size)}
            offset += len(raw)
    index = OrderedDict([
        ("format", FORMAT),
        ("version", VERSION),
        ("model", "LiteViLNet"),
        ("source", source),
        ("blob", os.path.basename(bin_path)),
        ("dtype", "float32"),
        ("byte_order", "little"),
        ("alignment", ALIGNMENT),
        ("total_bytes", offset),
        ("sha256", sha.hexdigest()),
        ("count", len(tensors)),
        ("tensors", tensors),
        ("modules", module_meta(model)),
    ])
    with open(json_path, "w") as f:
        f.write(_to_json(index))
    return json_path, index


def _to_json(index: Dict) -> str:
    """Pretty JSON with one line per tensor / module entry."""
    lines = ["{"]
    items = list(index.items())
    for i, (k, v) in enumerate(items):
        comma = "," if i + 1 < len(items) else ""
        if k in ("tensors", "modules"):
            lines.append(f"  {json.dumps(k)}: {{")
            sub = list(v.items())
            for j, (name, e) in enumerate(sub):
                c = "," if j + 1 < len(sub) else ""
                lines.append(f"    {json.dumps(name)}: {json.dumps(e)}{c}")
            lines.append("  }" + comma)
        else:
            lines.append(f"  {json.dumps(k)}: {json.dumps(v)}{comma}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def load(json_path: str) -> "OrderedDict[str, np.ndarray]":
    """Read a dump back (the reference reader; C++ does the same with offset/shape)."""
    with open(json_path) as f:
        index = json.load(f)
    assert index["format"] == FORMAT and index["version"] == VERSION
    blob = np.fromfile(os.path.join(os.path.dirname(os.path.abspath(json_path)), index["blob"]),
                       dtype=np.uint8)
    out: "OrderedDict[str, np.ndarray]" = OrderedDict()
    for name, e in index["tensors"].items():
        n = e["numel"]
        out[name] = blob[e["offset"]:e["offset"] + 4 * n].view("<f4").reshape(e["shape"])
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Dump LiteViLNet weights for C++")
    ap.add_argument("-o", "--output", default="litevilnet.weights.bin", help="blob to write")
    ap.add_argument("--index", help="index JSON (default: output with .json instead of .bin)")
    ap.add_argument("--checkpoint", help="state_dict checkpoint; seeded weights if absent")
    ap.add_argument("--seed", type=int, default=L.DEFAULT_SEED)
    args = ap.parse_args(argv)
    model = L.build_model(args.checkpoint, args.seed)
    source = f"checkpoint {args.checkpoint}" if args.checkpoint else f"seed {args.seed}"
    json_path, index = dump(model, args.output, args.index, source)
    print(f"wrote {args.output} ({index['total_bytes']:,} bytes, {index['count']} tensors) "
          f"and {json_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
