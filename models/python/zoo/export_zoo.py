#!/usr/bin/python3
"""Export the equivalence zoo to ONNX, with seeded inputs and PyTorch's outputs.

    /usr/bin/python3 models/python/zoo/export_zoo.py --out DIR [--blocks] [--networks]
        [--height 96 --width 320] [--channels 20] [--only FAMILY[,FAMILY]]

Writes DIR/<name>/model.onnx, <input>.f32 per input, out.f32 (PyTorch's output, raw little-endian
float32) and DIR/manifest.json listing every export (name, kind, family, variant, opset, BN mode,
inputs, output shape). --configs overrides the opset / BN matrix. Blocks are exported at opset 11 with BatchNormalization kept and at opset 17
with BN folded; whole networks at opset 13 with BN kept and at opset 17 folded.
"""

from __future__ import annotations

import argparse
import io
import json
import os
import sys
import warnings
from typing import Dict, List, Sequence

import torch

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.dirname(HERE))

import blocks as B  # noqa: E402
import networks as N  # noqa: E402
import litevilnet as L  # noqa: E402
import onnx  # noqa: E402

BLOCK_CONFIGS = ((11, True), (17, False))
NETWORK_CONFIGS = ((13, True), (17, False))
INPUT_SEED = 1234


def export_one(model: torch.nn.Module, inputs: Sequence[torch.Tensor], names: List[str], out_dir: str,
               opset: int, keep_bn: bool, fuse_transposes: bool = False) -> Dict:
    os.makedirs(out_dir, exist_ok=True)
    model.eval()
    kwargs = dict(input_names=names, output_names=["out"], opset_version=opset,
                  do_constant_folding=True, export_params=True)
    if keep_bn:
        kwargs["training"] = torch.onnx.TrainingMode.PRESERVE
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(model, tuple(inputs), buf, **kwargs)
    proto = onnx.load_from_string(buf.getvalue())
    if fuse_transposes:
        fuse_transpose_into_gemm(proto)
    onnx.checker.check_model(proto)
    onnx.save(proto, os.path.join(out_dir, "model.onnx"))
    with torch.no_grad():
        out = model(*inputs)
    for n, t in zip(names, inputs):
        t.contiguous().numpy().astype("<f4").tofile(os.path.join(out_dir, f"{n}.f32"))
    out.contiguous().numpy().astype("<f4").tofile(os.path.join(out_dir, "out.f32"))
    bn_nodes = sum(1 for n in proto.graph.node if n.op_type == "BatchNormalization")
    if keep_bn and any(isinstance(m, torch.nn.BatchNorm2d) for m in model.modules()) and bn_nodes == 0:
        raise RuntimeError(f"{out_dir}: BN was to be kept but the export has none")
    return {"inputs": names, "output_shape": list(out.shape), "onnx_nodes": len(proto.graph.node),
            "bn_nodes": bn_nodes, "max_abs_out": float(out.abs().max())}


def fuse_transpose_into_gemm(proto) -> int:
    """Folds a 2-D Transpose feeding a Gemm's A or B into transA / transB, as onnxoptimizer's
    fuse_transpose_into_gemm pass does (not a Debian package, so written out here). Returns the
    number folded."""
    g = proto.graph
    producer = {o: n for n in g.node for o in n.output}
    readers: Dict[str, int] = {}
    for n in g.node:
        for i in n.input:
            readers[i] = readers.get(i, 0) + 1
    graph_outputs = {o.name for o in g.output}
    folded, dead = 0, []
    for n in g.node:
        if n.op_type != "Gemm":
            continue
        for k, attr in ((0, "transA"), (1, "transB")):
            t = producer.get(n.input[k])
            if t is None or t.op_type != "Transpose" or readers[t.output[0]] != 1 or t.output[0] in graph_outputs:
                continue
            perm = [list(a.ints) for a in t.attribute if a.name == "perm"]
            if perm and perm[0] != [1, 0]:
                continue
            old = [a for a in n.attribute if a.name == attr]
            flag = old[0].i if old else 0
            if old:
                n.attribute.remove(old[0])
            n.attribute.append(onnx.helper.make_attribute(attr, 1 - flag))
            n.input[k] = t.input[0]
            dead.append(t)
            folded += 1
    for t in dead:
        g.node.remove(t)
    return folded


