"""Python call overhead of vilrt.Context.run() over the C++ ExecutionContext::run().

    PYTHONPATH=build/python /usr/bin/python3 bench/python/bench_overhead.py PLAN --cpp build/bin/bench_python_run_cpp

Runs ITERATIONS (default 1,000) timed run() calls of each side on the same plan, CPU backend, same
thread count, inputs and outputs bound per call, and prints both medians and their difference.
A fresh output array is allocated per Python call (what run() returns).
"""
import argparse
import statistics
import subprocess
import time

import numpy as np

import vilrt


def python_median_ms(plan, iterations, threads):
    e = vilrt.Engine(plan, backend="cpu", threads=threads)
    ctx = e.create_context()
    rng = np.random.default_rng(1)
    inputs = {i.name: rng.uniform(-1, 1, size=i.shape).astype(np.float32) for i in e.inputs}
    for _ in range(min(iterations, 20)):
        ctx.run(inputs)
    ms = []
    for _ in range(iterations):
        t0 = time.perf_counter()
        ctx.run(inputs)
        ms.append((time.perf_counter() - t0) * 1e3)
    return statistics.median(ms)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan")
    ap.add_argument("--cpp", required=True, help="build/bin/bench_python_run_cpp")
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    out = subprocess.run([a.cpp, a.plan, str(a.iterations), str(a.threads)], check=True, capture_output=True,
                         text=True).stdout
    cpp = float(out.split()[2])
    py = python_median_ms(a.plan, a.iterations, a.threads)
    print(f"plan {a.plan}: cpu, {a.threads} thread(s), median of {a.iterations}")
    print(f"  C++ ExecutionContext::run  {cpp:9.4f} ms")
    print(f"  Python Context.run         {py:9.4f} ms")
    print(f"  overhead                   {py - cpp:9.4f} ms")


if __name__ == "__main__":
    main()
