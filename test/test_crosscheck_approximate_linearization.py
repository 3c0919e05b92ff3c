"""Approximate linearisation (28)-(30).

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control.reference.types import FlatOutputSample
from car_control.strategies import make_strategy
from crosscheck_maths import (
    Flat,
    assert_close,
    ddt,
    lie,
    random_car_state,
    ref_chained,
    ref_chained_reference,
    ref_chained_to_car,
    ref_model,
)


def ref_approx_lin(state, sample_derivs, ell, lam1, lam2, wn, zeta, variant="eigenvalue", alpha=5.0):
    xd, ud1, ud2 = ref_chained_reference(sample_derivs)
    x = ref_chained(state, ell)
    e = xd - x
    k1, k2, k3, k4 = lam1, lam2 + 2 * zeta * wn, wn ** 2 + 2 * zeta * wn * lam2, wn ** 2 * lam2
    u1 = ud1 + k1 * e[0]
    if variant == "eigenvalue":
        u2 = ud2 + k2 * e[1] + k3 / ud1 * e[2] + k4 / ud1 ** 2 * e[3]
    else:
        u2 = ud2 + 3 * alpha * abs(ud1) * e[1] + 3 * alpha ** 2 * ud1 * e[2] + alpha ** 3 * abs(ud1) * e[3]
    return ref_chained_to_car(u1, u2, state[2], state[3], ell), (u1, u2)


@pytest.mark.parametrize("variant", ["eigenvalue", "input_scaled"])
def test_approximate_linearization_command_matches_notes(variant):
    rng = np.random.default_rng(11 if variant == "eigenvalue" else 12)
    for _ in range(30):
        ell = rng.uniform(0.2, 2.0)
        gains = dict(lambda1=rng.uniform(1, 8), lambda2=rng.uniform(1, 8), omega_n=rng.uniform(1, 8),
                     zeta=rng.uniform(0.2, 1.0), variant=variant, alpha=rng.uniform(0.5, 5))
        s = make_strategy("approximate_linearization", ell, gains)
        traj = Flat(rng)
        q = random_car_state(rng)
        t = rng.uniform(0, 10)
        out = s.command(t, tuple(q), traj)
        assert out.guard == ""
        (v1, v2), (u1, u2) = ref_approx_lin(q, traj.derivs(t), ell, gains["lambda1"], gains["lambda2"],
                                             gains["omega_n"], gains["zeta"], variant, gains["alpha"])
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), what=f"(28)-(30) {variant}")
        assert_close((out.diagnostics["u1"], out.diagnostics["u2"]), (u1, u2), what="chained u")


@pytest.mark.parametrize("variant", ["eigenvalue", "input_scaled"])
def test_approximate_linearization_sign_gives_hurwitz_error_dynamics(variant):
    """Jacobian of the closed-loop chained error dynamics along a straight line, through the
    strategy and (4): its characteristic polynomial is (s + k1)(s^3 + k2 s^2 + k3 s + k4), i.e. the
    applied input is u = u_d + k x~ (the chapter's "u = u_d + u~" would give the mirrored poles)."""
    rng = np.random.default_rng(13)
    ell = 0.7
    lam1, lam2, wn, zeta, alpha = 2.0, 3.0, 4.0, 0.6, 1.5
    heading, speed = 0.4, 1.3
    s = make_strategy("approximate_linearization", ell, dict(lambda1=lam1, lambda2=lam2, omega_n=wn, zeta=zeta,
                                                           variant=variant, alpha=alpha))

    class Line:
        def sample(self, t):
            c, sn = math.cos(heading), math.sin(heading)
            return FlatOutputSample(speed * c * t, speed * sn * t, speed * c, speed * sn, 0, 0, 0, 0)

    t = rng.uniform(0, 3)
    c_, s_ = math.cos(heading), math.sin(heading)
    xd, ud1, _ = ref_chained_reference((speed * c_ * t, speed * s_ * t, speed * c_, speed * s_, 0, 0, 0, 0))

    def error_rate(err):
        x = xd - err
        th = math.atan(x[2])
        q = (x[0], x[3], th, math.atan(ell * x[1] * math.cos(th) ** 3))
        out = s.command(t, q, Line())
        v = (out.drive_velocity, out.steering_rate)
        xdot = lie(lambda p: ref_chained(p, ell), np.array(q), ref_model(q, v, ell))
        xd_dot = np.array([ud1, 0.0, 0.0, xd[2] * ud1])
        return xd_dot - xdot

    J = np.column_stack([ddt(lambda a: error_rate(a * e), 0.0, h=1e-4) for e in np.eye(4)])
    if variant == "eigenvalue":
        k = (lam1, lam2 + 2 * zeta * wn, wn ** 2 + 2 * zeta * wn * lam2, wn ** 2 * lam2)
    else:
        u = abs(ud1)
        k = (lam1, 3 * alpha * u, 3 * alpha ** 2 * u ** 2, alpha ** 3 * u ** 3)
    expected = np.polymul([1, k[0]], [1, k[1], k[2], k[3]])
    assert_close(np.poly(J), expected, rel=1e-4, abs_=1e-4, what="closed-loop characteristic polynomial")
    assert np.all(np.linalg.eigvals(J).real < 0)
