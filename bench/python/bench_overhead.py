"""Python call overhead of vilrt.Context.run() over the C++ ExecutionContext::run().

    PYTHONPATH=build/python /usr/bin/python3 bench/python/bench_overhead.py PLAN --cpp build/bin/bench_python_run_cpp

Runs ITERATIONS (default 1,000) timed run() calls of each side on the same plan, CPU backend, same
thread count, inputs and outputs bound per call, and prints both medians and their difference.
The two sides alternate in ROUNDS blocks (default 10) so that a change of machine load hits both.
A fresh output array is allocated per Python call (what run() returns).

Two figures of overhead are printed:
- paired, same process: per call, run()'s wall time minus Context.last_run_ms (the time the C++
  ExecutionContext::run() took inside that very call), median over all calls. This is the binding's own
  cost: argument checks, array views, output allocation, GIL release and re-acquire.
- across processes: the Python median minus the median of the separate C++ program. It also contains
  whatever differs between the two processes (heap layout, cache and frequency state), so on a
  millisecond-scale model it is noisier than the paired figure.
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
        """Wall ms per call, and per call the wall ms minus the C++ run() ms of that call."""
        ms, over = [], []
        for _ in range(iterations):
            t0 = time.perf_counter()
            self.ctx.run(self.inputs)
            wall = (time.perf_counter() - t0) * 1e3
            ms.append(wall)
            over.append(wall - self.ctx.last_run_ms)
        return ms, over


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
    cpp_ms, py_ms, paired = [], [], []
    for _ in range(a.rounds):
        out = subprocess.run([a.cpp, a.plan, str(per), str(a.threads), "--all"], check=True, capture_output=True,
                             text=True).stdout
        cpp_ms += [float(v) for v in out.split("times_ms", 1)[1].split()]
        wall, over = side.times_ms(per)
        py_ms += wall
        paired += over
    cpp, py = statistics.median(cpp_ms), statistics.median(py_ms)
    print(f"plan {a.plan}: cpu, {a.threads} thread(s), median of {len(py_ms)} each, {a.rounds} alternating rounds")
    print(f"  C++ ExecutionContext::run  {cpp:9.4f} ms")
    print(f"  Python Context.run         {py:9.4f} ms")
    print(f"  overhead, paired in-process {statistics.median(paired):8.4f} ms  (median of run() wall - C++ run())")
    print(f"  overhead, across processes {py - cpp:9.4f} ms")


if __name__ == "__main__":
    main()
