"""Prints the same-run comparison: latencies, ratios against vilrt FP32, max abs output difference
and road-decision agreement (logit > 0) against PyTorch. Reads the JSON lines and outputs written by
run.sh. usage: /usr/bin/python3 compare.py WORK_DIR"""
import json
import os
import sys

import numpy as np

work = sys.argv[1]
rows = []
for line in open(os.path.join(work, "results.jsonl")):
    rows.append(json.loads(line))
ref_path = os.path.join(work, "out_torch", "logits.f32")
ref = np.fromfile(ref_path, dtype="<f4") if os.path.exists(ref_path) else None

by_name = {}
for r in rows:
    by_name.setdefault(r["name"], []).append(r)


def med(v):
    return float(np.median(v)) if v else float("nan")


summary = []
for name, rs in by_name.items():
    lat = [r["latency_ms"]["median"] for r in rs]
    fps = [r["fps_mean"] for r in rs]
    cpu = [r.get("cpu_ms_per_inference", {}).get("user", float("nan")) for r in rs]
    out = os.path.join(work, "out_" + name, "logits.f32")
    diff = agree = float("nan")
    if ref is not None and os.path.exists(out):
        y = np.fromfile(out, dtype="<f4")
        diff = float(np.max(np.abs(y - ref)))
        agree = float(np.mean((y > 0) == (ref > 0)) * 100)
    summary.append((name, med(lat), min(lat), max(lat), med(fps), med(cpu), diff, agree, len(rs)))

base = {s[0]: s for s in summary}
print(f"{'engine':<16} {'median ms':>10} {'(range over rounds)':>22} {'FPS':>7} {'user ms':>9} {'x vs ORT':>9} {'x vs torch':>10} {'max|d| vs torch':>16} {'road agree %':>13}")
for s in summary:
    name, lat, lo, hi, fps, cpu, diff, agree, n = s
    vs_ort = base["ort"][1] / lat if "ort" in base else float("nan")
    vs_torch = base["torch"][1] / lat if "torch" in base else float("nan")
    print(f"{name:<16} {lat:>10.1f} {f'[{lo:.1f}, {hi:.1f}] n={n}':>22} {fps:>7.2f} {cpu:>9.1f} {vs_ort:>9.2f} {vs_torch:>10.2f} {diff:>16.2e} {agree:>13.3f}")
print("x = speed-up (baseline median latency / engine median latency), measured in this run; user ms = process CPU time per inference")
