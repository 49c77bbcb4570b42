"""track_trajectory (control::track, what `armopt track` runs) from Python gives the command line's
summary, log, gains and report on a problem made here; refusals name the Python keywords."""
import json
import os
import subprocess

import numpy as np
import pytest

import armopt

SRC = os.environ.get("ARMOPT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
CLI = os.environ.get("ARMOPT_CLI")
ARM3 = os.path.join(SRC, "examples", "models", "arm3.json")
needs_cli = pytest.mark.skipif(not CLI, reason="ARMOPT_CLI (the armopt executable) not given")


@pytest.fixture(scope="module")
def plan(tmp_path_factory):
    """A short rest-to-rest problem (2 s, 20 intervals), its optimum and the files the CLI reads."""
    d = tmp_path_factory.mktemp("track")
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        problem = json.load(f)
    problem["model"] = ARM3
    problem["transcription"]["intervals"] = 20
    problem["final_state"] = [1.0, 0.0, 1.0, 0, 0, 0]
    path = d / "problem.json"
    path.write_text(json.dumps(problem))
    r = armopt.optimize(str(path))
    assert r.success
    r.to_csv(d / "traj.csv", duals=False)
    armopt.Model.load(ARM3).with_parameters(densities=[2900, 2800, 2650], friction=0.12).save(d / "plant.json")
    return d, path, d / "traj.csv", r


def same(a, b, where="summary"):
    """Equal JSON values, numbers to 1e-9 relative; wall times (keys with 'seconds') are not compared."""
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), where
        for k in a:
            if "seconds" not in k:
                same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            same(x, y, f"{where}[{i}]")
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, rel=1e-9, abs=1e-12), where
    else:
        assert a == b, where


