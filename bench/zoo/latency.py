#!/usr/bin/python3
"""CPU latency of the zoo's network variants against the canonical export, in one run.

    bench/zoo/latency.py --vilrt build/bin/vilrt PLAN... [--rounds 7] [--iterations 20] [--threads 2]

The first PLAN is the canonical export. Rounds alternate: round r times the plans starting at
r mod N, so no plan always runs first or after the same neighbour. Each `vilrt bench` call (with
--fallback strict) gives the median of its timed runs; a plan's figure is the median over rounds,
with the range, and its ratio to the canonical plan's; beside it the median over rounds of each
call's fastest run and of its CPU time per inference (user + sys), which a loaded machine disturbs
less. The load average is printed before and after, since the figures are only comparable within
the run.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def bench(vilrt: str, plan: str, args):
    """(median ms, min ms, CPU ms per inference) of one `vilrt bench` call."""
    with tempfile.NamedTemporaryFile(suffix=".json") as f:
        cmd = [vilrt, "bench", plan, "--backend", "cpu", "--threads", str(args.threads), "--warmup", str(args.warmup),
               "--iterations", str(args.iterations), "--repeats", "1", "--no-peak", "--fallback", "strict",
               "--export-json", f.name]
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        if p.returncode != 0:
            sys.exit(f"{plan}: vilrt bench failed:\n{p.stdout}")
        d = json.load(open(f.name))
    cpu = d["cpu_ms_per_inference"]
    cpu_ms = cpu if isinstance(cpu, (int, float)) else sum(v for v in cpu.values() if isinstance(v, (int, float)))
    return statistics.median(d["samples_ms"]), min(d["samples_ms"]), cpu_ms


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--vilrt", required=True)
    ap.add_argument("plans", nargs="+")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--iterations", type=int, default=20)
    ap.add_argument("--warmup", type=int, default=5)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    print(f"load average before: {os.getloadavg()}", flush=True)
    t = {p: [] for p in args.plans}
    n = len(args.plans)
    for r in range(args.rounds):
        for i in range(n):
            p = args.plans[(r + i) % n]
            t[p].append(bench(args.vilrt, p, args))
        print(f"round {r + 1}/{args.rounds}: " + ", ".join(f"{os.path.basename(p)} {t[p][-1][0]:.1f}" for p in args.plans),
              flush=True)
    print(f"load average after: {os.getloadavg()}")
    def med(p, k):
        return statistics.median(x[k] for x in t[p])
    c = args.plans[0]
    print("| plan | median ms (range) | vs canonical | fastest-run ms | vs canonical | CPU ms / inference | vs canonical |")
    print("|---|---|---|---|---|---|---|")
    for p in args.plans:
        lo, hi = min(x[0] for x in t[p]), max(x[0] for x in t[p])
        cells = [f"{med(p, 0):.1f} ({lo:.1f}-{hi:.1f})", f"{100 * (med(p, 0) / med(c, 0) - 1):+.1f} %",
                 f"{med(p, 1):.1f}", f"{100 * (med(p, 1) / med(c, 1) - 1):+.1f} %",
                 f"{med(p, 2):.1f}", f"{100 * (med(p, 2) / med(c, 2) - 1):+.1f} %"]
        print(f"| {os.path.basename(p)} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
