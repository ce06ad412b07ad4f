#!/usr/bin/python3
"""Writes DIR/logits_f64.bin: LiteViLNet's logits computed by PyTorch in float64 for the inputs that
export_onnx.py --write-io left in DIR (rgb.f32, geo.f32). Used by the full-resolution ONNX test:
at 384x1248 PyTorch's own float32 output is ~1.4e-6 x max|logit| (mean) away from float64, more
than the 1e-6 bound, so the bound is checked against float64 PyTorch.

    /usr/bin/python3 tests/onnx/pytorch_logits_f64.py DIR HEIGHT WIDTH [--checkpoint PATH | --seed N]
"""
import argparse
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models", "python"))
import litevilnet as L  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dir")
    ap.add_argument("height", type=int)
    ap.add_argument("width", type=int)
    ap.add_argument("--checkpoint")
    ap.add_argument("--seed", type=int, default=L.DEFAULT_SEED)
    a = ap.parse_args()
    m = L.build_model(a.checkpoint, a.seed).eval().double()
    shape = (1, 3, a.height, a.width)
    rgb = torch.from_numpy(np.fromfile(os.path.join(a.dir, "rgb.f32"), "<f4").reshape(shape)).double()
    geo = torch.from_numpy(np.fromfile(os.path.join(a.dir, "geo.f32"), "<f4").reshape(shape)).double()
    with torch.no_grad():
        out = m.forward_features(rgb, geo)["logits"]
    out.numpy().astype("<f8").tofile(os.path.join(a.dir, "logits_f64.bin"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
