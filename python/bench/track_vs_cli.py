#!/usr/bin/env python3
"""track_trajectory (control::track) against `armopt track` on the same problem and trajectory:
the largest relative difference over every number of the summary JSON (wall times excepted),
whether the logs are the same bytes, and median wall times (the command line's include its
process start and file writes).

    PYTHONPATH=build/release/python python3 python/bench/track_vs_cli.py build/release/apps/armopt [runs]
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
SRC = os.path.join(HERE, "..", "..")
CASES = {
    "tvlqr": ([], {}),
    "pd, noise": (["--controller", "pd", "--noise-q", "1e-3", "--seed", "2"], dict(controller="pd", sigma_q=1e-3, seed=2)),
    "tvlqr, 20 Monte Carlo plants": (["--monte-carlo", "20", "--threads", "2"], dict(monte_carlo=20, threads=2)),
}


def numbers(a, b):
    """(relative difference) of every number in summary a against b, wall times skipped."""
    if isinstance(a, dict):
        for k in a:
            if "seconds" not in k:
                yield from numbers(a[k], b[k])
    elif isinstance(a, list):
        for x, y in zip(a, b):
            yield from numbers(x, y)
    elif isinstance(a, (int, float)) and not isinstance(a, bool):
        yield 0.0 if a == b else abs(a - b) / max(abs(b), 1e-300)


def main():
    cli, runs = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 3
    tmp = tempfile.TemporaryDirectory(prefix="armopt_bench_")  # removed when main returns
    d = tmp.name
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        problem = json.load(f)
    # a short rest-to-rest problem (2 s, 20 intervals), as python/tests/test_track.py
    problem["model"] = os.path.abspath(os.path.join(SRC, "examples", "models", "arm3.json"))
    problem["transcription"]["intervals"] = 20
    problem["final_state"] = [1.0, 0.0, 1.0, 0, 0, 0]
    p, t = os.path.join(d, "problem.json"), os.path.join(d, "traj.csv")
    with open(p, "w") as f:
        json.dump(problem, f)
    armopt.optimize(p).to_csv(t, duals=False)
    for name, (extra, kw) in CASES.items():
        t_cli, t_py = [], []
        for _ in range(runs):
            start = time.perf_counter()
            subprocess.run([cli, "track", "--problem", p, "--traj", t, "--out", d + "/cli.csv", "--summary",
                            d + "/cli.json", *extra], check=True, capture_output=True)
            t_cli.append(time.perf_counter() - start)
            start = time.perf_counter()
            r = armopt.track_trajectory(p, t, **kw)
            t_py.append(time.perf_counter() - start)
        with open(d + "/cli.json") as f:
            diffs = list(numbers(r.summary, json.load(f)))
        r.to_csv(d + "/py.csv")
        with open(d + "/py.csv", "rb") as a, open(d + "/cli.csv", "rb") as b:
            same_log = a.read() == b.read()
        print(f"{name}: {len(diffs)} numbers, max relative difference {max(diffs):.1e}, log CSV identical: {same_log}; "
              f"median wall time: armopt track {statistics.median(t_cli) * 1e3:.0f} ms, "
              f"track_trajectory {statistics.median(t_py) * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
