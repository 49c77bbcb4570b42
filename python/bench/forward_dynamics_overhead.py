#!/usr/bin/env python3
"""Per-call overhead of armopt.forward_dynamics from a Python loop, against the C++ time.

Times (wall and process CPU) a loop of 10,000 calls on the default arm over 1024 varying states (as BM_ForwardReduced
does in bench/), the median of 15 repetitions, and with the path of armopt_bench (built with the
C++ libraries) also runs BM_ForwardReduced and prints the difference: the cost of the binding
(argument checks, NumPy result) per call.

    PYTHONPATH=build/release/python python3 python/bench/forward_dynamics_overhead.py [build/release/bench/armopt_bench]
"""
import json
import statistics
import subprocess
import sys
import time

import numpy as np

import armopt

CALLS, REPEATS = 10_000, 15


def python_ns_per_call():
    model = armopt.Model.default_arm()
    rng = np.random.default_rng(0)
    states = [(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3), rng.uniform(-5, 5, 3)) for _ in range(1024)]
    args = [states[i % 1024] for i in range(CALLS)]
    fd = armopt.forward_dynamics
    times, cpu = [], []
    for _ in range(REPEATS):
        t0, c0 = time.perf_counter_ns(), time.process_time_ns()
        for q, qd, u in args:
            fd(model, q, qd, u)
        times.append((time.perf_counter_ns() - t0) / CALLS)
        cpu.append((time.process_time_ns() - c0) / CALLS)
    loop = []
    for _ in range(REPEATS):  # the bare loop with a trivial call, for reference
        t0 = time.perf_counter_ns()
        for q, qd, u in args:
            len(q)
        loop.append((time.perf_counter_ns() - t0) / CALLS)
    return statistics.median(times), statistics.median(cpu), statistics.median(loop)


def cxx_ns_per_call(bench):
    r = subprocess.run([bench, "--benchmark_filter=BM_ForwardReduced$", "--benchmark_repetitions=5",
                        "--benchmark_report_aggregates_only=true", "--benchmark_format=json"],
                       capture_output=True, text=True, check=True)
    for b in json.loads(r.stdout)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"ns": 1, "us": 1e3, "ms": 1e6}[b["time_unit"]]
            return b["real_time"] * scale, b["cpu_time"] * scale
    raise RuntimeError("no median in armopt_bench's output")


def main():
    py, py_cpu, loop = python_ns_per_call()
    print(f"Python: {py:.0f} ns per forward_dynamics call, {py_cpu:.0f} ns of CPU (median of {REPEATS} loops of "
          f"{CALLS}); the loop itself with a trivial call: {loop:.0f} ns")
    if len(sys.argv) > 1:
        cxx, cxx_cpu = cxx_ns_per_call(sys.argv[1])
        print(f"C++ (BM_ForwardReduced): {cxx:.0f} ns per call, {cxx_cpu:.0f} ns of CPU")
        print(f"overhead of the binding: {py - cxx:.0f} ns per call (wall), {py_cpu - cxx_cpu:.0f} ns (CPU); "
              "on a shared machine the CPU figure is the steadier one")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
