"""The path coordinates (14) and their chained form (15) with alpha1, alpha2.

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np

from car_control.reference import path_coordinates as pth
from crosscheck_maths import FD_REL, N_RANDOM, assert_close, lie, ref_alphas, ref_path_chained


class Curvature:
    """A polynomial curvature c(s) = c0 + c1 s + c2 s^2 with its derivatives."""

    def __init__(self, rng):
        self.c = rng.uniform(-0.3, 0.3, 3)

    def __call__(self, s):
        c0, c1, c2 = self.c
        return c0 + c1 * s + c2 * s * s, c1 + 2 * c2 * s, 2 * c2


def ref_path_model(qp, v, curv, ell):
    """(14)."""
    s, d, tp, ph = qp
    c = curv(s)[0]
    e = 1 - d * c
    return np.array([math.cos(tp) / e * v[0], math.sin(tp) * v[0],
                     (math.tan(ph) / ell - c * math.cos(tp) / e) * v[0], v[1]])


def random_path_state(rng, curv):
    """A path configuration with 1 - d c >= 0.3 (away from the centre of curvature)."""
    while True:
        q = np.array([rng.uniform(-2, 2), rng.uniform(-1.2, 1.2), rng.uniform(-1.0, 1.0), rng.uniform(-0.9, 0.9)])
        if 1 - q[1] * curv(q[0])[0] >= 0.3:
            return q


def test_path_chained_form_15_and_alphas_match_notes():
    rng = np.random.default_rng(3)
    for _ in range(N_RANDOM):
        curv = Curvature(rng)
        qp = random_path_state(rng, curv)
        ell = rng.uniform(0.2, 2.0)
        c, dc, ddc = curv(qp[0])
        got = pth.path_chained(*qp, c, dc, ddc, ell)
        assert got.guard == ""
        assert_close((got.x1, got.x2, got.x3, got.x4), ref_path_chained(qp, curv, ell), what="(15)")
        a1, a2, guard = pth.path_alphas(qp[1], qp[2], qp[3], c, dc, ddc, ell)
        m1, m2 = ref_alphas(qp, curv, ell)
        assert guard == ""
        assert_close(a1, m1, rel=FD_REL, abs_=1e-7, what="alpha1")
        assert_close(a2, m2, what="alpha2")
        u1, u2 = rng.uniform(-2, 2, 2)
        v1, v2, _ = pth.path_chained_inputs(u1, u2, qp[1], qp[2], qp[3], c, dc, ddc, ell)
        assert_close(v1, (1 - qp[1] * c) / math.cos(qp[2]) * u1, what="(15) v1")
        assert_close(v2, m2 * (u2 - m1 * u1), rel=FD_REL, abs_=1e-7, what="(15) v2")
        # (14) itself
        assert_close(pth.path_kinematics(qp[1], qp[2], qp[3], c, v1, v2, ell), ref_path_model(qp, (v1, v2), curv, ell),
                     what="(14)")


def test_path_input_map_turns_14_into_chained_form():
    rng = np.random.default_rng(4)
    for _ in range(N_RANDOM):
        curv = Curvature(rng)
        qp = random_path_state(rng, curv)
        ell = rng.uniform(0.2, 2.0)
        c, dc, ddc = curv(qp[0])
        u1, u2 = rng.uniform(-2, 2, 2)
        v1, v2, _ = pth.path_chained_inputs(u1, u2, qp[1], qp[2], qp[3], c, dc, ddc, ell)
        xdot = lie(lambda p: ref_path_chained(p, curv, ell), qp, ref_path_model(qp, (v1, v2), curv, ell))
        x = ref_path_chained(qp, curv, ell)
        assert_close(xdot, (u1, u2, x[1] * u1, x[2] * u1), rel=FD_REL, abs_=1e-6, what="path chained form")
