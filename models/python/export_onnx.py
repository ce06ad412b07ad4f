#!/usr/bin/python3
"""Export LiteViLNet (models/python/litevilnet.py) to ONNX.

    /usr/bin/python3 models/python/export_onnx.py -o litevilnet.onnx \
        [--checkpoint trained.pth | --seed 0] [--height 384 --width 1248] \
        [--opset 13|17] [--keep-bn] [--write-io DIR [--io-taps]] [--save-checkpoint PATH]

Static shapes, batch 1, inputs `rgb` and `geo` (1x3xHxW float32), output `logits`
(1x1xHxW). By default the exporter folds constants and fuses every BatchNorm into
the preceding Conv (torch 1.13's eval-mode peephole). --keep-bn exports with
training=TrainingMode.PRESERVE on the eval-mode model, which skips that fusion and
keeps one BatchNormalization node per BatchNorm2d (do_constant_folding=False does
NOT keep them in torch 1.13: the fusion is not part of constant folding).
See docs/model.md for the op lists of each variant.
"""

from __future__ import annotations

import argparse
import collections
import io
import json
import os
import sys
import warnings
from typing import Dict, Optional

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import litevilnet as L  # noqa: E402

import onnx  # noqa: E402

INPUT_NAMES = ["rgb", "geo"]
OUTPUT_NAMES = ["logits"]
DEFAULT_OPSET = 17
DEFAULT_IO_SEED = 1234


def export(model: torch.nn.Module, path: Optional[str], height: int = 384, width: int = 1248,
           opset: int = DEFAULT_OPSET, keep_bn: bool = False) -> onnx.ModelProto:
    """Export `model` (put into eval mode) and return the checked ModelProto.

    When `path` is None nothing is written to disk.
    """
    if opset not in (13, 17):
        raise ValueError("opset must be 13 or 17")
    if height % 32 or width % 32:
        raise ValueError(f"height and width must be multiples of 32, got {height}x{width}")
    model.eval()
    x = torch.zeros(1, 3, height, width)
    kwargs = dict(
        input_names=INPUT_NAMES,
        output_names=OUTPUT_NAMES,
        opset_version=opset,
        do_constant_folding=True,
        export_params=True,
    )
    if keep_bn:
        kwargs["training"] = torch.onnx.TrainingMode.PRESERVE
    buf = io.BytesIO()
    with warnings.catch_warnings():
        # torch 1.13 warns about shape inference internals and about PRESERVE on an
        # eval-mode model; neither affects the graph.
        warnings.simplefilter("ignore")
        torch.onnx.export(model, (x, x), buf, **kwargs)
    proto = onnx.load_from_string(buf.getvalue())
    proto.producer_name = "vilrt models/python/export_onnx.py"
    proto.doc_string = (f"LiteViLNet {height}x{width} opset {opset} "
                        f"{'BatchNormalization kept' if keep_bn else 'BN folded into Conv'}")
    onnx.checker.check_model(proto)
    if path:
        d = os.path.dirname(os.path.abspath(path))
        os.makedirs(d, exist_ok=True)
        onnx.save(proto, path)
    return proto


def op_histogram(proto: onnx.ModelProto) -> "collections.OrderedDict[str, int]":
    c = collections.Counter(n.op_type for n in proto.graph.node)
    return collections.OrderedDict(sorted(c.items()))


def initializer_numel(proto: onnx.ModelProto) -> int:
    return sum(int(np.prod(t.dims)) for t in proto.graph.initializer)


def make_inputs(height: int, width: int, seed: int = DEFAULT_IO_SEED):
    """The fixed input pair: standard-normal rgb then geo from one seeded generator."""
    g = torch.Generator().manual_seed(int(seed))
    rgb = torch.randn(1, 3, height, width, generator=g)
    geo = torch.randn(1, 3, height, width, generator=g)
    return rgb, geo


def _write_f32(path: str, t: torch.Tensor) -> Dict:
    a = t.detach().cpu().contiguous().numpy().astype("<f4", copy=False)
    a.tofile(path)
    return {"file": os.path.basename(path), "shape": list(a.shape), "dtype": "float32"}


