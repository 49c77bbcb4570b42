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


def small_problem(intervals=10, **changes):
    """min_torque.json made short: 1 s rest to rest on 10 intervals (a fraction of a second to solve)."""
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    d["transcription"]["intervals"] = intervals
    d["duration"] = 1.0
    d["final_state"] = [0.5, 0.0, 0.5, 0, 0, 0]
    d.update(changes)
    return d


def same_files(write_a, write_b, path_a, path_b):
    write_a(path_a)
    write_b(path_b)
    assert path_a.read_bytes() == path_b.read_bytes()


def test_optimize_result_round_trip(tmp_path, monkeypatch):
    # refined (mesh, history), from a file with the model by path, and from a dict in another directory
    d = small_problem()
    d["transcription"]["tolerance"] = 1e-4
    path = tmp_path / "p.json"
    path.write_text(json.dumps(d))
    refined = armopt.optimize(str(path))
    assert refined.summary["refinements"] > 0 and refined.summary["problem"] == str(path)
    for r in (refined, armopt.optimize(small_problem(cost={"effort": 1.0, "peak": 0.1}))):
        back = round_trip(r)  # every attribute: the arrays exactly, the summary dict, the warnings
        assert back.report() == r.report() and back.summary == r.summary
        same_files(r.to_csv, back.to_csv, tmp_path / "a.csv", tmp_path / "b.csv")
        assert (tmp_path / "a.duals.json").read_bytes() == (tmp_path / "b.duals.json").read_bytes()
        same_files(r.write_summary, back.write_summary, tmp_path / "a.json", tmp_path / "b.json")
        # what is made from it is what the original makes, and the reference pickles too
        ref = armopt.tracking_reference(r, rate=120)
        np.testing.assert_array_equal(armopt.tracking_reference(back, rate=120).u_ff, ref.u_ff)
        assert round_trip(ref).control(0.37).tolist() == ref.control(0.37).tolist()
    # The problem travels with its model inline: nothing is read back, from any directory.
    (tmp_path / "models").mkdir()
    (tmp_path / "models" / "m.json").write_text(armopt.Model.load(ARM3).to_json())
    monkeypatch.chdir(tmp_path)
    r = armopt.optimize(small_problem(model="models/m.json"))
    data = pickle.dumps(r)
    os.remove(tmp_path / "models" / "m.json")
    monkeypatch.chdir(SRC)
    back = pickle.loads(data)
    assert back.summary == r.summary and back.report() == r.report()
    with pytest.raises(ValueError, match="OptimizeResult.__setstate__"):
        armopt.OptimizeResult.__new__(armopt.OptimizeResult).__setstate__((1, 2, 3))


def test_track_result_round_trip(tmp_path):
    plan = armopt.optimize(small_problem(intervals=20))
    assert plan.success
    plant = armopt.Model.load(ARM3).with_parameters(densities=[2900, 2800, 2650], friction=0.12)
    runs = [
        # gains, a Monte Carlo batch, sensor noise
        armopt.track_trajectory(plan, plant=plant, monte_carlo=3, sigma_q=1e-3, seed=4, threads=1, hold=0.3),
        # the Kalman filter's options
        armopt.track_trajectory(plan, sense="q", sigma_q=1e-3, kalman_sigma_u=1.5, hold=0.3),
        # MPC: its statistics and options (the iterations budget: reproducible)
        armopt.track_trajectory(plan, controller="mpc", mpc_rate=20, horizon=0.25, mpc_budget="iterations",
                                mpc_iterations=5, hold=0.2),
        armopt.track_trajectory(plan, controller="pd", kp=[40, 40, 20], hold=0.2),
    ]
    assert runs[0].monte_carlo is not None and runs[1].summary["sense"] == "q" and runs[2].mpc is not None
    for run in runs:
        back = round_trip(run)  # nominal, gains, monte_carlo, reference, mpc, summary: field for field
        assert back.summary == run.summary and back.report() == run.report() and back.mpc == run.mpc
        same_files(run.to_csv, back.to_csv, tmp_path / "a.csv", tmp_path / "b.csv")
        same_files(run.write_summary, back.write_summary, tmp_path / "a.json", tmp_path / "b.json")
        if run.gains is not None:
            same_files(run.write_gains, back.write_gains, tmp_path / "ga.csv", tmp_path / "gb.csv")
        ref, ref_back = run.reference, round_trip(back.reference)
        np.testing.assert_array_equal(ref_back.x_ref, ref.x_ref)
        assert ref_back.control(0.123).tolist() == ref.control(0.123).tolist()
    with pytest.raises(ValueError, match="TrackResult.__setstate__"):
        armopt.TrackResult.__new__(armopt.TrackResult).__setstate__(())