def cli_track(d, problem, traj, *extra):
    out, summary = d / "cli_log.csv", d / "cli_summary.json"
    r = subprocess.run([CLI, "track", "--problem", str(problem), "--traj", str(traj), "--out", str(out),
                        "--summary", str(summary), *extra], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with open(summary) as f:
        return json.load(f), out.read_bytes(), r.stdout


def timeless(report):
    # The first line and the Monte Carlo line carry wall times.
    return [line for line in report.splitlines()[1:] if not line.startswith("Monte Carlo:")]


CASES = {
    "tvlqr": ([], {}),
    "pd_noise_delay": (["--controller", "pd", "--kp", "40", "--kd", "8", "--noise-q", "1e-3", "--noise-qd", "1e-2",
                        "--seed", "3", "--delay", "1"],
                       dict(controller="pd", kp=40, kd=8, sigma_q=1e-3, sigma_qd=1e-2, seed=3, delay=1)),
    "lqr_weights": (["--controller", "lqr", "--q", "50,50,50,1,1,1", "--r", "2", "--hold", "0.5", "--rate", "50"],
                    dict(controller="lqr", q=[50, 50, 50, 1, 1, 1], r=2, hold=0.5, rate=50)),
    "sense_q_kalman": (["--sense", "q", "--noise-q", "1e-3", "--delay", "1", "--seed", "2", "--kalman-sigma-u", "1.5",
                        "--plant", "PLANT"],
                       dict(sense="q", sigma_q=1e-3, delay=1, seed=2, kalman_sigma_u=1.5, plant="PLANT")),
    "tvlqr_qf_plant_monte_carlo": (["--qf", "200", "--monte-carlo", "4", "--spread", "density=0.05,friction=0.1",
                                    "--threads", "2", "--seed", "5", "--plant", "PLANT"],
                                   dict(qf=200, monte_carlo=4, spread={"density": 0.05, "friction": 0.1},
                                        threads=2, seed=5, plant="PLANT")),
}


@needs_cli
@pytest.mark.parametrize("case", sorted(CASES))
def test_track_trajectory_equals_cli(plan, case):
    d, problem, traj, _ = plan
    extra, kw = CASES[case]
    plant = str(d / "plant.json")
    extra = [plant if a == "PLANT" else a for a in extra]
    kw = {k: (plant if v == "PLANT" else v) for k, v in kw.items()}
    s_cli, log_cli, out_cli = cli_track(d, problem, traj, *extra)
    r = armopt.track_trajectory(str(problem), str(traj), **kw)
    same(r.summary, s_cli)
    assert r.summary["final_error"] == s_cli["final_error"]  # the same code: the same bits
    r.to_csv(d / "py_log.csv")
    assert (d / "py_log.csv").read_bytes() == log_cli
    assert timeless(r.report()) == timeless(out_cli)
    assert r.controller == s_cli["controller"] and r.success == s_cli["success"]
    assert r.nominal.final_error == s_cli["final_error"]
    if "monte_carlo" in kw:
        assert r.monte_carlo.parameters.shape == (4, 4) and r.plant_source == "spread"
        assert r.summary["success_rate"] == s_cli["success_rate"]
    else:
        assert r.monte_carlo is None


@needs_cli
def test_track_trajectory_gains_and_plan_forms(plan):
    d, problem, traj, opt = plan
    gains_cli = d / "cli_gains.csv"
    s_cli, _, _ = cli_track(d, problem, traj, "--gains-out", str(gains_cli))
    r = armopt.track_trajectory(opt)  # the OptimizeResult itself: its problem and trajectory
    same(r.summary, s_cli)
    r.write_gains(d / "py_gains.csv")
    assert (d / "py_gains.csv").read_bytes() == gains_cli.read_bytes()
    assert r.gains.K.shape == (200, 3, 6) and r.reference.ticks == 200
    with open(problem) as f:
        as_dict = json.load(f)
    same(armopt.track_trajectory(as_dict, opt).summary, s_cli)
    # the gains are those design_tvlqr makes along the same reference
    g = armopt.design_tvlqr(armopt.tracking_reference(opt))
    np.testing.assert_array_equal(g.K, r.gains.K)


def without_clock(j):
    """The MPC summary without what the wall clock decides (keys with 'seconds', real_time)."""
    return {k: v for k, v in j.items() if "seconds" not in k and k != "real_time"}


@needs_cli
def test_track_trajectory_mpc_equals_cli(plan):
    # The iteration budget makes the re-solves reproducible; a 0.25 s horizon keeps it to seconds.
    # 2.5 s at 20 Hz: re-solves at 0, 0.05, ..., 2.5 s (51).
    d, problem, traj, opt = plan
    extra = ["--controller", "mpc", "--mpc-rate", "20", "--horizon", "0.25", "--mpc-budget", "iterations",
             "--mpc-iterations", "8", "--hold", "0.5"]
    s_cli, log_cli, out_cli = cli_track(d, problem, traj, *extra)
    r = armopt.track_trajectory(str(problem), str(traj), controller="mpc", mpc_rate=20, horizon=0.25,
                                mpc_budget="iterations", mpc_iterations=8, hold=0.5)
    assert r.controller == "mpc" and r.gains is None
    same(without_clock(r.summary["mpc"]), without_clock(s_cli["mpc"]), "summary.mpc")
    same(without_clock(r.mpc), without_clock(s_cli["mpc"]), "mpc")
    same({k: v for k, v in r.summary.items() if k != "mpc"}, {k: v for k, v in s_cli.items() if k != "mpc"})
    assert r.mpc["ticks"] == 51 and r.mpc["budget"] == "iterations" and r.mpc["max_iterations"] == 8
    assert r.mpc["iterations"]["total"] == s_cli["mpc"]["iterations"]["total"] > 0
    assert r.mpc["overruns"] == s_cli["mpc"]["overruns"]
    for key in ("median", "p95", "max"):
        assert 0 < r.mpc["solve_seconds"][key] <= r.mpc["solve_seconds"]["max"]
    r.to_csv(d / "py_mpc_log.csv")
    assert (d / "py_mpc_log.csv").read_bytes() == log_cli
    clocked = ("MPC ", "  solve time", "  CPU time", "  overruns")
    assert [x for x in timeless(r.report()) if not x.startswith(clocked)] == \
        [x for x in timeless(out_cli) if not x.startswith(clocked)]
    assert armopt.track_trajectory(opt).mpc is None


def test_track_trajectory_refusals(plan):
    d, problem, traj, opt = plan
    with pytest.raises(ValueError, match="mpc_rate, horizon, mpc_budget and mpc_iterations belong to controller mpc"):
        armopt.track_trajectory(opt, horizon=0.5)
    with pytest.raises(ValueError, match="mpc_budget: .* is neither wall-clock nor iterations"):
        armopt.track_trajectory(opt, controller="mpc", mpc_budget="fast")
    with pytest.raises(ValueError, match="threads 2: MPC runs its Monte Carlo plants serially"):
        armopt.track_trajectory(opt, controller="mpc", monte_carlo=2, threads=2)
    with pytest.raises(ValueError, match="sigma_q and sigma_qd must be >= 0"):
        armopt.track_trajectory(opt, sigma_q=-1)
    with pytest.raises(ValueError, match="^q and r weigh"):
        armopt.track_trajectory(opt, controller="pd", q=1)
    with pytest.raises(ValueError, match="spread and from_fit describe the Monte Carlo plants: give monte_carlo"):
        armopt.track_trajectory(opt, spread={"density": 0.1})
    with pytest.raises(ValueError, match="spread: unknown key"):
        armopt.track_trajectory(opt, monte_carlo=2, spread={"mass": 0.1})
    with pytest.raises(ValueError, match="trajectory: a problem needs"):
        armopt.track_trajectory(str(problem))
    with pytest.raises(ValueError, match="trajectory: an OptimizeResult carries"):
        armopt.track_trajectory(opt, str(traj))
    with pytest.raises(ValueError, match="sigma_qd is the velocity sensor's noise; with sense q"):
        armopt.track_trajectory(opt, sense="q", sigma_qd=0.01)
    with pytest.raises(ValueError, match="kalman_sigma_q and kalman_sigma_u tune the Kalman filter of sense q"):
        armopt.track_trajectory(opt, kalman_sigma_u=1.0)
    with pytest.raises(ValueError, match=r"q: expected 6 diagonal entries"):
        armopt.track_trajectory(opt, q=[1, 2])
    with pytest.raises(TypeError):
        armopt.track_trajectory(opt, plant=3)
    pd = armopt.track_trajectory(opt, controller="pd")
    assert pd.gains is None
    with pytest.raises(ValueError, match="write_gains: this run has no TVLQR gains"):
        pd.write_gains(d / "g.csv")
    with pytest.raises(ValueError, match=r"write_gains .*\.csv or a \.json"):
        armopt.track_trajectory(opt).write_gains(d / "g.txt")
