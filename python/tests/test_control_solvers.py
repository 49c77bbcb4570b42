"""The Riccati and Lyapunov solvers, the period map and the region-of-attraction estimate from
Python: residuals, scipy and finite differences, and the command line's `armopt lqr` numbers."""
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
needs_cli = pytest.mark.skipif(not CLI, reason="ARMOPT_CLI (the armopt executable) not given")


def random_problem(seed):
    rng = np.random.default_rng(seed)
    n, m = rng.integers(1, 9), rng.integers(1, 4)
    A, B = rng.standard_normal((n, n)), rng.standard_normal((n, m))
    C = rng.standard_normal((n, n))
    Q = C.T @ C + 1e-3 * np.eye(n)
    M = rng.standard_normal((m, m))
    R = M @ M.T + np.eye(m)
    return A, B, Q, R


def care_residual_numpy(A, B, Q, R, S):
    terms = [A.T @ S, S @ A, S @ B @ np.linalg.solve(R, B.T @ S), Q]
    return np.linalg.norm(terms[0] + terms[1] - terms[2] + terms[3]) / sum(np.linalg.norm(t) for t in terms)


def dare_residual_numpy(A, B, Q, R, S):
    G = A.T @ S @ B @ np.linalg.solve(R + B.T @ S @ B, B.T @ S @ A)
    terms = [A.T @ S @ A, S, G, Q]
    return np.linalg.norm(terms[0] - terms[1] - terms[2] + terms[3]) / sum(np.linalg.norm(t) for t in terms)


@pytest.mark.parametrize("seed", range(25))
def test_care_and_dare_on_random_problems(seed):
    A, B, Q, R = random_problem(seed)
    c = armopt.continuous_algebraic_riccati_equation(A, B, Q, R)
    assert c.S.shape == A.shape and np.array_equal(c.S, c.S.T)
    assert care_residual_numpy(A, B, Q, R, c.S) <= 1e-10
    assert c.relative_residual <= 1e-10 and c.relative_residual == armopt.care_residual(A, B, Q, R, c.S)
    np.testing.assert_allclose(c.S, scipy.linalg.solve_continuous_are(A, B, Q, R), rtol=1e-7, atol=1e-9 * np.abs(c.S).max())
    cn = armopt.continuous_algebraic_riccati_equation(A, B, Q, R, method="newton")
    np.testing.assert_allclose(cn.S, c.S, rtol=1e-8, atol=1e-10 * np.abs(c.S).max())
    Ad = A / (1.1 * max(1.0, np.abs(np.linalg.eigvals(A)).max()))  # any A: the DARE needs no stable A
    d = armopt.discrete_algebraic_riccati_equation(Ad, B, Q, R)
    assert dare_residual_numpy(Ad, B, Q, R, d.S) <= 1e-10
    assert d.relative_residual <= 1e-10 and d.relative_residual == armopt.dare_residual(Ad, B, Q, R, d.S)
    np.testing.assert_allclose(d.S, scipy.linalg.solve_discrete_are(Ad, B, Q, R), rtol=1e-7,
                               atol=1e-9 * np.abs(d.S).max())
    dn = armopt.discrete_algebraic_riccati_equation(Ad, B, Q, R, method="newton")
    np.testing.assert_allclose(dn.S, d.S, rtol=1e-8, atol=1e-10 * np.abs(d.S).max())


