"""Nonsmooth time-varying feedback (82)-(88).

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control.reference.types import Goal
from car_control.strategies import make_strategy
from car_control.strategies.nonsmooth_time_varying import BacksteppingLaw, sampled_gain
from crosscheck_maths import (
    FD_REL,
    N_RANDOM,
    assert_close,
    ddt,
    lie,
    random_car_state,
    ref_chained,
    ref_chained_to_car,
    to_goal_frame,
)


def f_derivs(t, w):
    """f = (1 - cos w t)/2 and its first three time derivatives."""
    return (0.5 * (1 - math.cos(w * t)), 0.5 * w * math.sin(w * t), 0.5 * w * w * math.cos(w * t),
            -0.5 * w ** 3 * math.sin(w * t))


def ref_g4(fv, lam):
    """Closed forms of the notes for n = 4: g23, g24, g23', g24'."""
    f, fd, fdd = fv[0], fv[1], fv[2]
    l2, l3, l4 = lam
    return (-l3 - l4 * f * f, -l4 * (l3 * f ** 4 + 4 * fd), -2 * l4 * f * fd, -4 * l3 * l4 * f ** 3 * fd - 4 * l4 * fdd)


def ref_xd4(k, fv, x, lam):
    """(83) for n = 4 in the notes' closed form: (x2^d, x3^d)."""
    f, fd = fv[0], fv[1]
    _, l3, l4 = lam
    x2d = -(l3 * f ** 2 + l4 * f ** 4) * x[2] / k - (l3 * l4 * f ** 6 + 4 * l4 * f ** 2 * fd) * x[3] / k ** 2
    return x2d, -l4 * f ** 4 * x[3] / k


def ref_u2_4(k, fv, x, lam):
    """(86) for n = 4 with the closed-form g's."""
    f, fd = fv[0], fv[1]
    g23, g24, g23d, g24d = ref_g4(fv, lam)
    l2 = lam[0]
    G2 = -l2 + f ** 3 * g23
    G3 = f * (l2 * f * g23 + 2 * fd * g23 + f * g23d + f * f * g24) / k
    G4 = f * (l2 * f * g24 + 2 * fd * g24 + f * g24d) / k ** 2
    return G2 * x[1] + G3 * x[2] + G4 * x[3]


def test_backstepping_g_ij_n4_closed_forms():
    rng = np.random.default_rng(81)
    for _ in range(N_RANDOM):
        lam = tuple(rng.uniform(0.2, 3, 3))
        w = rng.uniform(0.3, 3)
        law = BacksteppingLaw(4, lam, w)
        t = rng.uniform(0, 20)
        fv = law.f_derivatives(t)
        assert_close(fv[:4], f_derivs(t, w), what="f derivatives")
        g23, g24, g23d, g24d = ref_g4(fv, lam)
        assert_close((law.g_value(2, 3, fv), law.g_value(2, 4, fv), law.g_value(3, 4, fv)), (g23, g24, -lam[2]),
                     what="g_ij")
        assert_close((law.gdot_value(2, 3, fv), law.gdot_value(2, 4, fv)), (g23d, g24d), what="g_ij'")
        k = rng.choice([-1, 1]) * rng.uniform(0.2, 2)
        x = rng.uniform(-2, 2, 4)
        assert_close(law.references(k, t, list(x)), (*ref_xd4(k, fv, x, lam), 0.0), what="(83)")
        u2 = sum(gm * xj for gm, xj in zip(law.gammas(k, t), x[1:]))
        assert_close(u2, ref_u2_4(k, fv, x, lam), what="(86)")


