"""The chained form (8) of the car model (4) and its input map (9).

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np

from car_control import chained as ch
from crosscheck_maths import (
    FD_REL,
    N_RANDOM,
    assert_close,
    lie,
    random_car_state,
    ref_chained,
    ref_chained_to_car,
    ref_model,
)


def test_chained_transform_inverse_and_input_map_match_notes():
    rng = np.random.default_rng(1)
    for _ in range(N_RANDOM):
        q = random_car_state(rng)
        ell = rng.uniform(0.1, 2.0)
        mine = ref_chained(q, ell)
        assert_close(ch.to_chained(*q, ell), mine, what="(8)")
        # inverse of (8)
        x1, x2, x3, x4 = mine
        th = math.atan(x3)
        ph = math.atan(ell * x2 * math.cos(th) ** 3)
        assert_close(ch.from_chained(*mine, ell), (x1, x4, th, ph), what="(8) inverse")
        assert_close((th, ph), q[2:], what="(8) round trip")
        u1, u2 = rng.uniform(-2, 2, 2)
        v = ref_chained_to_car(u1, u2, q[2], q[3], ell)
        assert_close(ch.chained_inputs_to_car(u1, u2, q[2], q[3], ell), v, what="(9)")
        assert_close(ch.car_inputs_to_chained(*v, q[2], q[3], ell), (u1, u2), rel=1e-9, abs_=1e-11,
                     what="(9) inverse")


def test_input_map_9_turns_model_4_into_chained_form():
    """d/dt of (8) along (4), with v from (9), is (u1, u2, x2 u1, x3 u1)."""
    rng = np.random.default_rng(2)
    for _ in range(N_RANDOM):
        q = random_car_state(rng)
        ell = rng.uniform(0.1, 2.0)
        u1, u2 = rng.uniform(-2, 2, 2)
        v = ch.chained_inputs_to_car(u1, u2, q[2], q[3], ell)
        xdot = lie(lambda p: ref_chained(p, ell), q, ref_model(q, v, ell))
        x = ref_chained(q, ell)
        assert_close(xdot, (u1, u2, x[1] * u1, x[2] * u1), rel=FD_REL, abs_=1e-7, what="chained form")
