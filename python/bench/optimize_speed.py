#!/usr/bin/env python3
"""optimize from Python against `armopt optimize` on the same problem: interleaved runs, medians of
the solve time each reports (summary solve_seconds: the whole optimize() call, no file I/O or
process start) and of the Python call's wall time.

    PYTHONPATH=build/release/python python3 python/bench/optimize_speed.py build/release/apps/armopt [runs]
"""
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import armopt

HERE = os.path.dirname(os.path.abspath(__file__))
PROBLEMS = [os.path.join(HERE, "..", "..", "examples", "problems", p) for p in ("min_torque.json", "swing_up.json")]


def main():
    cli, runs = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 5
    tmp = tempfile.TemporaryDirectory(prefix="armopt_bench_")  # removed when main returns
    out = os.path.join(tmp.name, "t.csv")
    for problem in PROBLEMS:
        py, py_wall, cxx, costs = [], [], [], set()
        for _ in range(runs):
            s = json.loads(subprocess.run([cli, "optimize", "--problem", problem, "--out", out, "--no-duals", "--json"],
                                          capture_output=True, text=True, check=True).stdout)
            cxx.append(s["solve_seconds"])
            t0 = time.perf_counter()
            r = armopt.optimize(problem)
            py_wall.append(time.perf_counter() - t0)
            py.append(r.solve_seconds)
            costs.update([s["cost"], r.cost])
        m_py, m_cxx = statistics.median(py), statistics.median(cxx)
        print(f"{os.path.basename(problem)}: C++ {m_cxx:.3f} s, Python {m_py:.3f} s (call {statistics.median(py_wall):.3f} s), "
              f"ratio {m_py / m_cxx:.3f} over {runs} interleaved runs; costs {sorted(costs)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
