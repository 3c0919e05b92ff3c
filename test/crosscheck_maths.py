"""The independent maths of the cross-check of the pure control code against /work/shared/seed-notes.md.

Every formula below ("ref_*") was written from the notes, not from the project's modules, and is
compared with the project's functions and strategies at many seeded random states, references and
gains. Where the maths is exact the tolerance is 1e-9 relative; where a derivative is taken by
central finite differences (to check the notes' formulas themselves, e.g. that (9) really turns
(4) into the chained form) the tolerance is 1e-6 relative.

Equations covered: (4), (8)-(9), (14)-(15) with alpha1/alpha2, (21)-(24) and the chained
references, (28)-(30), (35)-(37), (42)-(44), (51)-(52), Proposition 1 (48)-(50), (58)-(59),
(60)-(64), (67), (70)-(73) and eta4, (82)-(88).

The checks are the ``test_crosscheck_*.py`` modules, one per section of the chapter; this module
holds what several of them use: the comparison (which records the largest relative difference
per check), the car model (4), the chained form (8)-(9), the path chained form (15) with
alpha1/alpha2, the flat-output references (21)-(24) and the goal frame.
"""
from __future__ import annotations

import math

import numpy as np

from car_control.reference.types import FlatOutputSample

REL = 1e-9      # exact maths
FD_REL = 1e-6   # central finite differences
N_RANDOM = 60


#: largest relative difference seen per check (printed by ``python test/crosscheck_maths.py``)
MAX_REL_DIFF: dict[str, float] = {}


def close(a, b, rel=REL, abs_=1e-12, what=""):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    diff = np.abs(a - b)
    scale = np.maximum(np.maximum(np.abs(a), np.abs(b)), 1e-300)
    key = what.split(" step ")[0].split(" call ")[0]
    MAX_REL_DIFF[key] = max(MAX_REL_DIFF.get(key, 0.0), float(np.max(diff / scale)))
    return bool(np.all(diff <= rel * np.maximum(np.abs(a), np.abs(b)) + abs_))


def assert_close(a, b, rel=REL, abs_=1e-12, what=""):
    assert close(a, b, rel, abs_, what), f"{what}: {np.asarray(a)!r} != {np.asarray(b)!r}"


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def ref_model(q, v, ell):
    """(4) rear-wheel drive."""
    x, y, th, ph = q
    return np.array([math.cos(th) * v[0], math.sin(th) * v[0], math.tan(ph) / ell * v[0], v[1]])


def ref_chained(q, ell):
    """(8)."""
    x, y, th, ph = q
    return np.array([x, math.tan(ph) / (ell * math.cos(th) ** 3), math.tan(th), y])


def ref_chained_to_car(u1, u2, th, ph, ell):
    """(9)."""
    v1 = u1 / math.cos(th)
    v2 = (-3.0 * math.sin(th) * math.sin(ph) ** 2 * u1 / (ell * math.cos(th) ** 2)
          + ell * math.cos(th) ** 3 * math.cos(ph) ** 2 * u2)
    return v1, v2


def lie(fun, q, qdot, h=2e-4):
    """d/dt fun(q(t)) for q' = qdot, by a five-point central difference (step h/max(1, |qdot|))."""
    q = np.asarray(q, dtype=float)
    qdot = np.asarray(qdot, dtype=float)
    h = h / max(1.0, float(np.max(np.abs(qdot))))
    F = [np.asarray(fun(q + k * h * qdot), dtype=float) for k in (-2, -1, 1, 2)]
    return (F[0] - 8.0 * F[1] + 8.0 * F[2] - F[3]) / (12.0 * h)


def ddt(fun, t, h=2e-4):
    """d/dt fun(t) by a five-point central difference."""
    F = [np.asarray(fun(t + k * h), dtype=float) for k in (-2, -1, 1, 2)]
    return (F[0] - 8.0 * F[1] + 8.0 * F[2] - F[3]) / (12.0 * h)


def random_car_state(rng, theta_max=1.2, phi_max=1.0):
    return np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), rng.uniform(-theta_max, theta_max),
                     rng.uniform(-phi_max, phi_max)])