@pytest.mark.parametrize("n", [3, 4, 5])
def test_backstepping_references_solve_82_and_u2_is_81(n):
    """x_j^d of (83)-(84) satisfy (82) and u2 of (86) is -lambda2 (x2 - x2^d) + d/dt x2^d, with the
    time derivatives along the chained system (u1 = k f) taken by central differences."""
    rng = np.random.default_rng(90 + n)
    for _ in range(20):
        lam = rng.uniform(0.3, 2.5, n - 1)
        w = rng.uniform(0.3, 2)
        law = BacksteppingLaw(n, list(lam), w)
        k = rng.choice([-1, 1]) * rng.uniform(0.3, 2)
        t = rng.uniform(0.2, 6)
        x = rng.uniform(-1.5, 1.5, n)
        f = f_derivs(t, w)[0]
        u1 = k * f

        def xdot(xx):
            return np.array([u1, 0.0] + [xx[i - 1] * u1 for i in range(2, n)])

        def refs_at(tt, xx):
            return np.array(law.references(k, tt, list(xx)))   # index j-2 <-> x_j^d

        d_t = ddt(lambda tt: refs_at(tt, x), t)
        d_x = lie(lambda xx: refs_at(t, xx), x, xdot(x))
        dref = d_t + d_x       # d/dt x_j^d along the flow (x2 is not an argument of any x_j^d)
        xd = refs_at(t, x)
        for j in range(3, n + 1):
            lhs = k * f * xd[j - 3]
            rhs = -lam[j - 2] * f ** (2 * j - 3) * (x[j - 1] - xd[j - 2]) + dref[j - 2]
            assert_close(lhs, rhs, rel=FD_REL, abs_=1e-7, what=f"(82) j={j}")
        u2 = sum(gm * xj for gm, xj in zip(law.gammas(k, t), x[1:]))
        assert_close(u2, -lam[0] * (x[1] - xd[0]) + dref[0], rel=FD_REL, abs_=1e-7, what="(81)/(86)")


def ref_sampled_gain(x, beta, kappa, K):
    n = len(x)
    G = kappa * np.linalg.norm(x[1:]) ** (1 / (2 * (n - 2)))
    sgn = 1.0 if x[0] >= 0 else -1.0
    return float(np.clip(-beta * (x[0] + sgn * G), -K, K))


def test_nonsmooth_strategy_matches_notes():
    rng = np.random.default_rng(88)
    for case in range(12):
        ell = rng.uniform(0.2, 1.5)
        lam = tuple(rng.uniform(0.3, 2.5, 3))
        K, w, kappa = rng.uniform(0.5, 3), rng.uniform(0.5, 2), rng.uniform(0.5, 4)
        s = make_strategy("nonsmooth_time_varying", ell, dict(K=K, omega=w, kappa=kappa, lambdas=lam))
        goal = Goal(*rng.uniform(-1, 1, 2), rng.uniform(-3, 3))
        T = 2 * math.pi / w
        beta = w / math.pi
        assert_close(sampled_gain([0.0, 0.0, 0.0, 0.0], beta, kappa, K), 0.0)
        # calls: two in period 0, then two in period 1, one in period 3
        times = [0.0, 0.37 * T, T + 1e-3, 1.8 * T, 3.5 * T]
        k = None
        for i, t in enumerate(times):
            q = random_car_state(rng)
            qg = to_goal_frame(q, goal)
            if abs(math.cos(qg[2])) < 0.1:
                q = np.array([q[0], q[1], goal.theta + 0.3, q[3]])
                qg = to_goal_frame(q, goal)
            x = ref_chained(qg, ell)
            if i in (0, 2, 4):
                k = ref_sampled_gain(x, beta, kappa, K)     # (88) at t_h: held within the period
            out = s.command(t, tuple(q), goal)
            assert_close(out.diagnostics["k"], k, what=f"(88) k call {i}")
            fv = f_derivs(t, w)
            u1 = k * fv[0]
            u2 = ref_u2_4(k, fv, x, lam)
            assert_close((out.diagnostics["u1"], out.diagnostics["u2"]), (u1, u2), rel=1e-9, abs_=1e-10,
                         what=f"(85)/(86) u call {i}")
            assert_close((out.drive_velocity, out.steering_rate), ref_chained_to_car(u1, u2, qg[2], qg[3], ell),
                         rel=1e-9, abs_=1e-10, what=f"(9) v call {i}")
