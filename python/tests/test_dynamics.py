"""Dynamics bindings: values against the independent NumPy reference (reference.py), shapes,
the differentiable step against differences made here, and refusals of bad input."""
import json
import os

import numpy as np
import pytest

import armopt
from reference import Arm, random_model

SRC = os.environ.get("ARMOPT_SOURCE_DIR", os.path.join(os.path.dirname(__file__), "..", ".."))
ARM3 = os.path.join(SRC, "examples", "models", "arm3.json")


def rel(a, b):
    return np.linalg.norm(np.asarray(a) - np.asarray(b)) / max(np.linalg.norm(b), 1e-300)


@pytest.mark.parametrize("n", [1, 2, 3, 4, 6])
def test_forward_and_constraint_dynamics_equal_reference(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        d = random_model(rng, n)
        model, ref = armopt.Model.from_json(json.dumps(d)), Arm(d)
        q, qd, u = rng.uniform(-3, 3, n), rng.uniform(-2, 2, n), rng.uniform(-5, 5, n)
        qdd, f, r = ref.forward(q, qd, u)
        assert rel(armopt.forward_dynamics(model, q, qd, u), qdd) < 1e-12
        c = armopt.constraint_dynamics(model, q, qd, u)
        assert c.qdd.shape == (n,) and c.f.shape == (n, 3) and c.r.shape == (n, 2)
        assert rel(c.qdd, qdd) < 1e-12
        assert rel(c.f, f) < 1e-12
        assert rel(c.r, r) < 1e-12
        assert rel(armopt.inverse_dynamics(model, q, qd, qdd), ref.rnea(q, qd, qdd)[0]) < 1e-12
        assert rel(armopt.mass_matrix(model, q), ref.mass_matrix(q)) < 1e-12


def test_default_arm_matches_file_and_reference():
    m = armopt.Model.load(ARM3)
    assert m.nq == 3 and m.nx == 6
    np.testing.assert_array_equal(m.densities, [2700.0] * 3)
    np.testing.assert_array_equal(m.friction, [0.2])
    assert armopt.Model.from_json(m.to_json()).to_json() == m.to_json()
    ref = Arm(m.to_dict())
    q, qd, u = [0.1, -1.2, 0.4], [0.3, -0.2, 0.5], [1.0, -2.0, 0.5]
    assert rel(armopt.forward_dynamics(m, q, qd, u), ref.forward(np.array(q), np.array(qd), np.array(u))[0]) < 1e-12


def test_with_parameters_is_a_changed_copy():
    m = armopt.Model.default_arm()
    m2 = m.with_parameters(densities=[2970.0, 2700.0, 1000.0], friction=0.35)
    np.testing.assert_array_equal(m.densities, [2700.0] * 3)
    np.testing.assert_array_equal(m2.densities, [2970.0, 2700.0, 1000.0])
    np.testing.assert_array_equal(m2.friction, [0.35])
    np.testing.assert_array_equal(m.with_parameters(friction=[0.1, 0.2, 0.3]).friction, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(m.with_parameters(friction=np.float32(0.5)).friction, [0.5])
    np.testing.assert_array_equal(m.with_parameters(friction=np.int64(1)).friction, [1.0])
    ref = Arm(m2.to_dict())
    q, qd, u = np.array([0.3, 0.2, -0.1]), np.array([1.0, 0.0, -1.0]), np.zeros(3)
    assert rel(armopt.forward_dynamics(m2, q, qd, u), ref.forward(q, qd, u)[0]) < 1e-12
    with pytest.raises(ValueError, match="density"):
        m.with_parameters(densities=[-1.0, 2700, 2700])
    with pytest.raises(ValueError, match="friction"):
        m.with_parameters(friction=[0.1, 0.2])


def test_energy_and_kinematics():
    m = armopt.Model.default_arm()
    ref = Arm(m.to_dict())
    q, qd = np.array([0.4, -0.3, 0.8]), np.array([0.5, -1.0, 2.0])
    e = armopt.energy(m, q, qd)
    kinetic, potential = e
    assert kinetic == pytest.approx(0.5 * qd @ ref.mass_matrix(q) @ qd, rel=1e-12)
    assert float(e) == pytest.approx(kinetic + potential)
    assert armopt.kinetic_energy(m, q, qd) == kinetic and armopt.potential_energy(m, q) == potential
    k = armopt.forward_kinematics(m, q)
    assert k.rotations.shape == (3, 3, 3) and k.positions.shape == (3, 3) and k.angular_velocities is None
    # potential energy from the positions: sum m g z
    assert potential == pytest.approx(sum(mi * 9.81 * p[2] for mi, p in zip(m.masses, k.positions)), rel=1e-12)
    for R in k.rotations:
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-14)
    np.testing.assert_allclose(armopt.body_point(m, q, 2, [0, 0, 0]), k.positions[2], atol=1e-15)
    tip = armopt.body_point(m, q, 2, [0, 0.2, 0])
    np.testing.assert_allclose(tip, k.positions[2] + k.rotations[2] @ [0, 0.2, 0], atol=1e-15)
    kv = armopt.forward_kinematics(m, q, qd)
    assert kv.angular_velocities.shape == (3, 3) and kv.velocities.shape == (3, 3)
    with pytest.raises(IndexError):
        armopt.body_point(m, q, 3, [0, 0, 0])


def central_jacobian(fun, z, h=1e-6):
    cols = []
    for j in range(z.size):
        dz = np.zeros_like(z)
        dz[j] = h * max(1.0, abs(z[j]))
        cols.append((fun(z + dz) - fun(z - dz)) / (2 * dz[j]))
    return np.column_stack(cols)


@pytest.mark.parametrize("method", ["jet", "central", "forward", "jet-direct"])
def test_step_jacobians_equal_differences(method):
    m = armopt.Model.default_arm()
    s = armopt.DifferentiableStep(m, method=method)
    assert (s.nq, s.nx, s.nu, s.np) == (3, 6, 3, 4) and s.method == method
    rng = np.random.default_rng(7)
    tol = 1e-4 if method == "forward" else 1e-7
    for _ in range(5):
        x, u, h = rng.uniform(-1, 1, 6), rng.uniform(-3, 3, 3), 0.01
        xdot, A, B = s.jacobian(x, u)
        assert A.shape == (6, 6) and B.shape == (6, 3)
        np.testing.assert_allclose(xdot, s.f(x, u), rtol=1e-13, atol=1e-13)
        assert rel(A, central_jacobian(lambda z: s.f(z, u), x)) < tol
        assert rel(B, central_jacobian(lambda z: s.f(x, z), u)) < tol
        xn, Px, Pu, Pp = s.step_jacobian(x, u, h, parameters=True)
        np.testing.assert_allclose(xn, s.step(x, u, h), rtol=1e-13, atol=1e-13)
        assert rel(Px, central_jacobian(lambda z: s.step(z, u, h), x)) < tol
        assert rel(Pu, central_jacobian(lambda z: s.step(x, z, h), u)) < tol
        p0 = s.nominal_parameters()

        def with_p(p):
            s.parameters = p
            return s.step(x, u, h)
        Pp_fd = central_jacobian(with_p, p0.copy())
        s.parameters = p0
        assert rel(Pp, Pp_fd) < tol
        assert len(s.step_jacobian(x, u, h)) == 3
        # f and the step of a changed p are those of the changed model
        p = p0 * np.array([1.1, 0.9, 1.2, 2.0])
        s.parameters = p
        m2 = m.with_parameters(densities=p[:3], friction=p[3])
        np.testing.assert_allclose(s.f(x, u)[3:], armopt.forward_dynamics(m2, x[:3], x[3:], u), rtol=1e-13, atol=1e-13)
        s.parameters = p0
        xd, P = s.parameter_jacobian(x, u)
        assert P.shape == (6, 4)


def test_step_keeps_its_model_alive():
    s = armopt.DifferentiableStep(armopt.Model.default_arm())
    import gc
    gc.collect()
    assert s.f(np.zeros(6), np.zeros(3)).shape == (6,)
    assert s.model.nq == 3


def test_lists_accepted_arrays_not_copied():
    m = armopt.Model.default_arm()
    a = armopt.forward_dynamics(m, [0, 0, 0], (0, 0, 0), np.zeros(3, dtype=np.int64))
    assert a.dtype == np.float64 and a.shape == (3,)
    # a strided view is accepted (copied), same values
    big = np.zeros((3, 2))
    np.testing.assert_array_equal(armopt.forward_dynamics(m, big[:, 0], big[:, 1], np.zeros(3)), a)


BAD = [
    ([0.0, 0.0], ValueError, r"q: expected shape \(3,\), got \(2,\)"),
    (np.zeros((3, 1)), ValueError, r"q: expected shape \(3,\), got \(3, 1\)"),
    (np.zeros((1, 3)), ValueError, r"shape"),
    (np.float64(1.0), ValueError, r"shape"),
    ([0.0, np.nan, 0.0], ValueError, r"q: entry 1 is NaN"),
    ([0.0, np.inf, 0.0], ValueError, r"q: entry 1 is infinite"),
    ("abc", TypeError, r"q: expected"),
    (None, TypeError, r"q: expected"),
    ({"a": 1}, TypeError, r"q: expected"),
    (np.array([1j, 0, 0]), TypeError, r"q: expected"),
    (["a", "b", "c"], TypeError, r"q: expected"),
    (np.array(["1", "2", "3"]), TypeError, r"q: expected"),
]


@pytest.mark.parametrize("q,error,message", BAD)
def test_bad_input_raises(q, error, message):
    m = armopt.Model.default_arm()
    z = np.zeros(3)
    for call in (lambda: armopt.forward_dynamics(m, q, z, z), lambda: armopt.constraint_dynamics(m, q, z, z),
                 lambda: armopt.inverse_dynamics(m, q, z, z), lambda: armopt.mass_matrix(m, q),
                 lambda: armopt.energy(m, q, z), lambda: armopt.forward_kinematics(m, q)):
        with pytest.raises(error, match=message):
            call()


def test_bad_step_and_model_input():
    m = armopt.Model.default_arm()
    s = armopt.DifferentiableStep(m)
    with pytest.raises(ValueError, match=r"x: expected shape \(6,\)"):
        s.f(np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match=r"u: expected shape \(3,\)"):
        s.step_jacobian(np.zeros(6), np.zeros(4), 0.01)
    with pytest.raises(ValueError, match="parameters"):
        s.parameters = np.zeros(3)
    with pytest.raises(ValueError, match="h: "):
        s.step(np.zeros(6), np.zeros(3), float("nan"))
    with pytest.raises(ValueError, match="h: "):
        s.step_jacobian(np.zeros(6), np.zeros(3), 0.0)
    with pytest.raises(ValueError):
        armopt.DifferentiableStep(m, method="magic")
    with pytest.raises(TypeError):
        armopt.DifferentiableStep(None)
    with pytest.raises(TypeError):
        armopt.forward_dynamics("arm3.json", np.zeros(3), np.zeros(3), np.zeros(3))
    with pytest.raises(ValueError, match="no_such_model.json"):
        armopt.Model.load("no_such_model.json")
    with pytest.raises(ValueError, match="gravity"):
        armopt.Model.from_json('{"friction": 0.1, "links": []}')
    with pytest.raises(ValueError):
        armopt.Model.from_json("{not json")
    with pytest.raises(TypeError):
        armopt.Model.load(3)


def test_model_errors_name_the_key():
    d = json.loads(armopt.Model.default_arm().to_json())
    d["links"][1]["size"][0] = -0.06
    with pytest.raises(ValueError, match=r"links\[1\]\.size\[0\] \(link 2\): must be positive"):
        armopt.Model.from_json(json.dumps(d))
    assert armopt.Model.from_json(armopt.Model.default_arm().to_dict()).nq == 3


def test_stubs_and_docstrings_cover_the_module():
    import re
    import armopt._armopt as ext
    stub = open(os.path.join(os.path.dirname(armopt.__file__), "_armopt.pyi")).read()
    stubbed = {a or b for a, b in re.findall(r"^(?:(?:def|class) (\w+)|(\w+): )", stub, re.M)}  # and attributes
    public = {n for n in dir(ext) if not n.startswith("_")}
    assert public == stubbed, (public - stubbed, stubbed - public)
    for name in public:
        assert getattr(ext, name).__doc__, name
        assert hasattr(armopt, name), name
