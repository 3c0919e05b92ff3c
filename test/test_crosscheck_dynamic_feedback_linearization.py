"""Dynamic feedback linearisation (42)-(44), (51)-(52) and Proposition 1 (48)-(50).

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control.chained_general import ChainedOutputMap
from car_control.strategies import make_strategy
from crosscheck_maths import (
    FD_REL,
    N_RANDOM,
    Flat,
    assert_close,
    lie,
    random_car_state,
    ref_chained,
    ref_chained_to_car,
    ref_model,
)


def ref_dfl_chained(x, xi, r1, r2):
    """(42): (u1, u2, xi2')."""
    return xi[0], (r2 - x[2] * r1 - 3 * x[1] * xi[0] * xi[1]) / xi[0] ** 2, r1


def ref_dfl_chained_outputs(x, xi):
    return (x[0], xi[0], xi[1]), (x[3], x[2] * xi[0], x[1] * xi[0] ** 2 + x[2] * xi[1])


def ref_dfl_car(q, xi, r1, r2, ell):
    """(51)-(52): (v1, v2, xi2')."""
    th, ph = q[2], q[3]
    c2, tp = math.cos(ph) ** 2, math.tan(ph)
    v2 = (-3 * xi[1] * c2 * tp / xi[0] - ell * r1 * c2 * math.sin(th) / xi[0] ** 2
          + ell * r2 * c2 * math.cos(th) / xi[0] ** 2)
    return xi[0], v2, xi[0] ** 3 * tp ** 2 / ell ** 2 + r1 * math.cos(th) + r2 * math.sin(th)


def ref_dfl_car_outputs(q, xi, ell):
    x, y, th, ph = q
    tp = math.tan(ph)
    return ((x, xi[0] * math.cos(th), -xi[0] ** 2 * tp * math.sin(th) / ell + xi[1] * math.cos(th)),
            (y, xi[0] * math.sin(th), xi[0] ** 2 * tp * math.cos(th) / ell + xi[1] * math.sin(th)))


def ref_r(zd, z, ka, kv, kp):
    """(43)."""
    return zd[3] + ka * (zd[2] - z[2]) + kv * (zd[1] - z[1]) + kp * (zd[0] - z[0])


def test_dfl_laws_of_notes_linearise():
    """With (42) on the chained form and (51)-(52) on (4), z''' = r (derivatives of the notes' z''
    along the closed loop by central differences)."""
    rng = np.random.default_rng(31)
    for _ in range(N_RANDOM):
        ell = rng.uniform(0.1, 2)
        r1, r2 = rng.uniform(-3, 3, 2)
        xi = np.array([rng.choice([-1, 1]) * rng.uniform(0.3, 2), rng.uniform(-2, 2)])
        # chained form (42)-(44): extended state (x1..x4, xi1, xi2)
        x = rng.uniform(-2, 2, 4)
        u1, u2, a = ref_dfl_chained(x, xi, r1, r2)
        ext = np.concatenate([x, xi])
        ext_dot = np.array([u1, u2, x[1] * u1, x[2] * u1, xi[1], a])

        def zdd(e):
            z1, z2 = ref_dfl_chained_outputs(e[:4], e[4:])
            return np.array([z1[2], z2[2]])

        assert_close(lie(zdd, ext, ext_dot), (r1, r2), rel=FD_REL, abs_=1e-6, what="(42) z''' = r")
        # car model (51)-(52)
        q = random_car_state(rng, theta_max=3.1)
        v1, v2, a = ref_dfl_car(q, xi, r1, r2, ell)
        ext = np.concatenate([q, xi])
        ext_dot = np.concatenate([ref_model(q, (v1, v2), ell), [xi[1], a]])

        def zdd_car(e):
            z1, z2 = ref_dfl_car_outputs(e[:4], e[4:], ell)
            return np.array([z1[2], z2[2]])

        def zd_car(e):
            z1, z2 = ref_dfl_car_outputs(e[:4], e[4:], ell)
            return np.array([z1[1], z2[1]])

        assert_close(lie(lambda e: e[:2], ext, ext_dot), zd_car(ext), rel=FD_REL, abs_=1e-7, what="(52) z'")
        assert_close(lie(zd_car, ext, ext_dot), zdd_car(ext), rel=FD_REL, abs_=1e-6, what="(52) z''")
        assert_close(lie(zdd_car, ext, ext_dot), (r1, r2), rel=FD_REL, abs_=1e-5, what="(51) z''' = r")


@pytest.mark.parametrize("form", ["chained", "general", "car"])
@pytest.mark.parametrize("xi_init", ["reference", "xi0"])
def test_dfl_strategy_commands_match_notes(form, xi_init):
    """First call and the following calls (dt held-input compensator update) against the notes."""
    rng = np.random.default_rng({"chained": 41, "general": 42, "car": 43}[form] + 10 * (xi_init == "xi0"))
    for _ in range(8):
        ell = rng.uniform(0.1, 1.5)
        ka, kv, kp = rng.uniform(1, 20), rng.uniform(1, 80), rng.uniform(1, 130)
        xi0 = (rng.uniform(0.5, 1.5), rng.uniform(-1, 1))
        s = make_strategy("dynamic_feedback_linearization", ell,
                          dict(form=form, k_a=ka, k_v=kv, k_p=kp, xi_init=xi_init, xi0=xi0, xi1_threshold=1e-3))
        traj = Flat(rng)
        t = rng.uniform(0, 5)
        dt = 0.01
        xi = None
        rate = 0.0
        for step in range(4):
            q = random_car_state(rng)
            d = traj.derivs(t)
            if xi is None:
                if xi_init == "xi0":
                    xi = np.array(xi0)
                elif form == "car":
                    v = math.hypot(d[2], d[3])
                    xi = np.array([v, (d[2] * d[4] + d[3] * d[5]) / v])
                else:
                    xi = np.array([d[2], d[4]])
            else:   # exact solution of xi1' = xi2, xi2' = rate (held) over dt
                xi = np.array([xi[0] + xi[1] * dt + 0.5 * rate * dt * dt, xi[1] + rate * dt])
            out = s.command(t, tuple(q), traj)
            assert "xi1_reset" not in out.guard
            if form == "car":
                z1, z2 = ref_dfl_car_outputs(q, xi, ell)
                r1 = ref_r((d[0], d[2], d[4], d[6]), z1, ka, kv, kp)
                r2 = ref_r((d[1], d[3], d[5], d[7]), z2, ka, kv, kp)
                v1, v2, rate = ref_dfl_car(q, xi, r1, r2, ell)
            else:
                x = ref_chained(q, ell)
                z1, z2 = ref_dfl_chained_outputs(x, xi)
                r1 = ref_r((d[0], d[2], d[4], d[6]), z1, ka, kv, kp)
                r2 = ref_r((d[1], d[3], d[5], d[7]), z2, ka, kv, kp)
                u1, u2, rate = ref_dfl_chained(x, xi, r1, r2)
                v1, v2 = ref_chained_to_car(u1, u2, q[2], q[3], ell)
            assert_close((out.diagnostics["xi1"], out.diagnostics["xi2"]), xi, what=f"{form} xi step {step}")
            assert_close((out.diagnostics["r1"], out.diagnostics["r2"]), (r1, r2), rel=1e-9, abs_=1e-9,
                         what=f"{form} r step {step}")
            assert_close((out.drive_velocity, out.steering_rate), (v1, v2), rel=1e-9, abs_=1e-9,
                         what=f"{form} v step {step}")
            t += dt


@pytest.mark.parametrize("n", [3, 4, 5, 6])
def test_proposition1_output_map(n):
    """Proposition 1: z2^(k)' = z2^(k+1) along the extended chained system, and with the control
    (50) z1^(n-1) = r1, z2^(n-1) = r2. n = 4 also against the notes' closed forms."""
    rng = np.random.default_rng(50 + n)
    m = ChainedOutputMap(n)
    for _ in range(20):
        x = rng.uniform(-1.5, 1.5, n)
        xi = np.concatenate([[rng.choice([-1, 1]) * rng.uniform(0.4, 1.5)], rng.uniform(-1, 1, n - 3)])
        r1, r2 = rng.uniform(-2, 2, 2)
        u1, u2, top = m.control(list(x), list(xi), r1, r2)
        assert u1 == xi[0] and top == r1
        ext = np.concatenate([x, xi])
        xdot = [u1, u2] + [x[i - 1] * u1 for i in range(2, n)]
        ext_dot = np.concatenate([xdot, xi[1:], [r1]])

        def outs(e, k):
            z1, z2 = m.output_derivatives(list(e[:n]), list(e[n:]))
            return np.array([z1[k], z2[k]])

        for k in range(n - 2):
            assert_close(lie(lambda e: outs(e, k), ext, ext_dot), outs(ext, k + 1), rel=FD_REL, abs_=1e-6,
                         what=f"n={n} order {k}")
        assert_close(lie(lambda e: outs(e, n - 2), ext, ext_dot), (r1, r2), rel=FD_REL, abs_=1e-5,
                     what=f"n={n} z^(n-1) = r")
        if n == 4:
            z1, z2 = m.output_derivatives(list(x), list(xi))
            e1, e2 = ref_dfl_chained_outputs(x, xi)
            assert_close(z1, e1, what="(44) z1")
            assert_close(z2, e2, what="(44) z2")
            assert_close(m.control(list(x), list(xi), r1, r2), ref_dfl_chained(x, xi, r1, r2), what="(42)")
