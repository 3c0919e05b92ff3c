"""Path following: input scaling (58)-(59) and the path task of (73).

Independent cross-check against /work/shared/seed-notes.md (see :mod:`crosscheck_maths`): the
``ref_*`` formulas were written from the notes, not from the project's modules.
"""
from __future__ import annotations

import math

import numpy as np

from car_control.reference import path_coordinates as pth
from car_control.reference.path import SampledPath
from car_control.strategies import make_strategy
from crosscheck_maths import FD_REL, assert_close, ref_alphas, ref_path_x2


def circle_path(R, ds=0.01, turns=1.0):
    s = np.arange(0.0, 2 * math.pi * R * turns + ds / 2, ds)
    return SampledPath(s, R * np.sin(s / R), R * (1 - np.cos(s / R)), s / R, np.full_like(s, 1 / R),
                           np.zeros_like(s), np.zeros_like(s))


def ref_path_law_inputs(pc, u1, u2_fn, ell):
    """Chained (15) of the path coordinates, u2 of the law, car inputs by the notes' (15) map."""
    qp = (pc.s, pc.d, pc.theta_p, pc.phi)
    x = np.array([pc.s, ref_path_x2(*qp, pc.c, pc.dc, ell), (1 - pc.d * pc.c) * math.tan(pc.theta_p), pc.d])
    chi2, chi3, chi4 = x[3], x[2], x[1]
    u2 = u2_fn(u1, chi2, chi3, chi4)
    # c(s) near pc.s from (c, c', c'') at the projection: enough for the partials in alpha1
    a1, a2 = ref_alphas(qp, lambda s: (pc.c + pc.dc * (s - pc.s) + 0.5 * pc.ddc * (s - pc.s) ** 2,
                                       pc.dc + pc.ddc * (s - pc.s), pc.ddc), ell)
    return (1 - pc.d * pc.c) / math.cos(pc.theta_p) * u1, a2 * (u2 - a1 * u1), u2


def random_state_near_circle(rng, R):
    ang = rng.uniform(0.3, 5.5)
    rho = R + rng.uniform(-0.8, 0.8)
    x, y = rho * math.sin(ang), R - rho * math.cos(ang)
    return (x, y, ang + rng.uniform(-0.9, 0.9), rng.uniform(-0.6, 0.6)), ang, rho


def test_input_scaling_path_following_59_matches_notes():
    rng = np.random.default_rng(61)
    R = 3.0
    path = circle_path(R)
    for _ in range(20):
        ell = rng.uniform(0.2, 1.5)
        k = rng.uniform(0.5, 4, 3)
        u1 = rng.choice([-1, 1]) * rng.uniform(0.3, 2)
        s = make_strategy("input_scaling_path_following", ell, dict(path_speed=u1, k1=k[0], k2=k[1], k3=k[2]))
        q, ang, rho = random_state_near_circle(rng, R)
        pc = pth.to_path_coordinates(q, path)
        # the projection itself against the exact circle
        assert abs(pc.s - R * ang) < 1e-6 and abs(pc.d - (R - rho)) < 1e-6 and abs(pc.c - 1 / R) < 1e-6
        out = s.command(0.0, q, path)
        assert out.guard == ""
        v1, v2, u2 = ref_path_law_inputs(
            pc, u1, lambda u, c2, c3, c4: -k[0] * abs(u) * c2 - k[1] * u * c3 - k[2] * abs(u) * c4, ell)
        assert_close(out.diagnostics["u2"], u2, what="(59) u2")
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), rel=FD_REL, abs_=1e-7, what="(59) v")


def test_smooth_time_varying_path_task_73_matches_notes():
    rng = np.random.default_rng(62)
    R = 3.0
    path = circle_path(R)
    for _ in range(20):
        ell = rng.uniform(0.2, 1.5)
        k1, k2, kw = rng.uniform(0.2, 3, 3)
        amp, freq, mean = rng.uniform(0, 1), rng.uniform(0.2, 2), rng.uniform(-1, 1)
        s = make_strategy("smooth_time_varying", ell, dict(task="path", k1=k1, k2=k2, k_w2=kw, path_speed=mean,
                                                         path_speed_amplitude=amp, path_speed_frequency=freq))
        q, _, _ = random_state_near_circle(rng, R)
        t = rng.uniform(0, 10)
        u1 = mean + amp * math.sin(freq * t)
        pc = pth.to_path_coordinates(q, path)
        out = s.command(t, q, path)
        v1, v2, u2 = ref_path_law_inputs(
            pc, u1, lambda u, c2, c3, c4: -k1 * kw * abs(u) * c2 - (k1 + k2) * u * c3 - kw * abs(u) * c4, ell)
        assert_close(out.diagnostics["u2"], u2, what="(73) u2 path")
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), rel=FD_REL, abs_=1e-7, what="(73) v path")
