"""Control bindings: LQR against the CLI and its Riccati equations, TVLQR, closed loop and Monte
Carlo on a short problem; refusals."""
import json
import os
import subprocess

import numpy as np
import pytest
import scipy.linalg

import armopt

SRC = os.environ.get("ARMOPT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("ARMOPT_CLI")
ARM3 = os.path.join(SRC, "examples", "models", "arm3.json")
UP = [0, 1.5707963267948966, 0, 0, 0, 0]


def test_lqr_solves_its_riccati_equation():
    d = armopt.lqr(armopt.Model.default_arm(), UP, q=[10, 10, 10, 1, 1, 1], r=1)
    A, B, K, S = d.A, d.B, d.K, d.S
    assert K.shape == (3, 6) and S.shape == (6, 6) and d.dt is None
    Q, R = np.diag([10, 10, 10, 1, 1, 1.0]), np.eye(3)
    res = A.T @ S + S @ A - S @ B @ np.linalg.solve(R, B.T @ S) + Q
    assert np.abs(res).max() < 1e-9 * np.abs(S).max()
    np.testing.assert_allclose(S, scipy.linalg.solve_continuous_are(A, B, Q, R), rtol=1e-8, atol=1e-8)
    assert np.all(d.closed_loop_eigenvalues.real < 0)
    np.testing.assert_allclose(d.control(d.x), d.u, atol=1e-12)
    K2, S2 = armopt.linear_quadratic_regulator(A, B, Q, R)
    np.testing.assert_allclose(K2, K, rtol=1e-10, atol=1e-10)
    Kd, Sd = armopt.discrete_time_linear_quadratic_regulator(np.eye(2) + 0.1 * np.array([[0, 1], [0, 0]]),
                                                             np.array([[0.0], [0.1]]), np.eye(2), np.eye(1))
    assert Kd.shape == (1, 2)


@pytest.mark.skipif(not CLI, reason="ARMOPT_CLI not given")
def test_lqr_equals_cli():
    d = armopt.lqr(armopt.Model.load(ARM3), UP, q=[10, 10, 10, 1, 1, 1], dt=0.01)
    r = subprocess.run([CLI, "lqr", "--model", ARM3, "--x", ",".join(map(repr, UP)), "--dt", "0.01",
                        "--q", "10,10,10,1,1,1", "--json"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    j = json.loads(r.stdout)
    np.testing.assert_array_equal(d.K, np.array(j["K"]))
    assert d.json["K"] == j["K"] and d.dt == 0.01


def test_lqr_refusals():
    m = armopt.Model.default_arm()
    with pytest.raises(ValueError, match="qd"):
        armopt.lqr(m, [0, 1.5, 0, 1, 0, 0])
    with pytest.raises(ValueError, match=r"x: expected shape \(6,\)"):
        armopt.lqr(m, [0, 1.5, 0])
    with pytest.raises(ValueError):
        armopt.lqr(m, UP, q=[1, 2])
    with pytest.raises(ValueError, match=r"B: expected shape \(2, n\)"):
        armopt.linear_quadratic_regulator(np.eye(2), np.ones((3, 1)), np.eye(2), np.eye(1))


@pytest.fixture(scope="module")
def plan():
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    d["transcription"]["intervals"] = 20
    d["final_state"] = [1.0, 0.0, 1.0, 0, 0, 0]
    r = armopt.optimize(d)
    assert r.success
    return r


def test_tvlqr_and_track(plan, tmp_path):
    ref = armopt.tracking_reference(plan, rate=100)
    assert ref.ticks == 200 and ref.x_ref.shape == (201, 6) and ref.u_ff.shape == (200, 3)
    g = armopt.design_tvlqr(ref)
    assert g.K.shape == (200, 3, 6) and g.S.shape == (201, 6, 6) and g.A.shape == (200, 6, 6)
    # the recursion: K_k = (R + B'S B)^-1 B'S A
    k = 57
    A, B, S = g.A[k], g.B[k], g.S[k + 1]
    np.testing.assert_allclose(g.K[k], np.linalg.solve(g.R + B.T @ S @ B, B.T @ S @ A), rtol=1e-9, atol=1e-9)
    plant = armopt.Model.default_arm().with_parameters(densities=[2900, 2900, 2900])
    r = armopt.track(plant, ref, g, sigma_q=1e-3, seed=1)
    r2 = armopt.track(plant, ref, "tvlqr", sigma_q=1e-3, seed=1)
    assert r.final_error == r2.final_error
    assert r.log.q.shape == (len(r.log.t), 3) and r.summary["controller"] == "tvlqr"
    open_loop = armopt.track(plant, ref, "open-loop")
    assert open_loop.final_error > r.final_error
    pd = armopt.track(plant, ref, "pd", kp=[50, 50, 50], kd=[5, 5, 5])
    assert pd.controller == "pd"
    # a Python controller: the TVLQR law written here gives the same run
    K, xr, uff = g.K, g.x_ref, g.u_ff

    def law(t, x):
        k = min(int(np.floor(t / ref.period + 1e-9)), ref.ticks)
        if k >= ref.ticks:
            return ref.hold_torque - g.hold_K @ (x - ref.final_state)
        return uff[k] - K[k] @ (x - xr[k])
    r3 = armopt.track(plant, ref, law, sigma_q=1e-3, seed=1)
    assert r3.final_error == pytest.approx(r.final_error, rel=1e-9, abs=1e-12)
    r.to_csv(tmp_path / "log.csv")
    r.write_summary(tmp_path / "s.json")
    g.to_csv(tmp_path / "g.csv")
    with pytest.raises(ValueError, match="kp"):
        armopt.track(plant, ref, "pd")
    with pytest.raises(ValueError, match="controller"):
        armopt.track(plant, ref, "magic")
    with pytest.raises(ValueError, match="delay"):
        armopt.track(plant, ref, delay=-1)


def test_monte_carlo(plan):
    ref = armopt.tracking_reference(plan)
    dist = armopt.PlantDistribution.from_spread(armopt.Model.default_arm(), density=0.05, friction=0.2)
    assert dist.names == ["density1", "density2", "density3", "friction"]
    a = armopt.monte_carlo(dist, ref, plants=6, threads=2)
    b = armopt.monte_carlo(dist, ref, plants=6, threads=1)
    assert a.parameters.shape == (6, 4)
    np.testing.assert_array_equal(a.final_error, b.final_error)
    assert a.success_rate == b.success_rate and a.json["plants"] == 6


def test_plant_distribution_from_fit(tmp_path):
    model = armopt.Model.default_arm()
    t = armopt.sample_times(4.0, 50)
    u = np.column_stack([3 * np.sin(3 * t), 5 * np.sin(2 * t + 1), 2 * np.cos(4 * t)])
    truth = model.with_parameters(densities=[2900, 2800, 2600], friction=0.3)
    log = armopt.simulate(truth, [0, -1.5707963267948966, 0, 0, 0, 0], 4.0, 50, inputs=(t, u), noise_q=1e-3,
                          noise_qd=1e-2, seed=2)
    fit = armopt.identify(model, log)
    fit.to_json(tmp_path / "fit.json")
    for source in (fit, fit.json, str(tmp_path / "fit.json")):
        d = armopt.PlantDistribution.from_fit(model, source)
        np.testing.assert_allclose(d.mean, np.r_[fit.densities, fit.friction], rtol=1e-12)
        assert d.covariance.shape == (4, 4)
    np.testing.assert_allclose(d.plant(d.mean).densities, fit.densities, rtol=1e-15)
    with pytest.raises(ValueError, match=r"p: expected shape \(4,\)"):
        d.plant([1.0])
