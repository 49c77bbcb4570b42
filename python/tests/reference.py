"""An independent reference for the tests: the arm's dynamics by a world-frame recursive
Newton-Euler algorithm written here in NumPy from docs/formats.md's conventions alone (it shares
no code with armopt), and random models in the JSON format."""
import numpy as np


def rot(axis, angle):
    """Rodrigues' rotation about a unit axis."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def reaction_basis(axis):
    """S of docs/formats.md (Tables)."""
    for i, pair in ((2, (0, 1)), (0, (1, 2)), (1, (2, 0))):
        e = np.zeros(3)
        e[i] = 1
        if np.allclose(np.abs(axis), e, atol=0, rtol=0):
            return np.eye(3)[:, pair]
    c = np.zeros(3)
    c[np.argmin(np.abs(axis))] = 1
    e1 = np.cross(axis, c)
    e1 /= np.linalg.norm(e1)
    return np.column_stack([e1, np.cross(axis, e1)])


class Arm:
    """The model dict (docs/formats.md) as arrays."""

    def __init__(self, d):
        links = d["links"]
        self.n = len(links)
        self.g = d["gravity"]
        fr = np.atleast_1d(np.asarray(d["friction"], float))
        self.k = np.full(self.n, fr[0]) if fr.size == 1 else fr
        self.axis = [np.asarray(l["axis"], float) / np.linalg.norm(l["axis"]) for l in links]
        self.a = [np.asarray(l["a"], float) for l in links]
        self.b = [np.asarray(l["b"], float) for l in links]
        self.pin = [np.asarray(l.get("pin", l["a"]), float) for l in links]
        self.m, self.J = [], []
        for l in links:
            s = np.asarray(l["size"], float)
            m = l["density"] * s.prod()
            self.m.append(m)
            self.J.append(m / 12 * np.diag([s[1]**2 + s[2]**2, s[0]**2 + s[2]**2, s[0]**2 + s[1]**2]))

    def rnea(self, q, qd, qdd, gravity=True, friction=True):
        """Torques u and the joint loads (f_i, r_i in frame i-1) for accelerations qdd."""
        n = self.n
        R_prev, o_prev = np.eye(3), np.zeros(3)
        w_prev, al_prev = np.zeros(3), np.zeros(3)
        acc_prev = np.array([0, 0, self.g if gravity else 0.0])  # gravity as a base acceleration
        R, o, j, z, w, al, acc, Rp = [], [], [], [], [], [], [], []
        for i in range(n):
            Ri = R_prev @ rot(self.axis[i], q[i])
            ji = o_prev + R_prev @ self.a[i]
            zi = R_prev @ self.axis[i]
            oi = ji + Ri @ self.b[i]
            wi = w_prev + zi * qd[i]
            ali = al_prev + zi * qdd[i] + np.cross(w_prev, zi * qd[i])
            d = ji - o_prev
            aj = acc_prev + np.cross(al_prev, d) + np.cross(w_prev, np.cross(w_prev, d))
            e = oi - ji
            ai = aj + np.cross(ali, e) + np.cross(wi, np.cross(wi, e))
            R.append(Ri), o.append(oi), j.append(ji), z.append(zi), w.append(wi), al.append(ali)
            acc.append(ai), Rp.append(R_prev)
            R_prev, o_prev, w_prev, al_prev, acc_prev = Ri, oi, wi, ali, ai
        u, f, r = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 2))
        f_next, n_next, j_next = np.zeros(3), np.zeros(3), np.zeros(3)
        for i in reversed(range(n)):
            Iw = R[i] @ self.J[i] @ R[i].T
            F = self.m[i] * acc[i]
            N = Iw @ al[i] + np.cross(w[i], Iw @ w[i])
            fi = F + f_next
            ni = N + np.cross(o[i] - j[i], F) + n_next + np.cross(j_next - j[i], f_next)
            u[i] = z[i] @ ni + (self.k[i] * qd[i] if friction else 0.0)
            pin = o[i - 1] + Rp[i] @ self.pin[i] if i > 0 else self.pin[i]
            n_pin = ni + np.cross(j[i] - pin, fi)
            f[i] = Rp[i].T @ fi
            r[i] = reaction_basis(self.axis[i]).T @ (Rp[i].T @ n_pin)
            f_next, n_next, j_next = fi, ni, j[i]
        return u, f, r

    def mass_matrix(self, q):
        zero = np.zeros(self.n)
        return np.column_stack([self.rnea(q, zero, e, gravity=False, friction=False)[0] for e in np.eye(self.n)])

    def forward(self, q, qd, u):
        """qdd and the loads at the solved qdd."""
        b = self.rnea(q, qd, np.zeros(self.n))[0]
        qdd = np.linalg.solve(self.mass_matrix(q), u - b)
        _, f, r = self.rnea(q, qd, qdd)
        return qdd, f, r


def random_model(rng, n):
    """A random chain of n links: random unit axes, offsets, sizes, densities, pins, friction."""
    links = []
    for _ in range(n):
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        a = rng.uniform(-0.3, 0.3, 3)
        links.append({"density": float(rng.uniform(500, 5000)), "size": list(rng.uniform(0.05, 0.5, 3)),
                      "axis": list(axis), "a": list(a), "b": list(rng.uniform(-0.3, 0.3, 3)),
                      "pin": list(a + rng.uniform(-0.2, 0.2) * axis)})
    return {"name": "random", "gravity": 9.81, "friction": list(rng.uniform(0, 0.5, n)), "links": links}