@needs_cli
@pytest.mark.parametrize("dt", [None, 0.01])
def test_riccati_equals_cli_lqr(dt):
    """The S of `armopt lqr` is the Riccati solution of its (A, B) or (A_d, B_d): the same bits."""
    q = [10, 10, 10, 1, 1, 1]
    args = [CLI, "lqr", "--model", ARM3, "--x", ",".join(map(repr, UP)), "--q", "10,10,10,1,1,1", "--json"]
    if dt:
        args += ["--dt", str(dt)]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    S_cli = np.array(json.loads(r.stdout)["S"])
    d = armopt.lqr(armopt.Model.load(ARM3), UP, q=q, dt=dt)
    Q, R = np.diag(np.array(q, float)), np.eye(3)
    if dt:
        s = armopt.discrete_algebraic_riccati_equation(d.A_d, d.B_d, Q, R)
        assert armopt.dare_residual(d.A_d, d.B_d, Q, R, S_cli) <= 1e-10
    else:
        s = armopt.continuous_algebraic_riccati_equation(d.A, d.B, Q, R)
        assert armopt.care_residual(d.A, d.B, Q, R, S_cli) <= 1e-10
    np.testing.assert_allclose(s.S, S_cli, rtol=1e-12, atol=1e-12 * np.abs(S_cli).max())


def test_riccati_refusals():
    A = np.diag([1.0, -1.0])
    B = np.array([[0.0], [1.0]])  # the unstable mode is not controllable
    with pytest.raises(ValueError, match="stabilizable"):
        armopt.continuous_algebraic_riccati_equation(A, B, np.eye(2), np.eye(1))
    with pytest.raises(ValueError, match=r"A: expected shape \(2, 2\), got \(2, 3\)"):
        armopt.continuous_algebraic_riccati_equation(np.ones((2, 3)), B, np.eye(2), np.eye(1))
    with pytest.raises(ValueError, match=r"R: expected shape \(1, 1\)"):
        armopt.discrete_algebraic_riccati_equation(A, B, np.eye(2), np.eye(2))
    with pytest.raises(ValueError, match="method"):
        armopt.discrete_algebraic_riccati_equation(0.5 * A, B, np.eye(2), np.eye(1), method="schur")
    with pytest.raises(ValueError, match="NaN"):
        armopt.continuous_algebraic_riccati_equation(A, B, np.full((2, 2), np.nan), np.eye(1))
    with pytest.raises(TypeError):
        armopt.care_residual("A", B, np.eye(2), np.eye(1), np.eye(2))


def test_lyapunov_and_stein():
    rng = np.random.default_rng(4)
    A = rng.standard_normal((5, 5)) - 4 * np.eye(5)
    C = rng.standard_normal((5, 5))
    C = C + C.T
    X = armopt.solve_continuous_lyapunov(A, C)
    assert np.abs(A.T @ X + X @ A + C).max() <= 1e-12 * np.abs(C).max() * 10
    np.testing.assert_allclose(X, scipy.linalg.solve_continuous_lyapunov(A.T, -C), rtol=1e-10, atol=1e-12)
    Ad = A / 8
    Y = armopt.solve_discrete_lyapunov(Ad, C)
    assert np.abs(Ad.T @ Y @ Ad - Y + C).max() <= 1e-12 * np.abs(C).max() * 10
    np.testing.assert_allclose(Y, scipy.linalg.solve_discrete_lyapunov(Ad.T, C), rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError):
        armopt.solve_continuous_lyapunov(np.zeros((2, 2)), np.eye(2))


