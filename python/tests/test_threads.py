"""optimize and MPC runs from several Python threads take turns on armopt.ipopt_lock (Ipopt with
Debian's sequential MUMPS is not thread-safe) and give the results of running one after the other.
The lock is seen held and waited for (ipopt_lock.locked(), .waiting): no wall-clock is measured."""
import json
import os
import threading
import time

import numpy as np
import pytest

import armopt

SRC = os.environ.get("ARMOPT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
ARM3 = os.path.join(SRC, "examples", "models", "arm3.json")
LOCK = armopt.ipopt_lock


def problem(final):
    with open(os.path.join(SRC, "examples", "problems", "min_torque.json")) as f:
        d = json.load(f)
    d["model"] = ARM3
    d["transcription"]["intervals"] = 12
    d["duration"] = 1.0
    d["final_state"] = final
    return d


PROBLEMS = [problem([0.5, 0.0, 0.5, 0, 0, 0]), problem([-0.4, 0.3, 0.2, 0, 0, 0])]


def without_clock(summary):
    """The summary without wall times (keys naming seconds), which differ from run to run."""
    if isinstance(summary, dict):
        return {k: without_clock(v) for k, v in summary.items() if "seconds" not in k}
    if isinstance(summary, list):
        return [without_clock(v) for v in summary]
    return summary


def same_solution(a, b):
    assert without_clock(a.summary) == without_clock(b.summary)
    for name in ("t", "q", "qd", "u"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)


def wait_until(condition, what):
    """Polls a condition that must come true (a deadline only to fail instead of hanging)."""
    deadline = time.monotonic() + 300
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"still waiting for {what}")
        time.sleep(0.005)


def run_in_threads(calls):
    out = [None] * len(calls)

    def run(i):
        out[i] = calls[i]()

    threads = [threading.Thread(target=run, args=(i,)) for i in range(len(calls))]
    for t in threads:
        t.start()
    return threads, out


def test_the_lock_is_free_and_reentrant():
    assert not LOCK.locked() and LOCK.waiting == 0
    with LOCK:
        assert LOCK.locked()
        # the holder may call optimize itself (the lock is re-entrant), and acquire it again
        assert armopt.optimize(PROBLEMS[0]).success
        assert LOCK.acquire(blocking=False)
        LOCK.release()
        assert LOCK.locked()
        # another thread cannot take it
        taken = []
        t = threading.Thread(target=lambda: taken.append(LOCK.acquire(blocking=False)))
        t.start()
        t.join()
        assert taken == [False]
    assert not LOCK.locked()
    with pytest.raises(RuntimeError, match="does not hold the lock"):
        LOCK.release()


def test_optimize_threads_wait_for_the_lock_and_give_the_sequential_results():
    sequential = [armopt.optimize(p) for p in PROBLEMS]
    with LOCK:
        threads, out = run_in_threads([lambda p=p: armopt.optimize(p) for p in PROBLEMS])
        wait_until(lambda: LOCK.waiting == 2, "both optimize calls to wait for the lock")
        assert out == [None, None]  # neither can solve while the lock is held here
    for t in threads:
        t.join()
    assert not LOCK.locked() and LOCK.waiting == 0
    for a, b in zip(out, sequential):
        same_solution(a, b)
    # free to contend among themselves: four calls at once, each the sequential result
    threads, out = run_in_threads([lambda p=p: armopt.optimize(p) for p in PROBLEMS * 2])
    for t in threads:
        t.join()
    for a, b in zip(out, sequential * 2):
        same_solution(a, b)


def test_an_mpc_run_shares_the_lock_and_other_controllers_do_not_take_it():
    plan = armopt.optimize(PROBLEMS[0])
    mpc = dict(controller="mpc", mpc_rate=20, horizon=0.25, mpc_budget="iterations", mpc_iterations=5, hold=0.2)
    alone = armopt.track_trajectory(plan, **mpc)
    tvlqr_alone = armopt.track_trajectory(plan, hold=0.2)
    with LOCK:
        threads, out = run_in_threads([lambda: armopt.track_trajectory(plan, **mpc),
                                       lambda: armopt.optimize(PROBLEMS[1])])
        wait_until(lambda: LOCK.waiting == 2, "the MPC run and the optimize call to wait for the lock")
        assert out == [None, None]
        # a TVLQR run solves no NLP: another thread finishes it while the lock is held here
        other, tvlqr = run_in_threads([lambda: armopt.track_trajectory(plan, hold=0.2)])
        other[0].join(timeout=300)
        assert not other[0].is_alive() and tvlqr[0] is not None
        assert out == [None, None] and LOCK.waiting == 2
    for t in threads:
        t.join()
    assert without_clock(out[0].summary) == without_clock(alone.summary)
    assert without_clock(out[0].mpc) == without_clock(alone.mpc)
    same_solution(out[1], armopt.optimize(PROBLEMS[1]))
    assert without_clock(tvlqr[0].summary) == without_clock(tvlqr_alone.summary)