def seeded_inputs(shapes: Sequence[Sequence[int]], seed: int) -> List[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(*s, generator=g) for s in shapes]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description="Export the vilrt equivalence zoo")
    ap.add_argument("--out", required=True)
    ap.add_argument("--blocks", action="store_true")
    ap.add_argument("--networks", action="store_true")
    ap.add_argument("--height", type=int, default=96)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--channels", type=int, default=20, help="block width d (ECA k = 3 for 20)")
    ap.add_argument("--configs", default="",
                    help="comma-separated OPSET[bn] overriding the defaults, e.g. 11bn,17")
    ap.add_argument("--only", default="", help="comma-separated families / network variants")
    args = ap.parse_args(argv)
    only = set(filter(None, args.only.split(",")))
    configs = [(int(c.rstrip("bn")), c.endswith("bn")) for c in filter(None, args.configs.split(","))]
    if any(not 11 <= o <= 17 for o, _ in configs):
        ap.error("--configs: opsets 11..17")
    os.makedirs(args.out, exist_ok=True)
    torch.set_num_threads(max(1, min(4, os.cpu_count() or 1)))
    manifest = []
    if args.blocks:
        d, h, w = args.channels, args.height, args.width
        for fam, (names, variants) in B.FAMILIES.items():
            if only and fam not in only:
                continue
            for vi, var in enumerate(variants):
                for cfg_opset, keep_bn in (configs or BLOCK_CONFIGS):
                    m = B.init_block(B.make(fam, var, d), seed=100 + vi)
                    # a form torch.onnx cannot write at this opset (Einsum: 12) is exported at its
                    # lowest and compared with the canonical form at the configuration asked for
                    opset = max(cfg_opset, getattr(m, "MIN_OPSET", cfg_opset))
                    name = f"{fam}.{var}.op{opset}{'.bn' if keep_bn else ''}"
                    ins = seeded_inputs([(1, d, h, w)] * len(names), INPUT_SEED)
                    fuse = getattr(m, "FUSE_TRANSPOSE_INTO_GEMM", False)
                    e = export_one(m, ins, names, os.path.join(args.out, name), opset, keep_bn, fuse)
                    e.update(name=name, kind="block", family=fam, variant=var, opset=opset, keep_bn=keep_bn,
                             compare_opset=cfg_opset,
                             canonical=(vi == 0), height=h, width=w, params=sum(p.numel() for p in m.parameters()))
                    manifest.append(e)
                    print(f"{name}: {e['onnx_nodes']} ONNX nodes, out {e['output_shape']}", flush=True)
    if args.networks:
        h, w = args.height, args.width
        for var, ctor in N.VARIANTS.items():
            if only and var not in only:
                continue
            for opset, keep_bn in (configs or NETWORK_CONFIGS):
                name = f"net.{var}.{h}x{w}.op{opset}{'.bn' if keep_bn else ''}"
                m = ctor()
                params = sum(p.numel() for p in m.parameters())
                if params != L.EXPECTED_PARAMS["total"]:
                    raise RuntimeError(f"network variant {var}: {params} parameters, expected {L.EXPECTED_PARAMS['total']}")
                ins = seeded_inputs([(1, 3, h, w)] * 2, INPUT_SEED)
                e = export_one(m, ins, ["rgb", "geo"], os.path.join(args.out, name), opset, keep_bn)
                e.update(name=name, kind="network", family="network", variant=var, opset=opset, keep_bn=keep_bn,
                         canonical=(var == "canonical"), height=h, width=w, params=params)
                manifest.append(e)
                print(f"{name}: {e['onnx_nodes']} ONNX nodes, {params:,} parameters", flush=True)
    path = os.path.join(args.out, "manifest.json")
    with open(path, "w") as f:
        json.dump(manifest, f, indent=1)
        f.write("\n")
    print(f"wrote {path}: {len(manifest)} exports")
    return 0


if __name__ == "__main__":
    sys.exit(main())
