"""Python call overhead of vilrt.Context.run() over the C++ ExecutionContext::run().

    PYTHONPATH=build/python /usr/bin/python3 bench/python/bench_overhead.py PLAN --cpp build/bin/bench_python_run_cpp

Runs ITERATIONS (default 1,000) timed run() calls of each side on the same plan, CPU backend, same
thread count, inputs and outputs bound per call, and prints both medians and their difference.
The two sides alternate in ROUNDS blocks (default 10) so that a change of machine load hits both.
A fresh output array is allocated per Python call (what run() returns).
"""
import argparse
import statistics
import subprocess
import time

import numpy as np

import vilrt


class PythonSide:
    def __init__(self, plan, threads):
        self.engine = vilrt.Engine(plan, backend="cpu", threads=threads)
        self.ctx = self.engine.create_context()
        rng = np.random.default_rng(1)
        self.inputs = {i.name: rng.uniform(-1, 1, size=i.shape).astype(np.float32) for i in self.engine.inputs}
        for _ in range(20):
            self.ctx.run(self.inputs)

    def times_ms(self, iterations):
        ms = []
        for _ in range(iterations):
            t0 = time.perf_counter()
            self.ctx.run(self.inputs)
            ms.append((time.perf_counter() - t0) * 1e3)
        return ms


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("plan")
    ap.add_argument("--cpp", required=True, help="build/bin/bench_python_run_cpp")
    ap.add_argument("--iterations", type=int, default=1000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=10)
    a = ap.parse_args()
    side = PythonSide(a.plan, a.threads)
    per = max(1, a.iterations // a.rounds)
    cpp_ms, py_ms = [], []
    for _ in range(a.rounds):
        out = subprocess.run([a.cpp, a.plan, str(per), str(a.threads), "--all"], check=True, capture_output=True,
                             text=True).stdout
        cpp_ms += [float(v) for v in out.split("times_ms", 1)[1].split()]
        py_ms += side.times_ms(per)
    cpp, py = statistics.median(cpp_ms), statistics.median(py_ms)
    print(f"plan {a.plan}: cpu, {a.threads} thread(s), median of {len(py_ms)} each, {a.rounds} alternating rounds")
    print(f"  C++ ExecutionContext::run  {cpp:9.4f} ms")
    print(f"  Python Context.run         {py:9.4f} ms")
    print(f"  overhead                   {py - cpp:9.4f} ms")


if __name__ == "__main__":
    main()
