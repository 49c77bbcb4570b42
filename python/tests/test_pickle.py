"""Pickling (copy.deepcopy, multiprocessing): the model and the result objects survive a round trip
field for field, and what is made from them gives the same numbers."""
import copy
import json
import os
import pickle

import numpy as np
import pytest

import armopt

SRC = os.environ.get("ARMOPT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
ARM3 = os.path.join(SRC, "examples", "models", "arm3.json")
UP = [0, 1.5707963267948966, 0, 0, 0, 0]


def fields(obj):
    """The public data of a bound object: its non-callable attributes."""
    out = {}
    for name in dir(obj):
        if name.startswith("_"):
            continue
        value = getattr(obj, name)
        if not callable(value):
            out[name] = value
    return out


def same(a, b, where):
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        np.testing.assert_array_equal(a, b, err_msg=where)  # NaN == NaN here: bit-for-bit data
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for k in a:
            same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, float) and np.isnan(a):
        assert np.isnan(b), where
    elif type(a).__module__.startswith("armopt"):
        assert type(a) is type(b), where
        same(fields(a), fields(b), where)
    else:
        assert a == b, where


def round_trip(obj):
    back = pickle.loads(pickle.dumps(obj))
    assert type(back) is type(obj)
    same(fields(obj), fields(back), type(obj).__name__)
    same(fields(obj), fields(copy.deepcopy(obj)), type(obj).__name__)
    return back


def test_model_round_trip():
    m = armopt.Model.load(ARM3).with_parameters(densities=[2900, 2800, 2650], friction=[0.1, 0.2, 0.3])
    back = round_trip(m)
    assert back.to_json() == m.to_json()
    q, qd, u = [0.1, -1.2, 0.3], [0.4, 0.5, -0.6], [1.0, 2.0, 3.0]
    np.testing.assert_array_equal(armopt.forward_dynamics(back, q, qd, u), armopt.forward_dynamics(m, q, qd, u))
    with pytest.raises(ValueError, match="Model.__setstate__"):
        armopt.Model.__new__(armopt.Model).__setstate__(("a", "b"))


def test_dynamics_results_round_trip():
    m = armopt.Model.default_arm()
    q, qd, u = [0.1, -1.2, 0.3], [0.4, 0.5, -0.6], [1.0, 2.0, 3.0]
    round_trip(armopt.constraint_dynamics(m, q, qd, u))
    round_trip(armopt.energy(m, q, qd))
    round_trip(armopt.forward_kinematics(m, q, qd))
    round_trip(armopt.forward_kinematics(m, q))
    log = round_trip(armopt.simulate(m, np.r_[q, qd], 0.5, 50, noise_q=1e-3, seed=3))
    assert log.steps > 0
    step = armopt.DifferentiableStep(m, method="central", path="constraint")
    step.parameters = step.nominal_parameters() * 1.01
    back = round_trip(step)
    x = np.r_[q, qd]
    np.testing.assert_array_equal(back.step_jacobian(x, u, 0.01, parameters=True)[3],
                                  step.step_jacobian(x, u, 0.01, parameters=True)[3])


def test_control_results_round_trip():
    m = armopt.Model.load(ARM3)
    design = armopt.lqr(m, UP, q=[10, 10, 10, 1, 1, 1], dt=0.01, bounds_u=10, roa=5, seed=2, threads=1)
    back = round_trip(design)
    assert back.region_of_attraction == design.region_of_attraction and back.json == design.json
    assert back.report() == design.report()
    round_trip(armopt.lqr(m, UP))  # continuous, no estimate
    opts = armopt.RegionOfAttractionOptions()
    opts.samples, opts.rtol = 7, 1e-9
    round_trip(opts)
    est = round_trip(armopt.region_of_attraction(m, design, samples=5, seed=2, threads=1, max_radius=0.5))
    assert est.trials
    A, B = design.A_d, design.B_d
    round_trip(armopt.discrete_algebraic_riccati_equation(A, B, np.eye(6), np.eye(3)))
    pm = armopt.PeriodMap(m, method="dopri5", rtol=1e-10)
    x, u = np.array(UP), design.u
    np.testing.assert_array_equal(round_trip(pm).jacobians(x, u, 0.01)[1], pm.jacobians(x, u, 0.01)[1])


def test_tracking_results_round_trip(tmp_path):
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    d["transcription"]["intervals"] = 10
    d["duration"] = 1.0
    d["final_state"] = [0.5, 0.0, 0.5, 0, 0, 0]
    plan = armopt.optimize(d)
    ref = armopt.tracking_reference(plan)
    g = round_trip(armopt.design_tvlqr(ref))
    run = armopt.track(armopt.Model.default_arm(), ref, g, sigma_q=1e-3, seed=1)
    back = round_trip(run)
    assert back.summary == run.summary
    round_trip(run.log)
    back.to_csv(tmp_path / "a.csv")
    run.to_csv(tmp_path / "b.csv")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    dist = armopt.PlantDistribution.from_spread(armopt.Model.default_arm())
    mc = round_trip(armopt.monte_carlo(dist, ref, plants=3, threads=1))
    assert mc.json["plants"] == 3 and len(mc.final_error) == 3


def test_excitation_round_trip():
    e = armopt.design_excitation(armopt.Model.default_arm(), duration=1.0, rate=20, starts=1, max_evaluations=3)
    round_trip(e)


def test_fit_round_trip(tmp_path):
    truth = armopt.Model.default_arm().with_parameters(densities=[2970.0, 2600.0, 2900.0], friction=0.35)
    t = armopt.sample_times(3.0, 50)
    u = np.column_stack([4 * np.sin(2 * np.pi * 0.5 * t), 6 * np.sin(2 * np.pi * 0.7 * t + 1),
                         2 * np.cos(2 * np.pi * 0.9 * t)])
    log = armopt.simulate(truth, [0, -1.5707963267948966, 0, 0, 0, 0], 3.0, 50, inputs=(t, u), noise_q=1e-3,
                          noise_qd=1e-2, seed=3)
    path = tmp_path / "log.csv"
    log.to_csv(path)
    for source, loss in ((path, "squared"), (log, "huber")):
        fit = armopt.identify(armopt.Model.load(ARM3), source, fit="friction:per-joint,density2", loss=loss)
        back = round_trip(fit)
        # what is not an attribute (the log, the diagnostics, the context) is in the JSON and the report
        assert back.json == fit.json and back.report() == fit.report()
        assert back.model.to_json() == fit.model.to_json()
        back.to_json(tmp_path / "a.json")
        fit.to_json(tmp_path / "b.json")
        assert (tmp_path / "a.json").read_bytes() == (tmp_path / "b.json").read_bytes()
    with pytest.raises(ValueError, match="Fit.__setstate__"):
        armopt.Fit.__new__(armopt.Fit).__setstate__((1, 2))
