"""The flat-output references (21)-(24) and the chained references.

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control import chained as ch
from car_control.reference import flat_output as refs
from crosscheck_maths import (
    FD_REL,
    Flat,
    assert_close,
    ddt,
    ref_car_reference,
    ref_chained,
    ref_chained_reference,
    ref_model,
    wrap,
)


@pytest.mark.parametrize("direction", [1, -1])
def test_car_reference_21_24_matches_notes_and_model(direction):
    rng = np.random.default_rng(5 + direction)
    for _ in range(20):
        traj = Flat(rng, direction)
        ell = rng.uniform(0.1, 2.0)
        for t in rng.uniform(0, 10, 3):
            d = traj.derivs(t)
            mine = ref_car_reference(d, ell, direction)
            got = refs.car_reference(traj.sample(t), ell)
            assert got.guard == ""
            assert_close(got[:6], mine, what="(21)-(24)")
            # consistency with the model (4): q_d' = f(q_d, v_d) by differences in t
            def qd(tt):
                qq = np.array(ref_car_reference(traj.derivs(tt), ell, direction)[:4])
                qq[2] = mine[2] + wrap(qq[2] - mine[2])
                return qq

            dq = ddt(qd, t)
            assert_close(dq, ref_model(mine[:4], mine[4:], ell), rel=FD_REL, abs_=1e-7, what="reference vs (4)")
            if direction < 0:   # heading points against the velocity
                assert math.cos(mine[2]) * d[2] + math.sin(mine[2]) * d[3] < 0


def test_chained_reference_matches_notes_and_8_9():
    rng = np.random.default_rng(7)
    for _ in range(20):
        traj = Flat(rng)
        ell = rng.uniform(0.1, 2.0)
        for t in rng.uniform(0, 10, 3):
            d = traj.derivs(t)
            xd, ud1, ud2 = ref_chained_reference(d)
            got = refs.chained_reference(traj.sample(t), ell)
            assert got.guard == ""
            assert_close(got[:6], (*xd, ud1, ud2), what="chained reference")
            # the same thing through (8)-(9) applied to (21)-(24)
            x, y, th, ph, v1, v2 = ref_car_reference(d, ell)
            assert_close(ref_chained((x, y, th, ph), ell), xd, rel=1e-9, abs_=1e-10, what="x_d = (8)(q_d)")
            assert_close(ch.car_inputs_to_chained(v1, v2, th, ph, ell), (ud1, ud2), rel=1e-9, abs_=1e-10,
                         what="u_d = (9)^-1(v_d)")
            # u_d2 = d/dt x_d2 and x_d3' = x_d2 u_d1
            dx = ddt(lambda tt: ref_chained_reference(traj.derivs(tt))[0], t)
            assert_close(dx, (ud1, ud2, xd[1] * ud1, xd[2] * ud1), rel=FD_REL, abs_=1e-7, what="chained ref rates")


def test_path_parameter_reference_matches_time_form():
    """Sect. 3.1 path-parameter version: (21)-(24) in sigma, v_di = w_di sigma'; equal to the time
    form where sigma' != 0, and defined at rest (sigma' = 0)."""
    rng = np.random.default_rng(8)
    for _ in range(10):
        curve = Flat(rng)
        L, T = rng.uniform(2, 8), rng.uniform(2, 10)
        timed = refs.TimedCurve(curve, refs.RestToRestTiming(L, T))
        ell = rng.uniform(0.1, 2.0)
        for t in (*rng.uniform(0.01 * T, 0.99 * T, 3), 0.0, T):
            u = min(max(t / T, 0.0), 1.0)
            sig = L * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)
            sd = L / T * (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4)
            sdd = L / T ** 2 * (60 * u - 180 * u ** 2 + 120 * u ** 3)
            sddd = L / T ** 3 * (60 - 360 * u + 360 * u ** 2)
            p = curve.derivs(sig)
            got = refs.car_reference(timed.sample(t), ell)
            th, ph, w1, w2 = ref_car_reference(p, ell)[2:]
            assert_close(got[:6], (p[0], p[1], th, ph, w1 * sd, w2 * sd), rel=1e-9, abs_=1e-12, what="sigma form")
            if 0 < t < T:   # time derivatives by the chain rule, then the time form
                d = (p[0], p[1], p[2] * sd, p[3] * sd, p[4] * sd ** 2 + p[2] * sdd, p[5] * sd ** 2 + p[3] * sdd,
                     p[6] * sd ** 3 + 3 * p[4] * sd * sdd + p[2] * sddd,
                     p[7] * sd ** 3 + 3 * p[5] * sd * sdd + p[3] * sddd)
                assert_close(got[:6], ref_car_reference(d, ell), rel=1e-9, abs_=1e-12, what="sigma form = time form")
