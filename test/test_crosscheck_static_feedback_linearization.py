"""Static feedback linearisation (35)-(37).

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np

from car_control.strategies import make_strategy
from car_control.strategies.static_feedback_linearization import decoupling_matrix, output_point
from crosscheck_maths import (
    FD_REL,
    N_RANDOM,
    Flat,
    assert_close,
    ddt,
    lie,
    random_car_state,
    ref_car_reference,
    ref_model,
)


def ref_A(th, ph, ell, D):
    return np.array([
        [math.cos(th) - math.tan(ph) * (math.sin(th) + D * math.sin(th + ph) / ell), -D * math.sin(th + ph)],
        [math.sin(th) + math.tan(ph) * (math.cos(th) + D * math.cos(th + ph) / ell), D * math.cos(th + ph)]])


def ref_P(q, ell, D):
    x, y, th, ph = q
    return np.array([x + ell * math.cos(th) + D * math.cos(th + ph), y + ell * math.sin(th) + D * math.sin(th + ph)])


def test_static_fl_matrix_and_det():
    rng = np.random.default_rng(21)
    for _ in range(N_RANDOM):
        q = random_car_state(rng, theta_max=3.1, phi_max=1.3)
        ell, D = rng.uniform(0.1, 2), rng.choice([-1, 1]) * rng.uniform(0.05, 2)
        A = ref_A(q[2], q[3], ell, D)
        assert_close(decoupling_matrix(q[2], q[3], ell, D), A.ravel(), what="A")
        assert_close(output_point(*q, ell, D), ref_P(q, ell, D), what="(35)")
        assert_close(np.linalg.det(A), D / math.cos(q[3]), rel=1e-9, what="det A")
        # A is the Jacobian of P' w.r.t. v along (4)
        for col, v in enumerate(np.eye(2)):
            assert_close(lie(lambda p: ref_P(p, ell, D), q, ref_model(q, v, ell)), A[:, col], rel=FD_REL, abs_=1e-7,
                         what="P' = A v")
        # internal dynamics (36) of the notes = (4) with v = A^-1 r
        r = rng.uniform(-2, 2, 2)
        v = np.linalg.solve(A, r)
        s_, c_, sp = math.sin(q[2] + q[3]), math.cos(q[2] + q[3]), math.sin(q[3])
        th_dot = sp * (c_ * r[0] + s_ * r[1]) / ell
        ph_dot = -(s_ / D + sp * c_ / ell) * r[0] + (c_ / D - sp * s_ / ell) * r[1]
        assert_close(ref_model(q, v, ell)[2:], (th_dot, ph_dot), rel=1e-9, abs_=1e-10, what="(36)")


def test_static_fl_command_matches_notes():
    rng = np.random.default_rng(22)
    for _ in range(30):
        ell, D = rng.uniform(0.1, 2), rng.uniform(0.05, 2)
        kp = rng.uniform(0.5, 5, 2)
        s = make_strategy("static_feedback_linearization", ell, dict(delta=D, k_p1=kp[0], k_p2=kp[1]))
        traj = Flat(rng)
        q = random_car_state(rng, theta_max=3.1, phi_max=1.3)
        t = rng.uniform(0, 10)
        out = s.command(t, tuple(q), traj)
        xd, yd, thd, phd, vd1, vd2 = ref_car_reference(traj.derivs(t), ell)
        zd = ref_P((xd, yd, thd, phd), ell, D)
        zd_dot = ref_A(thd, phd, ell, D) @ np.array([vd1, vd2])
        # z_d' of the code (A(q_d) v_d) is the time derivative of P along the reference
        assert_close(zd_dot, ddt(lambda tt: ref_P(ref_car_reference(traj.derivs(tt), ell)[:4], ell, D), t),
                     rel=FD_REL, abs_=1e-7, what="z_d'")
        r = zd_dot + kp * (zd - ref_P(q, ell, D))
        v = np.linalg.solve(ref_A(q[2], q[3], ell, D), r)
        assert_close((out.drive_velocity, out.steering_rate), v, what="(37) v = A^-1 r")
