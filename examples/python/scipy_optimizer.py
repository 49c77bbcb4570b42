#!/usr/bin/env python3
"""A user's own optimizer over armopt's differentiable step: scipy.optimize.minimize (SLSQP) moves
the default arm from hanging at rest to the pose (pi/2, -pi/4, 0) at rest in 2 s with the least
effort, as examples/custom_optimizer.cpp does with NLopt.

Single shooting: 8 piecewise-constant torque segments (24 numbers), 25 RK4 steps x+ = Phi(x, u, h)
per segment, and the exact gradient of x(T) by the chain rule through the step Jacobians
(DifferentiableStep(method="jet").step_jacobian): S = dx/dtheta is carried along, S <- Phi_x S,
and each step adds Phi_u to its own segment's columns. The gradient is checked against central
differences first.

    PYTHONPATH=build/release/python python3 examples/python/scipy_optimizer.py
"""
import numpy as np
import scipy.optimize

import armopt

SEGMENTS, STEPS, T = 8, 25, 2.0
model = armopt.Model.default_arm()
step = armopt.DifferentiableStep(model, method="jet")
x0 = np.array([0, -np.pi / 2, 0, 0, 0, 0])
target = np.array([np.pi / 2, -np.pi / 4, 0, 0, 0, 0])
h = T / (SEGMENTS * STEPS)
bound = np.tile([20.0, 40.0, 15.0], SEGMENTS)


def final_state(theta, with_jacobian=True):
    """x(T) and dx(T)/dtheta (6 x 24)."""
    x, S = x0.copy(), np.zeros((6, 3 * SEGMENTS))
    for s in range(SEGMENTS):
        u = theta[3 * s:3 * s + 3]
        for _ in range(STEPS):
            if with_jacobian:
                x, Px, Pu = step.step_jacobian(x, u, h)
                S = Px @ S
                S[:, 3 * s:3 * s + 3] += Pu
            else:
                x = step.step(x, u, h)
    return x, S


def effort(theta):
    return theta @ theta * (T / SEGMENTS), 2 * theta * (T / SEGMENTS)


def main():
    theta0 = np.zeros(3 * SEGMENTS)
    rng = np.random.default_rng(0)
    probe = rng.uniform(-5, 5, theta0.size)
    _, S = final_state(probe)
    d = 1e-6
    S_fd = np.column_stack([(final_state(probe + d * e, False)[0] - final_state(probe - d * e, False)[0]) / (2 * d)
                            for e in np.eye(probe.size)])
    print(f"gradient check: |S - central differences| / |S| = {np.linalg.norm(S - S_fd) / np.linalg.norm(S):.1e}")

    cache = {}

    def shoot(theta):
        key = theta.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = final_state(theta)
        return cache[key]

    constraint = {"type": "eq", "fun": lambda th: shoot(th)[0] - target, "jac": lambda th: shoot(th)[1]}
    res = scipy.optimize.minimize(effort, theta0, jac=True, method="SLSQP", constraints=[constraint],
                                  bounds=list(zip(-bound, bound)), options={"maxiter": 500, "ftol": 1e-12})
    xT, _ = final_state(res.x, False)
    print(f"SLSQP: {res.message} after {res.nit} iterations")
    print(f"  effort J = {res.fun:.6f} N^2 m^2 s, |x(T) - target|_max = {np.abs(xT - target).max():.1e}")
    for s in range(SEGMENTS):
        print(f"  [{s * T / SEGMENTS:4.2f}, {(s + 1) * T / SEGMENTS:4.2f})  u = {np.round(res.x[3 * s:3 * s + 3], 3)}")
    # the same torques through the adaptive integrator: the RK4 grid's own error
    times = np.arange(SEGMENTS) * T / SEGMENTS
    log = armopt.simulate(model, x0, T, 1.0 / T, inputs=(times, res.x.reshape(SEGMENTS, 3)))
    replay = np.concatenate([log.q[-1], log.qd[-1]])
    print(f"  replayed by DOPRI5: |x(T) - target|_max = {np.abs(replay - target).max():.1e}")
    return 0 if res.success and np.abs(xT - target).max() < 1e-6 else 1


if __name__ == "__main__":
    raise SystemExit(main())
