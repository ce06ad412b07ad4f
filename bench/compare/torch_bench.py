"""PyTorch eager baseline: the reference LiteViLNet (models/python/litevilnet.py, the weights the
ONNX export was made from) on the same raw inputs and thread count; writes its outputs.

usage: /usr/bin/python3 torch_bench.py IO_DIR THREADS WARMUP ITERATIONS REPEATS OUT_DIR [--seed N] [--checkpoint P]
"""
import argparse
import json
import os
import resource
import sys
import time

import numpy as np
import torch

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "models", "python"))
from litevilnet import build_model  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    for a in ("io_dir", "threads", "warmup", "iterations", "repeats", "out_dir"):
        ap.add_argument(a)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--checkpoint", default=None)
    a = ap.parse_args()
    torch.set_num_threads(int(a.threads))
    io = json.load(open(os.path.join(a.io_dir, "io.json")))
    feeds = {}
    for name, d in io["inputs"].items():
        feeds[name] = torch.from_numpy(np.fromfile(os.path.join(a.io_dir, d["file"]), dtype="<f4").reshape(d["shape"]))
    model = build_model(checkpoint=a.checkpoint, seed=a.seed).eval()
    samples, fps = [], []
    r0 = resource.getrusage(resource.RUSAGE_SELF)
    with torch.no_grad():
        for _ in range(int(a.repeats)):
            for _ in range(int(a.warmup)):
                out = model(feeds["rgb"], feeds["geo"])
            total = 0.0
            for _ in range(int(a.iterations)):
                t0 = time.perf_counter()
                out = model(feeds["rgb"], feeds["geo"])
                ms = (time.perf_counter() - t0) * 1e3
                samples.append(ms)
                total += ms
            fps.append(int(a.iterations) * 1e3 / total)
    r1 = resource.getrusage(resource.RUSAGE_SELF)
    runs = int(a.repeats) * (int(a.iterations) + int(a.warmup))
    os.makedirs(a.out_dir, exist_ok=True)
    out.numpy().astype("<f4").tofile(os.path.join(a.out_dir, "logits.f32"))
    s = sorted(samples)
    q = lambda p: s[min(len(s) - 1, max(0, int(np.ceil(p * len(s))) - 1))]
    print(json.dumps({
        "engine": "pytorch " + torch.__version__ + " eager", "threads": int(a.threads),
        "fps_mean": float(np.mean(fps)), "fps_sd": float(np.std(fps, ddof=1)) if len(fps) > 1 else 0.0, "fps_per_repeat": fps,
        "latency_ms": {"min": s[0], "median": float(np.median(s)), "mean": float(np.mean(s)), "p90": q(0.9), "p99": q(0.99), "max": s[-1]},
        "cpu_ms_per_inference": {"user": (r1.ru_utime - r0.ru_utime) * 1e3 / runs, "sys": (r1.ru_stime - r0.ru_stime) * 1e3 / runs},
    }))


if __name__ == "__main__":
    main()