class Flat:
    """A random smooth flat output with analytic derivatives (x' > 0 for the chained form)."""

    def __init__(self, rng, direction=1):
        self.a = rng.uniform(-1, 1, 3)
        self.b = rng.uniform(-1, 1, 3)
        self.vx = rng.uniform(0.8, 1.5)
        self.vy = rng.uniform(-0.5, 0.5)
        self.ax = rng.uniform(0.0, 0.25)          # |ax wx| < vx keeps x' > 0
        self.wx = rng.uniform(0.5, 2.0)
        self.ay = rng.uniform(-1.0, 1.0)
        self.wy = rng.uniform(0.5, 2.5)
        self.px, self.py = rng.uniform(0, 6, 2)
        self.direction = direction

    def derivs(self, t):
        sx, cx = math.sin(self.wx * t + self.px), math.cos(self.wx * t + self.px)
        sy, cy = math.sin(self.wy * t + self.py), math.cos(self.wy * t + self.py)
        ax, wx, ay, wy = self.ax, self.wx, self.ay, self.wy
        x = self.a[0] + self.vx * t + ax * sx
        y = self.b[0] + self.vy * t + ay * sy
        return (x, y, self.vx + ax * wx * cx, self.vy + ay * wy * cy, -ax * wx ** 2 * sx, -ay * wy ** 2 * sy,
                -ax * wx ** 3 * cx, -ay * wy ** 3 * cy)

    def sample(self, t):
        return FlatOutputSample(*self.derivs(t), direction=self.direction)


def ref_car_reference(d, ell, direction=1):
    """(21)-(24) from the flat-output derivatives d = (x, y, x', y', x'', y'', x''', y''')."""
    x, y, dx, dy, ddx, ddy, dddx, dddy = d
    v = direction * math.sqrt(dx * dx + dy * dy)
    N = ddy * dx - ddx * dy
    Nd = dddy * dx - dddx * dy
    theta = math.atan2(dy / v, dx / v)
    phi = math.atan(ell * N / v ** 3)
    vd2 = ell * v * (Nd * v ** 2 - 3 * N * (dx * ddx + dy * ddy)) / (v ** 6 + ell ** 2 * N ** 2)
    return x, y, theta, phi, v, vd2


def ref_chained_reference(d):
    """Chained references of the notes: x_d2 = N/x'^3, x_d3 = y'/x', u_d1 = x', u_d2 = (N' x' - 3 N x'')/x'^4."""
    x, y, dx, dy, ddx, ddy, dddx, dddy = d
    N = ddy * dx - ddx * dy
    Nd = dddy * dx - dddx * dy
    return np.array([x, N / dx ** 3, dy / dx, y]), dx, (Nd * dx - 3 * N * ddx) / dx ** 4


def ref_path_x2(s, d, tp, ph, cs, dcs, ell):
    e = 1 - d * cs
    return (-dcs * d * math.tan(tp) - cs * e * (1 + math.sin(tp) ** 2) / math.cos(tp) ** 2
            + e * e * math.tan(ph) / (ell * math.cos(tp) ** 3))


def ref_path_chained(qp, curv, ell):
    s, d, tp, ph = qp
    c, dc, _ = curv(s)
    return np.array([s, ref_path_x2(s, d, tp, ph, c, dc, ell), (1 - d * c) * math.tan(tp), d])


def ref_alphas(qp, curv, ell):
    """alpha1, alpha2 of the notes, with the partials of x2 by central differences."""
    s, d, tp, ph = qp
    c = curv(s)[0]
    e = 1 - d * c

    def x2(q):
        return ref_path_chained(q, curv, ell)[1]

    def partial(i):
        dq = np.zeros(4)
        dq[i] = 1.0
        return float(ddt(lambda a: x2(np.asarray(qp, dtype=float) + a * dq), 0.0))

    a1 = partial(0) + partial(1) * e * math.tan(tp) + partial(2) * (math.tan(ph) * e / (ell * math.cos(tp)) - c)
    a2 = ell * math.cos(tp) ** 3 * math.cos(ph) ** 2 / e ** 2
    return a1, a2


def to_goal_frame(q, goal):
    c, s = math.cos(goal.theta), math.sin(goal.theta)
    dx, dy = q[0] - goal.x, q[1] - goal.y
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap(q[2] - goal.theta), q[3]])


if __name__ == "__main__":   # run every cross-check and print the largest relative difference of each
    import sys
    from pathlib import Path

    import pytest

    here = Path(__file__).resolve().parent
    code = pytest.main(sorted(str(p) for p in here.glob("test_crosscheck_*.py")) + ["-q", "-p", "no:cacheprovider"])
    mod = sys.modules["crosscheck_maths"]   # the copy the tests imported, not this __main__
    print("\n".join(f"{k:45s} {v:.2e}" for k, v in sorted(mod.MAX_REL_DIFF.items())))
    sys.exit(code)
