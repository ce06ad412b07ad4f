#!/usr/bin/python3
"""The equivalence zoo against vilrt: every export compiles into the canonical form's kernels and
its plan matches PyTorch.

    check_zoo.py --vilrt BIN --zoo DIR --backend cpu|vulkan [--kind block|network] [--table FILE]

DIR holds export_zoo.py's exports (manifest.json). For each export: `vilrt compile --verbose`
(with --backend), then `vilrt run PLAN --backend B --fallback strict` on the exported inputs.
Checks, each a failure with the export named:
  - accuracy: FP32 max|out - PyTorch| <= 1e-4 * max|PyTorch out| (the issue's target);
  - no kernel on a fallback (--fallback strict refuses the plan otherwise; the run log is checked too);
  - block variants: the same plan kernel histogram (kind -> count, as `vilrt compile --verbose`
    lists it) as the family's canonical form in the same opset / BN configuration;
  - whole networks: the canonical export's kernel count +-2 at the same size and configuration.
Prints (and with --table writes) the table: export, kernels, kinds, fallbacks, max|d|, max|ref|.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from typing import Dict, List, Tuple

import numpy as np

REL_TOL = 1e-4
NETWORK_KERNEL_SLACK = 2
FP16_SIGN_AGREEMENT = 0.999  # FP16 plan: the same road decision (logit > 0) on >= 99.9 % of pixels


def run(cmd: List[str]) -> Tuple[int, str]:
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return p.returncode, p.stdout


def kernel_histogram(log: str) -> Dict[str, int]:
    m = re.search(r"^kernels:\s+(.*)$", log, re.M)
    if not m:
        raise ValueError("no 'kernels:' line in the compile log")
    toks = m.group(1).split()
    return {toks[i]: int(toks[i + 1]) for i in range(0, len(toks) - 1, 2)}


def config_key(e: Dict) -> Tuple:
    # a variant torch.onnx exports only from a higher opset (Einsum) is compared with the canonical
    # form at the configuration it stands for
    return (e["family"], e.get("compare_opset", e["opset"]), e["keep_bn"], e.get("height"), e.get("width"))


def fp16_agreement(args, e: Dict, d: str, work: str, inputs: str, ref: np.ndarray):
    """The share of outputs whose sign (logit > 0) the FP16 plan gives as PyTorch does, or the
    failure as a string."""
    plan = os.path.join(work, e["name"] + ".fp16.plan")
    rc, log = run([args.vilrt, "compile", os.path.join(d, "model.onnx"), "-o", plan, "--backend", args.backend,
                   "--precision", "fp16"])
    if rc != 0:
        return "compile failed: " + (log.strip().splitlines()[-1] if log.strip() else str(rc))
    out_dir = os.path.join(work, e["name"] + ".fp16.out")
    rc, rlog = run([args.vilrt, "run", plan, "--backend", args.backend, "--fallback", "strict",
                    "--threads", str(args.threads), "--load-inputs", inputs, "--dump-outputs", out_dir])
    if rc != 0:
        return "run failed: " + (rlog.strip().splitlines()[-1] if rlog.strip() else str(rc))
    got = np.fromfile(os.path.join(out_dir, "out.f32"), dtype="<f4")
    if got.size != ref.size:
        return f"output has {got.size} values, PyTorch {ref.size}"
    return float(np.mean((got > 0) == (ref > 0)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--vilrt", required=True)
    ap.add_argument("--zoo", required=True)
    ap.add_argument("--backend", choices=("cpu", "vulkan"), default="cpu")
    ap.add_argument("--kind", choices=("block", "network"), default=None)
    ap.add_argument("--table", help="also write the result table (markdown) here")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--fp16", action="store_true",
                    help="also compile each export with --precision fp16 and check the sign agreement")
    args = ap.parse_args(argv)

    with open(os.path.join(args.zoo, "manifest.json")) as f:
        manifest = [e for e in json.load(f) if args.kind is None or e["kind"] == args.kind]
    if not manifest:
        print(f"FAIL: no exports of kind {args.kind} in {args.zoo}")
        return 1
    work = os.path.join(args.zoo, f"check.{args.backend}")
    os.makedirs(work, exist_ok=True)
    failures: List[str] = []
    rows = []
    hist: Dict[str, Dict[str, int]] = {}
    # canonical forms first, so each variant has its reference histogram
    for e in sorted(manifest, key=lambda e: not e["canonical"]):
        name, d = e["name"], os.path.join(args.zoo, e["name"])
        plan = os.path.join(work, name + ".plan")
        rc, log = run([args.vilrt, "compile", os.path.join(d, "model.onnx"), "-o", plan, "--backend", args.backend, "--verbose"])
        with open(os.path.join(work, name + ".compile.log"), "w") as f:
            f.write(log)
        if rc != 0:
            failures.append(f"{name}: compile failed: {log.strip().splitlines()[-1] if log.strip() else rc}")
            rows.append((name, "-", "compile failed", "-", "-", "-"))
            continue
        if args.backend == "vulkan" and not hist:
            rc, ilog = run([args.vilrt, "inspect", plan, "--backend", "vulkan"])
            if re.search(r"vulkan: (unavailable|not in this build)", ilog):
                print(f"SKIP: no Vulkan device: {ilog.strip().splitlines()[-1]}")
                return 77
        h = kernel_histogram(log)
        hist[name] = h
        out_dir = os.path.join(work, name + ".out")
        inputs = ",".join(f"{n}:{os.path.join(d, n + '.f32')}" for n in e["inputs"])
        rc, rlog = run([args.vilrt, "run", plan, "--backend", args.backend, "--fallback", "strict",
                        "--threads", str(args.threads), "--load-inputs", inputs, "--dump-outputs", out_dir])
        with open(os.path.join(work, name + ".run.log"), "w") as f:
            f.write(rlog)
        kinds = " ".join(f"{k}:{v}" for k, v in sorted(h.items()))
        nk = sum(h.values())
        if rc != 0:
            failures.append(f"{name}: run --backend {args.backend} --fallback strict failed: "
                            f"{rlog.strip().splitlines()[-1] if rlog.strip() else rc}")
            rows.append((name, nk, kinds, "refused", "-", "-"))
            continue
        m = re.search(r"(\d+) (?:kernels? )?on the (?:reference|CPU) fallback", rlog)
        fallbacks = int(m.group(1)) if m else 0
        ref = np.fromfile(os.path.join(d, "out.f32"), dtype="<f4")
        got = np.fromfile(os.path.join(out_dir, "out.f32"), dtype="<f4")
        if got.size != ref.size:
            failures.append(f"{name}: output has {got.size} values, PyTorch {ref.size}")
            continue
        if not np.all(np.isfinite(ref)):
            failures.append(f"{name}: PyTorch's own output is not finite (the export's weights?)")
            rows.append((name, nk, kinds, fallbacks, "-", "not finite"))
            continue
        if not np.all(np.isfinite(got)):
            failures.append(f"{name}: non-finite outputs")
        delta = float(np.max(np.abs(got.astype(np.float64) - ref)))
        scale = float(np.max(np.abs(ref)))
        rows.append((name, nk, kinds, fallbacks, f"{delta:.2e}", f"{scale:.3g}"))
        if not delta <= REL_TOL * scale:
            failures.append(f"{name}: max|d| {delta:.3e} > {REL_TOL:g} * max|ref| {scale:.3e}")
        if fallbacks:
            failures.append(f"{name}: {fallbacks} kernels on a fallback")
        if args.fp16:
            agree = fp16_agreement(args, e, d, work, inputs, ref)
            rows[-1] = rows[-1] + (agree if isinstance(agree, str) else f"{100 * agree:.3f} %",)
            if isinstance(agree, str):
                failures.append(f"{name}: fp16: {agree}")
            elif not agree >= FP16_SIGN_AGREEMENT:
                failures.append(f"{name}: fp16 sign agreement {100 * agree:.3f} % < {100 * FP16_SIGN_AGREEMENT:g} %")
        if not e["canonical"]:
            canon = [c for c in manifest if c["canonical"] and config_key(c) == config_key(e)]
            if not canon or canon[0]["name"] not in hist:
                failures.append(f"{name}: no compiled canonical export for its configuration")
                continue
            ch = hist[canon[0]["name"]]
            if e["kind"] == "block" and h != ch:
                failures.append(f"{name}: kernels {kinds} differ from canonical {canon[0]['name']}: "
                                + " ".join(f"{k}:{v}" for k, v in sorted(ch.items())))
            if e["kind"] == "network" and abs(nk - sum(ch.values())) > NETWORK_KERNEL_SLACK:
                failures.append(f"{name}: {nk} kernels, canonical {canon[0]['name']} {sum(ch.values())} (+-{NETWORK_KERNEL_SLACK})")
    head = f"| export ({args.backend}) | kernels | kinds | fallbacks | max abs diff | max abs ref |"
    if args.fp16:
        head += " fp16 sign agreement |"
    table = [head, "|---" * head.count(" | ") + "|---|"]
    table += [f"| {' | '.join(str(c) for c in r)} |" for r in sorted(rows, key=lambda r: r[0])]
    print("\n".join(table))
    if args.table:
        with open(args.table, "w") as f:
            f.write("\n".join(table) + "\n")
    for fl in failures:
        print("FAIL:", fl)
    print(f"{len(rows)} exports checked on {args.backend}, {len(failures)} failures")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