def write_io(model: torch.nn.Module, out_dir: str, height: int, width: int,
             seed: int = DEFAULT_IO_SEED, taps: bool = False, source: str = "") -> Dict:
    """Write rgb.f32, geo.f32, logits.f32 (raw little-endian float32, C-order NCHW)
    and io.json; with taps=True also every named intermediate under taps/."""
    os.makedirs(out_dir, exist_ok=True)
    model.eval()
    rgb, geo = make_inputs(height, width, seed)
    with torch.no_grad():
        feats = model.forward_features(rgb, geo)
    meta = {
        "format": "vilrt-io",
        "version": 1,
        "byte_order": "little",
        "layout": "NCHW, C-order",
        "input_seed": int(seed),
        "weights": source,
        "inputs": {
            "rgb": _write_f32(os.path.join(out_dir, "rgb.f32"), rgb),
            "geo": _write_f32(os.path.join(out_dir, "geo.f32"), geo),
        },
        "outputs": {"logits": _write_f32(os.path.join(out_dir, "logits.f32"), feats["logits"])},
    }
    if taps:
        tdir = os.path.join(out_dir, "taps")
        os.makedirs(tdir, exist_ok=True)
        meta["taps"] = {}
        for name, t in feats.items():
            if name == "logits":
                continue
            e = _write_f32(os.path.join(tdir, name + ".f32"), t)
            e["file"] = "taps/" + e["file"]
            meta["taps"][name] = e
    with open(os.path.join(out_dir, "io.json"), "w") as f:
        json.dump(meta, f, indent=2)
        f.write("\n")
    return meta


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Export LiteViLNet to ONNX")
    ap.add_argument("-o", "--output", default="litevilnet.onnx", help="ONNX file to write")
    ap.add_argument("--checkpoint", help="state_dict checkpoint (torch.save); seeded weights if absent")
    ap.add_argument("--seed", type=int, default=L.DEFAULT_SEED, help="seed of the weights (no checkpoint)")
    ap.add_argument("--height", type=int, default=384)
    ap.add_argument("--width", type=int, default=1248)
    ap.add_argument("--opset", type=int, choices=(13, 17), default=DEFAULT_OPSET)
    ap.add_argument("--keep-bn", action="store_true",
                    help="keep BatchNormalization nodes (default: folded into Conv)")
    ap.add_argument("--write-io", metavar="DIR",
                    help="write a seeded input pair and PyTorch's logits as raw float32 + io.json")
    ap.add_argument("--io-seed", type=int, default=DEFAULT_IO_SEED)
    ap.add_argument("--io-taps", action="store_true", help="with --write-io: also dump intermediates")
    ap.add_argument("--save-checkpoint", metavar="PATH", help="also write the model's state_dict")
    ap.add_argument("--no-onnx", action="store_true", help="skip the ONNX export itself")
    args = ap.parse_args(argv)

    model = L.build_model(args.checkpoint, args.seed)
    source = f"checkpoint {args.checkpoint}" if args.checkpoint else f"seed {args.seed}"
    counts = L.count_params(model)
    print(f"LiteViLNet ({source}): {counts['total']:,} parameters")

    if args.save_checkpoint:
        torch.save(model.state_dict(), args.save_checkpoint)
        print(f"wrote {args.save_checkpoint}")

    if not args.no_onnx:
        proto = export(model, args.output, args.height, args.width, args.opset, args.keep_bn)
        hist = op_histogram(proto)
        print(f"wrote {args.output}: opset {args.opset}, {args.height}x{args.width}, "
              f"{'BN kept' if args.keep_bn else 'BN folded'}; onnx.checker passed")
        print(f"{len(proto.graph.node)} nodes, {len(proto.graph.initializer)} initializers, "
              f"{initializer_numel(proto):,} initializer values")
        for op, n in hist.items():
            print(f"  {op:20s} {n}")

    if args.write_io:
        meta = write_io(model, args.write_io, args.height, args.width, args.io_seed,
                        args.io_taps, source)
        print(f"wrote {args.write_io}/io.json (+ {len(meta['inputs']) + len(meta['outputs'])} "
              f"tensors{', ' + str(len(meta['taps'])) + ' taps' if args.io_taps else ''})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
