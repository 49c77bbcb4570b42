"""optimize, identify and simulate from Python give the armopt command line's numbers on the
shipped examples and on problems and logs made here; bad input raises."""
import json
import os
import subprocess
import threading
import time

import numpy as np
import pytest

import armopt

SRC = os.environ.get("ARMOPT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("ARMOPT_CLI")
PROBLEMS = os.path.join(SRC, "examples", "problems")
ARM3 = os.path.join(SRC, "examples", "models", "arm3.json")
needs_cli = pytest.mark.skipif(not CLI, reason="ARMOPT_CLI (the armopt executable) not given")


def cli(*args):
    r = subprocess.run([CLI, *args], capture_output=True, text=True)
    return r.returncode, r.stdout, r.stderr


def cli_optimize(problem_path, tmp_path, *extra):
    code, out, err = cli("optimize", "--problem", str(problem_path), "--out", str(tmp_path / "cli.csv"),
                         "--no-duals", "--json", *extra)
    assert code in (0, 3), err
    return json.loads(out)


@needs_cli
@pytest.mark.parametrize("name", ["min_torque.json", "swing_up.json"])
def test_optimize_equals_cli_on_shipped_problems(name, tmp_path):
    path = os.path.join(PROBLEMS, name)
    r = armopt.optimize(path)
    s = cli_optimize(path, tmp_path)
    assert r.success == s["success"]
    assert r.cost == pytest.approx(s["cost"], rel=1e-9, abs=1e-12)
    assert r.iterations == s["iterations"]
    assert r.local_error == pytest.approx(s["local_error"], rel=1e-6)
    n = 3
    assert r.q.shape == (len(r.t), n) and r.qd.shape == r.q.shape and r.u.shape == r.q.shape
    assert len(r.node) == len(r.t)
    r.to_csv(tmp_path / "py.csv")
    a = np.genfromtxt(tmp_path / "py.csv", delimiter=",", names=True)
    b = np.genfromtxt(tmp_path / "cli.csv", delimiter=",", names=True)
    for c in a.dtype.names:
        np.testing.assert_allclose(a[c], b[c], rtol=1e-9, atol=1e-9)
    assert r.summary["cost"] == r.cost and r.summary["status"] == r.status


@needs_cli
def test_optimize_dict_and_text_equal_cli(tmp_path, monkeypatch):
    with open(os.path.join(PROBLEMS, "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    d["duration"] = 2.5
    d["final_state"] = [1.0, 0.3, 1.2, 0, 0, 0]
    d["transcription"]["intervals"] = 30
    p = tmp_path / "p.json"
    p.write_text(json.dumps(d))
    s = cli_optimize(p, tmp_path)
    r1 = armopt.optimize(d)
    r2 = armopt.optimize(json.dumps(d))
    assert r1.cost == pytest.approx(s["cost"], rel=1e-9) and r2.cost == r1.cost
    # a dict's relative model path is relative to the current directory
    monkeypatch.chdir(os.path.join(SRC, "examples"))
    d["model"] = "models/arm3.json"
    assert armopt.optimize(d).cost == r1.cost
    # ipopt options and starts reach the solver as the CLI's do
    r3 = armopt.optimize(d, ipopt={"max_iter": 3})
    s3 = cli_optimize(p, tmp_path, "--ipopt", "max_iter=3")
    assert not r3.success and not s3["success"] and r3.status == s3["status"]
    assert r3.cost == pytest.approx(s3["cost"], rel=1e-9)


def test_optimize_refuses_bad_problems(tmp_path):
    with pytest.raises(ValueError, match="no_such.json"):
        armopt.optimize(str(tmp_path / "no_such.json"))
    with open(os.path.join(PROBLEMS, "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    bad = dict(d, bounds={"u": [[-1, 1]] * 2})
    with pytest.raises(ValueError, match=r"bounds\.u"):
        armopt.optimize(bad)
    with pytest.raises(ValueError, match="unknown_key"):
        armopt.optimize(dict(d, unknown_key=1))
    with pytest.raises(ValueError):
        armopt.optimize('{"model": ')
    with pytest.raises(ValueError):
        armopt.optimize(dict(d, duration=float("nan")))
    with pytest.raises(TypeError):
        armopt.optimize(3)
    with pytest.raises(ValueError, match="no_such_option"):
        armopt.optimize(d, ipopt={"no_such_option": 1})


def test_optimize_threads_serialise():
    path = os.path.join(PROBLEMS, "min_torque.json")
    alone = armopt.optimize(path).cost
    costs = []
    ts = [threading.Thread(target=lambda: costs.append(armopt.optimize(path).cost)) for _ in range(2)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert costs == [alone, alone]


def make_log(tmp_path, with_noise=True):
    truth = armopt.Model.default_arm().with_parameters(densities=[2970.0, 2600.0, 2900.0], friction=0.35)
    t = armopt.sample_times(6.0, 50)
    u = np.column_stack([4 * np.sin(2 * np.pi * 0.5 * t), 6 * np.sin(2 * np.pi * 0.7 * t + 1),
                         2 * np.cos(2 * np.pi * 0.9 * t)])
    log = armopt.simulate(truth, [0, -1.5707963267948966, 0, 0, 0, 0], 6.0, 50, inputs=(t, u),
                          noise_q=1e-3 if with_noise else 0, noise_qd=1e-2 if with_noise else 0, seed=3)
    path = tmp_path / "log.csv"
    log.to_csv(path)
    return log, path


@needs_cli
def test_simulate_equals_cli(tmp_path):
    log, path = make_log(tmp_path)
    inputs = tmp_path / "inputs.csv"
    np.savetxt(inputs, np.column_stack([log.t, log.u]), delimiter=",", header="t,u1,u2,u3", comments="",
               fmt="%.17g")
    truth = armopt.Model.default_arm().with_parameters(densities=[2970.0, 2600.0, 2900.0], friction=0.35)
    truth.save(tmp_path / "truth.json")
    code, _, err = cli("simulate", "--model", str(tmp_path / "truth.json"), "--x0", "0,-1.5707963267948966,0,0,0,0",
                       "--inputs", str(inputs), "--duration", "6", "--rate", "50", "--noise-q", "1e-3",
                       "--noise-qd", "1e-2", "--seed", "3", "--out", str(tmp_path / "cli_log.csv"))
    assert code == 0, err
    assert (tmp_path / "cli_log.csv").read_text() == path.read_text()


@needs_cli
@pytest.mark.parametrize("fit,loss", [("friction,densities", "squared"), ("friction:per-joint,density2", "huber")])
def test_identify_equals_cli(tmp_path, fit, loss):
    _, path = make_log(tmp_path)
    f = armopt.identify(armopt.Model.load(ARM3), path, fit=fit, loss=loss)
    code, out, err = cli("identify", "--model", ARM3, "--log", str(path), "--fit", fit, "--loss", loss, "--json")
    assert code == 0, err
    j = json.loads(out)
    assert f.parameters == j["parameters"]
    np.testing.assert_allclose(f.densities, [d["value"] for d in j["densities"]], rtol=1e-9)
    np.testing.assert_allclose(f.friction, [d["value"] for d in j["friction"]], rtol=1e-9)
    est = [j["estimates"][p]["value"] for p in f.parameters]
    std = [j["estimates"][p]["std"] for p in f.parameters]
    np.testing.assert_allclose(f.estimate, est, rtol=1e-9)
    np.testing.assert_allclose(f.std, std, rtol=1e-7)
    assert f.warnings == j["warnings"]
    n = len(f.parameters)
    assert f.covariance.shape == (n, n) and f.correlation.shape == (n, n)
    f.to_json(tmp_path / "fit.json")
    assert json.loads((tmp_path / "fit.json").read_text())["parameters"] == j["parameters"]


def test_identify_from_objects(tmp_path):
    log, path = make_log(tmp_path)
    model = armopt.Model.load(ARM3)
    a = armopt.identify(model, path)
    # the log object itself and a dict of its arrays are the same log to 17 digits
    b = armopt.identify(model, log)
    c = armopt.identify(model, {"t": log.t, "q": log.q, "qd": log.qd, "u": log.u})
    np.testing.assert_allclose(b.estimate, a.estimate, rtol=1e-9)
    np.testing.assert_allclose(c.estimate, a.estimate, rtol=1e-9)
    truth = np.array([2970, 2600, 2900, 0.35])
    assert np.all(np.abs(a.estimate - truth) < 5 * a.std), (a.estimate, a.std)
    assert a.model.densities[0] == a.densities[0]
    d = armopt.identify(model, {"t": log.t, "q": log.q, "u": log.u}, fit="friction")
    assert d.parameters == ["friction"]


def test_identify_and_simulate_refuse_bad_input(tmp_path):
    model = armopt.Model.default_arm()
    with pytest.raises(ValueError, match="no_such_log.csv"):
        armopt.identify(model, str(tmp_path / "no_such_log.csv"))
    bad = tmp_path / "bad.csv"
    bad.write_text("t,q1,q2,q3,u1,u2,u3\n0,0,0,0,0,0,0\n0.1,0,nan,0,0,0,0\n")
    with pytest.raises(ValueError, match="bad.csv:3"):
        armopt.identify(model, bad)
    with pytest.raises(ValueError, match="fit"):
        armopt.identify(model, {"t": [0, 1, 2], "q": np.zeros((3, 3)), "u": np.zeros((3, 3))}, fit="magic")
    with pytest.raises(ValueError, match=r"log\.q: expected shape \(3, 3\)"):
        armopt.identify(model, {"t": [0, 1, 2], "q": np.zeros((3, 2)), "u": np.zeros((3, 3))})
    with pytest.raises(TypeError):
        armopt.identify(model, 42)
    with pytest.raises(ValueError, match=r"x0: expected shape \(6,\)"):
        armopt.simulate(model, np.zeros(3), 1.0, 10)
    with pytest.raises(ValueError):
        armopt.simulate(model, np.zeros(6), -1.0, 10)
    with pytest.raises(ValueError, match="inputs"):
        armopt.simulate(model, np.zeros(6), 1.0, 10, inputs=lambda t, x: np.zeros(2))
    with pytest.raises(ZeroDivisionError):
        armopt.simulate(model, np.zeros(6), 1.0, 10, inputs=lambda t, x: 1 / 0)
    with pytest.raises(ValueError, match="no_such_inputs.csv"):
        armopt.simulate(model, np.zeros(6), 1.0, 10, inputs=str(tmp_path / "no_such_inputs.csv"))


def test_simulate_callable_and_tables():
    model = armopt.Model.default_arm()
    x0 = np.array([0, -1.5707963267948966, 0, 0, 0, 0])
    log = armopt.simulate(model, x0, 1.0, 20, inputs=lambda t, x: -2.0 * x[3:])
    assert log.t.shape == (21,) and log.q.shape == (21, 3) and len(log) == 21
    np.testing.assert_allclose(log.u[5], -2.0 * log.qd[5], rtol=1e-12)
    table = np.array([[0.0, 1.0, 0.0, 0.0], [0.5, 0.0, 2.0, 0.0]])
    a = armopt.simulate(model, x0, 1.0, 10, inputs=table)
    b = armopt.simulate(model, x0, 1.0, 10, inputs=(table[:, 0], table[:, 1:]))
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.u[0], [1, 0, 0])
    np.testing.assert_array_equal(a.u[-1], [0, 2, 0])


@needs_cli
def test_design_excitation_equals_cli(tmp_path):
    model = armopt.Model.load(ARM3)
    e = armopt.design_excitation(model, duration=2, rate=50, starts=1, max_evaluations=8, harmonics=2,
                                 bounds_u=5, fit=["densities", "friction"])
    assert e.u.shape == (len(e.t), 3) and e.feasible
    code, out, err = cli("excite", "--model", ARM3, "--duration", "2", "--rate", "50", "--starts", "1",
                         "--evaluations", "8", "--harmonics", "2", "--bounds-u", "5", "--out",
                         str(tmp_path / "cli.csv"), "--json")
    assert code == 0, err
    e.to_csv(tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_text() == (tmp_path / "cli.csv").read_text()
    np.testing.assert_allclose(e.predicted_std, json.loads(out)["predicted_std"], rtol=1e-12)
    # the design drives a simulation directly (an object with .t and .u)
    log = armopt.simulate(model, [0, -1.5707963267948966, 0, 0, 0, 0], 2, 50, inputs=e)
    np.testing.assert_array_equal(log.u, e.u)
    fit = armopt.identify(model, log, velocities=False, fit="friction")
    assert fit.json["sigma_qd"] is None and fit.parameters == ["friction"]


@pytest.mark.parametrize("call", ["simulate", "optimize", "identify"])
def test_long_calls_release_the_gil(call, tmp_path):
    model = armopt.Model.default_arm()
    log, path = make_log(tmp_path)
    run = {"simulate": lambda: armopt.simulate(model, np.zeros(6), 20.0, 100, inputs=(log.t, log.u), rtol=1e-12),
           "optimize": lambda: armopt.optimize(os.path.join(PROBLEMS, "min_torque.json")),
           "identify": lambda: armopt.identify(model, path)}[call]
    span = {}

    def worker():
        span["start"] = time.perf_counter()
        run()
        span["end"] = time.perf_counter()
    ticks = []
    t = threading.Thread(target=worker)
    t.start()
    while t.is_alive():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    t.join()
    inside = [x for x in ticks if span["start"] < x < span["end"]]
    assert len(inside) >= 5, f"{len(inside)} ticks of the main thread during {span['end'] - span['start']:.3f} s"