def test_period_map_against_differences_and_simulation():
    model = armopt.Model.default_arm()
    x, u, h = np.array([0.3, -1.1, 0.6, 0.4, -0.2, 0.9]), np.array([1.0, 4.0, -0.5]), 0.01
    pm = armopt.PeriodMap(model)
    assert pm.nx == 6 and pm.nu == 3 and pm.model.nq == 3
    xn, A, B = pm.jacobians(x, u, h)
    np.testing.assert_allclose(xn, pm.map(x, u, h), rtol=0, atol=1e-10)
    # central differences of the map itself (step 1e-5: truncation ~1e-10, the map's error ~1e-11 / step)
    e = 1e-5
    Ad = np.column_stack([(pm.map(x + e * v, u, h) - pm.map(x - e * v, u, h)) / (2 * e) for v in np.eye(6)])
    Bd = np.column_stack([(pm.map(x, u + e * v, h) - pm.map(x, u - e * v, h)) / (2 * e) for v in np.eye(3)])
    np.testing.assert_allclose(A, Ad, rtol=0, atol=1e-7)
    np.testing.assert_allclose(B, Bd, rtol=0, atol=1e-7)
    # the flow itself: simulate with u held, at a tight tolerance
    log = armopt.simulate(model, x, h, 1 / h, inputs=(np.array([0.0]), u[None, :]), rtol=1e-13)
    np.testing.assert_allclose(xn, np.r_[log.q[-1], log.qd[-1]], rtol=0, atol=1e-10)
    dopri = armopt.PeriodMap(model, method="dopri5", rtol=1e-12, atol=1e-14)
    _, A2, B2 = dopri.jacobians(x, u, h)
    np.testing.assert_allclose(A2, A, rtol=0, atol=1e-9)
    np.testing.assert_allclose(B2, B, rtol=0, atol=1e-9)
    assert pm.stats["evaluations"] > 0
    with pytest.raises(ValueError, match="positive"):
        pm.map(x, u, 0.0)
    with pytest.raises(ValueError, match=r"x: expected shape \(6,\)"):
        pm.map(x[:3], u, h)
    with pytest.raises(ValueError, match="method"):
        armopt.PeriodMap(model, method="rk4")


def test_period_map_gives_design_tvlqr_jacobians():
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    d["transcription"]["intervals"] = 10
    d["duration"] = 1.0
    d["final_state"] = [0.5, 0.0, 0.5, 0, 0, 0]
    plan = armopt.optimize(d)
    assert plan.success
    ref = armopt.tracking_reference(plan)
    g = armopt.design_tvlqr(ref)
    pm = armopt.PeriodMap(armopt.Model.load(ARM3))
    for k in (0, 37, ref.ticks - 1):
        _, A, B = pm.jacobians(g.x_ref[k], g.u_ff[k], g.period)
        np.testing.assert_allclose(A, g.A[k], rtol=0, atol=1e-9)
        np.testing.assert_allclose(B, g.B[k], rtol=0, atol=1e-9)


@needs_cli
def test_region_of_attraction_equals_cli():
    model = armopt.Model.load(ARM3)
    r = subprocess.run([CLI, "lqr", "--model", ARM3, "--x", ",".join(map(repr, UP)), "--dt", "0.01",
                        "--q", "10,10,10,1,1,1", "--bounds-u", "10", "--roa", "20", "--seed", "3", "--json"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    roa_cli = json.loads(r.stdout)["roa"]
    d = armopt.lqr(model, UP, q=[10, 10, 10, 1, 1, 1], dt=0.01, bounds_u=10)
    est = armopt.region_of_attraction(model, d, samples=20, seed=3, threads=2)
    assert est.radius == roa_cli["radius"] and est.fraction == roa_cli["fraction"]
    assert est.failed_radius == roa_cli["failed_radius"] and est.failed_fraction == roa_cli["failed_fraction"]
    assert est.reached_max_radius == roa_cli["reached_max_radius"] and est.simulations == roa_cli["simulations"]
    assert 0 < est.radius < np.pi and est.trials and est.trials[0][0] > 0
    opts = armopt.RegionOfAttractionOptions()
    opts.samples, opts.seed, opts.threads = 20, 3, 2
    same = armopt.region_of_attraction(model, d, 10.0, opts)  # explicit bounds, an options object
    assert same.radius == est.radius and same.trials == est.trials
    dev = armopt.final_deviations(model, d, est.radius, options=opts)
    assert dev.shape == (20,) and np.mean(dev < 1e-3) >= 0.95
    dq = armopt.sample_direction(3, 0, 3)
    assert dq.shape == (3,) and np.abs(dq).max() == 1.0
    with pytest.raises(TypeError, match="unexpected keyword argument 'sample'"):
        armopt.region_of_attraction(model, d, sample=5)
    with pytest.raises(ValueError, match="samples must be at least 1"):
        armopt.region_of_attraction(model, d, samples=0)
