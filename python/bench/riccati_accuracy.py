#!/usr/bin/env python3
"""The bound CARE/DARE solvers on random problems (n = 1..8 states, m = 1..3 inputs, Q = C'C +
1e-3 I, R = MM' + I; the DARE's A scaled into the unit disc): the largest relative residual of
each method, the largest deviation from scipy.linalg's solve_continuous_are / solve_discrete_are
(relative to max |S|), and the median time per call.

    PYTHONPATH=build/release/python python3 python/bench/riccati_accuracy.py [problems]
"""
import statistics
import sys
import time

import numpy as np
import scipy.linalg

import armopt


def main():
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 300
    worst = dict.fromkeys(["care sign-function", "care newton", "dare doubling", "dare newton"], 0.0)
    scipy_dev = {"care": 0.0, "dare": 0.0}
    times = {"care": [], "dare": []}
    for seed in range(count):
        rng = np.random.default_rng(seed)
        n, m = rng.integers(1, 9), rng.integers(1, 4)
        A, B, C, M = (rng.standard_normal(s) for s in ((n, n), (n, m), (n, n), (m, m)))
        Q, R = C.T @ C + 1e-3 * np.eye(n), M @ M.T + np.eye(m)
        Ad = A / (1.1 * max(1.0, np.abs(np.linalg.eigvals(A)).max()))
        start = time.perf_counter()
        c = armopt.continuous_algebraic_riccati_equation(A, B, Q, R)
        times["care"].append(time.perf_counter() - start)
        start = time.perf_counter()
        d = armopt.discrete_algebraic_riccati_equation(Ad, B, Q, R)
        times["dare"].append(time.perf_counter() - start)
        for key, value in (("care sign-function", c.relative_residual), ("dare doubling", d.relative_residual),
                           ("care newton", armopt.continuous_algebraic_riccati_equation(A, B, Q, R, method="newton").relative_residual),
                           ("dare newton", armopt.discrete_algebraic_riccati_equation(Ad, B, Q, R, method="newton").relative_residual)):
            worst[key] = max(worst[key], value)
        scipy_dev["care"] = max(scipy_dev["care"], np.abs(c.S - scipy.linalg.solve_continuous_are(A, B, Q, R)).max() / np.abs(c.S).max())
        scipy_dev["dare"] = max(scipy_dev["dare"], np.abs(d.S - scipy.linalg.solve_discrete_are(Ad, B, Q, R)).max() / np.abs(d.S).max())
    print(f"{count} random problems: largest relative residual " + ", ".join(f"{k} {v:.1e}" for k, v in worst.items()))
    print("largest |S - scipy| / max |S|: " + ", ".join(f"{k} {v:.1e}" for k, v in scipy_dev.items()))
    print("median time per call: " + ", ".join(f"{k} {statistics.median(v) * 1e6:.0f} us" for k, v in times.items()))


if __name__ == "__main__":
    main()
