"""Smooth time-varying point stabilisation (60)-(64), (67), (70)-(73) and eta4.

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control.reference.types import Goal
from car_control.strategies import make_strategy
from crosscheck_maths import (
    FD_REL,
    N_RANDOM,
    assert_close,
    lie,
    random_car_state,
    ref_chained,
    ref_chained_to_car,
    ref_model,
    to_goal_frame,
)


def ref_heat(kind, t, z, g):
    if kind == "eta1":
        return float(np.dot(z, z)) * math.sin(t)
    if kind == "eta2":
        return sum(g["a"][j] * math.sin(g["beta"][j] * t) * z[j] for j in range(3))
    if kind == "eta3":
        return sum(g["a"][j] * (math.exp(g["b"][j] * z[j]) - 1) / (math.exp(g["b"][j] * z[j]) + 1)
                   * math.sin(g["beta"][j] * t) for j in range(3))
    return g["k_eta"] * math.sin(t) if float(np.dot(z, z)) >= g["epsilon"] else 0.0


def ref_smooth_point(q_goal, t, g, ell):
    """(67), (60), (73), (9) in the goal frame; returns (v1, v2, u1, u2, z)."""
    x = ref_chained(q_goal, ell)
    chi2, chi3, chi4 = x[3], x[2], x[1]
    z = np.array([chi2, chi3, g["k1"] * chi2 + chi4])
    u1 = -g["k_u1"] * x[0] + ref_heat(g["heat"], t, z, g)
    u2 = -g["k1"] * g["k_w2"] * abs(u1) * chi2 - (g["k1"] + g["k2"]) * u1 * chi3 - g["k_w2"] * abs(u1) * chi4
    v1, v2 = ref_chained_to_car(u1, u2, q_goal[2], q_goal[3], ell)
    return v1, v2, u1, u2, z


def random_smooth_gains(rng, heat):
    return dict(heat=heat, k1=rng.uniform(0.1, 2), k2=rng.uniform(0.1, 4), k_w2=rng.uniform(0.5, 5),
                k_u1=rng.uniform(1, 10), a=tuple(rng.uniform(1, 40, 3)), beta=(1.0, 2.0, 3.0) if heat != "eta3"
                else tuple(rng.uniform(0.5, 3, 3)), b=tuple(rng.uniform(0.2, 2, 3)), k_eta=rng.uniform(1, 20),
                epsilon=rng.uniform(1e-4, 0.5))


@pytest.mark.parametrize("heat", ["eta1", "eta2", "eta3", "eta4"])
def test_smooth_time_varying_point_task_matches_notes(heat):
    rng = np.random.default_rng({"eta1": 71, "eta2": 72, "eta3": 73, "eta4": 74}[heat])
    n_off = 0
    for i in range(40):
        ell = rng.uniform(0.2, 1.5)
        g = random_smooth_gains(rng, heat)
        s = make_strategy("smooth_time_varying", ell, dict(task="point", **g))
        goal = Goal(*rng.uniform(-2, 2, 2), rng.uniform(-3, 3))
        q = random_car_state(rng, theta_max=3.1)
        if i % 4 == 0:   # near the goal, so that eta4 switches off sometimes
            q = np.array([goal.x, goal.y, goal.theta, 0.0]) + rng.uniform(-0.05, 0.05, 4)
        qg = to_goal_frame(q, goal)
        if abs(math.cos(qg[2])) < 0.1:
            continue
        t = rng.uniform(0, 20)
        out = s.command(t, tuple(q), goal)
        assert out.guard == ""
        v1, v2, u1, u2, z = ref_smooth_point(qg, t, g, ell)
        n_off += heat == "eta4" and out.diagnostics["eta"] == 0.0
        assert_close((out.diagnostics["z2"], out.diagnostics["z3"], out.diagnostics["z4"]), z, what="(60) z")
        assert_close((out.diagnostics["u1"], out.diagnostics["u2"]), (u1, u2), what="(67)/(73) u")
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), what="(73)+(9) v")
        V = 0.5 * (z[0] ** 2 + z[1] ** 2 / g["k1"] + z[2] ** 2 / (g["k1"] * g["k2"]))
        assert_close(out.diagnostics["lyapunov"], V, what="V")
    if heat == "eta4":
        assert n_off > 0


def test_lyapunov_derivative_64_along_model():
    """V' along (4) with the strategy's command equals -k_w2 |u1| z4^2/(k1 k2) <= 0 (64)."""
    rng = np.random.default_rng(75)
    for _ in range(N_RANDOM):
        ell = rng.uniform(0.2, 1.5)
        g = random_smooth_gains(rng, str(rng.choice(["eta1", "eta2", "eta3", "eta4"])))
        s = make_strategy("smooth_time_varying", ell, dict(task="point", **g))
        q = random_car_state(rng)
        t = rng.uniform(0, 20)
        out = s.command(t, tuple(q), Goal())
        v = (out.drive_velocity, out.steering_rate)

        def V(p):
            x = ref_chained(p, ell)
            z2, z3, z4 = x[3], x[2], g["k1"] * x[3] + x[1]
            return 0.5 * (z2 ** 2 + z3 ** 2 / g["k1"] + z4 ** 2 / (g["k1"] * g["k2"]))

        x = ref_chained(q, ell)
        z4 = g["k1"] * x[3] + x[1]
        expected = -g["k_w2"] * abs(out.diagnostics["u1"]) * z4 ** 2 / (g["k1"] * g["k2"])
        vdot = float(lie(V, q, ref_model(q, v, ell)))
        assert_close(vdot, expected, rel=FD_REL, abs_=1e-6, what="(64)")
        assert vdot <= 1e-6
