"""Shared helpers for the Python tests (path setup, a cached seeded model)."""

import functools
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
MODEL_DIR = os.path.join(REPO, "models", "python")
if MODEL_DIR not in sys.path:
    sys.path.insert(0, MODEL_DIR)

import torch  # noqa: E402

torch.set_num_threads(max(1, min(4, os.cpu_count() or 1)))

import litevilnet as L  # noqa: E402

TEST_H, TEST_W = 96, 320


@functools.lru_cache(maxsize=None)
def seeded_model(seed: int = L.DEFAULT_SEED) -> "L.LiteViLNet":
    """One shared eval-mode model per seed; tests must not modify it."""
    return L.build_model(seed=seed)


def trace_macs(model, height: int, width: int):
    """Independent MAC count from the traced aten graph, fvcore's per-op rules.

    Cross-checks litevilnet.count_macs (forward hooks). aten::mean (Coordinate
    Attention's directional means) is counted as input numel, like the
    adaptive_avg_pool2d of the official CA layout.
    """
    import math
    x = torch.zeros(1, 3, height, width)
    model.eval()
    with torch.no_grad():
        graph, _ = torch.jit._get_trace_graph(model, (x, x))

    def shape(v):
        t = v.type()
        return t.sizes() if hasattr(t, "sizes") and t.sizes() is not None else None

    def numel(v):
        return math.prod(shape(v))

    out = {"conv": 0, "linear": 0, "matmul": 0, "bn": 0, "layernorm": 0, "upsample": 0, "pool": 0}
    for n in graph.nodes():
        k = n.kind()
        ins = list(n.inputs())
        if k == "aten::_convolution":
            out["conv"] += math.prod(shape(ins[1])) * math.prod(shape(n.output())[2:]) * shape(ins[0])[0]
        elif k == "aten::linear":
            out["linear"] += numel(ins[0]) * shape(ins[1])[0]
        elif k == "aten::matmul":
            out["matmul"] += numel(ins[0]) * shape(ins[1])[-1]
        elif k == "aten::batch_norm":
            out["bn"] += numel(ins[0]) * (2 if shape(ins[1]) is not None else 1)
        elif k == "aten::layer_norm":
            out["layernorm"] += numel(ins[0]) * (5 if shape(ins[2]) is not None else 4)
        elif k == "aten::upsample_bilinear2d":
            out["upsample"] += 4 * numel(n.output())
        elif k in ("aten::adaptive_avg_pool2d", "aten::mean"):
            out["pool"] += numel(ins[0])
    out["conv_linear"] = out["conv"] + out["linear"]
    out["total"] = sum(v for kk, v in out.items() if kk != "conv_linear")
    return out
