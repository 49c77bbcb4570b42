#!/usr/bin/env python3
"""Identification from a CSV log: link densities and viscous friction with standard errors.

With a log given (columns t, q1..qn, [qd1..qdn,] u1..un) it fits that log against the default arm
(or --model M.json). Without one it first records a "real" arm whose densities (2970) and friction
(0.35) differ from the model's (2700, 0.2): an excitation designed by design_excitation, simulated
with sensor noise and written to CSV, as README's identification example does with the command line.

    PYTHONPATH=build/release/python python3 examples/python/identify_from_csv.py [log.csv] [--model M.json]
"""
import argparse
import os
import tempfile

import numpy as np

import armopt

HERE = os.path.dirname(os.path.abspath(__file__))


def record(model, path):
    """A 10 s experiment at 100 Hz on the 'real' arm, written to path."""
    truth = model.with_parameters(densities=[2970.0] * model.nq, friction=0.35)
    excitation = armopt.design_excitation(model, duration=10, rate=100, starts=1, max_evaluations=40)
    x0 = np.concatenate([[0.0, -np.pi / 2, 0.0][:model.nq], np.zeros(model.nq)])
    log = armopt.simulate(truth, x0, 10.0, 100, inputs=excitation, noise_q=1e-3, noise_qd=1e-2, seed=1)
    log.to_csv(path)
    print(f"recorded {path}: {log.samples} samples, predicted std {np.round(excitation.predicted_std, 4)}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("log", nargs="?")
    p.add_argument("--model", default=os.path.join(HERE, "..", "models", "arm3.json"))
    a = p.parse_args()
    model = armopt.Model.load(a.model)
    if a.log is None:
        # The demo's log lives only as long as the run (a test runs this example).
        with tempfile.TemporaryDirectory(prefix="armopt_identify_") as d:
            log = os.path.join(d, "log.csv")
            record(model, log)
            fit = armopt.identify(model, log)
    else:
        fit = armopt.identify(model, a.log)
    print(fit.report())
    for name, value, std in zip(fit.parameters, fit.estimate, fit.std):
        print(f"{name:>10s} = {value:.6g} +- {std:.2g}")
    return 0 if fit.converged else 1


if __name__ == "__main__":
    raise SystemExit(main())
