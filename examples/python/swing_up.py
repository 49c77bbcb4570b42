#!/usr/bin/env python3
"""The swing-up SU-1 (examples/problems/swing_up.json) solved from Python and drawn with matplotlib:
q, qd and u against time, knots and Hermite-Simpson midpoints marked, saved to a PNG.

    PYTHONPATH=build/release/python python3 examples/python/swing_up.py [out.png]
"""
import os
import sys

import matplotlib

matplotlib.use("Agg")  # files only, no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import armopt  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "swing_up.png"
    r = armopt.optimize(os.path.join(HERE, "..", "problems", "swing_up.json"))
    print(f"{r.status}: cost {r.cost:.6f}, {r.iterations} iterations, local error {r.local_error:.2e}, "
          f"{r.solve_seconds:.2f} s")
    mid = np.asarray(r.node) == 1
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 9))
    for ax, values, label in zip(axes, (r.q, r.qd, r.u), ("q [rad]", "qd [rad/s]", "u [N m]")):
        for j in range(values.shape[1]):
            line, = ax.plot(r.t, values[:, j], label=f"joint {j + 1}")
            ax.plot(r.t[~mid], values[~mid, j], ".", color=line.get_color())
            ax.plot(r.t[mid], values[mid, j], "o", mfc="none", ms=3, color=line.get_color())
        ax.set_ylabel(label)
        ax.grid(True)
    axes[0].legend()
    axes[0].set_title(f"SU-1: effort {r.cost:.3f}, local error {r.local_error:.1e}")
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print(f"wrote {out}")
    return 0 if r.success else 3


if __name__ == "__main__":
    raise SystemExit(main())
