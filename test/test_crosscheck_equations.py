"""Independent cross-check of the pure control code against /work/shared/seed-notes.md.

Every formula below ("ref_*") was written from the notes, not from the project's modules, and is
compared with the project's functions and strategies at many seeded random states, references and
gains. Where the maths is exact the tolerance is 1e-9 relative; where a derivative is taken by
central finite differences (to check the notes' formulas themselves, e.g. that (9) really turns
(4) into the chained form) the tolerance is 1e-6 relative.

Equations covered: (4), (8)-(9), (14)-(15) with alpha1/alpha2, (21)-(24) and the chained
references, (28)-(30), (35)-(37), (42)-(44), (51)-(52), Proposition 1 (48)-(50), (58)-(59),
(60)-(64), (67), (70)-(73) and eta4, (82)-(88).
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control import chained as ch
from car_control.reference import path_coordinates as pth
from car_control.reference import flat_output as refs
from car_control.chained_general import ChainedOutputMap
from car_control.reference.types import FlatOutputSample, Goal
from car_control.strategies import make_strategy
from car_control.strategies.nonsmooth_time_varying import BacksteppingLaw, sampled_gain
from car_control.strategies.static_feedback_linearization import decoupling_matrix, output_point

REL = 1e-9      # exact maths
FD_REL = 1e-6   # central finite differences
N_RANDOM = 60


#: largest relative difference seen per check (printed by ``python test/test_crosscheck_equations.py``)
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


# ================================================================================ independent maths
def ref_model(q, v, l):
    """(4) rear-wheel drive."""
    x, y, th, ph = q
    return np.array([math.cos(th) * v[0], math.sin(th) * v[0], math.tan(ph) / l * v[0], v[1]])


def ref_chained(q, l):
    """(8)."""
    x, y, th, ph = q
    return np.array([x, math.tan(ph) / (l * math.cos(th) ** 3), math.tan(th), y])


def ref_chained_to_car(u1, u2, th, ph, l):
    """(9)."""
    v1 = u1 / math.cos(th)
    v2 = (-3.0 * math.sin(th) * math.sin(ph) ** 2 * u1 / (l * math.cos(th) ** 2)
          + l * math.cos(th) ** 3 * math.cos(ph) ** 2 * u2)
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


def ref_car_reference(d, l, direction=1):
    """(21)-(24) from the flat-output derivatives d = (x, y, x', y', x'', y'', x''', y''')."""
    x, y, dx, dy, ddx, ddy, dddx, dddy = d
    v = direction * math.sqrt(dx * dx + dy * dy)
    N = ddy * dx - ddx * dy
    Nd = dddy * dx - dddx * dy
    theta = math.atan2(dy / v, dx / v)
    phi = math.atan(l * N / v ** 3)
    vd2 = l * v * (Nd * v ** 2 - 3 * N * (dx * ddx + dy * ddy)) / (v ** 6 + l ** 2 * N ** 2)
    return x, y, theta, phi, v, vd2


def ref_chained_reference(d):
    """Chained references of the notes: x_d2 = N/x'^3, x_d3 = y'/x', u_d1 = x', u_d2 = (N' x' - 3 N x'')/x'^4."""
    x, y, dx, dy, ddx, ddy, dddx, dddy = d
    N = ddy * dx - ddx * dy
    Nd = dddy * dx - dddx * dy
    return np.array([x, N / dx ** 3, dy / dx, y]), dx, (Nd * dx - 3 * N * ddx) / dx ** 4


# ================================================================================ (8)-(9)
def test_chained_transform_inverse_and_input_map_match_notes():
    rng = np.random.default_rng(1)
    for _ in range(N_RANDOM):
        q = random_car_state(rng)
        l = rng.uniform(0.1, 2.0)
        mine = ref_chained(q, l)
        assert_close(ch.to_chained(*q, l), mine, what="(8)")
        # inverse of (8)
        x1, x2, x3, x4 = mine
        th = math.atan(x3)
        ph = math.atan(l * x2 * math.cos(th) ** 3)
        assert_close(ch.from_chained(*mine, l), (x1, x4, th, ph), what="(8) inverse")
        assert_close((th, ph), q[2:], what="(8) round trip")
        u1, u2 = rng.uniform(-2, 2, 2)
        v = ref_chained_to_car(u1, u2, q[2], q[3], l)
        assert_close(ch.chained_inputs_to_car(u1, u2, q[2], q[3], l), v, what="(9)")
        assert_close(ch.car_inputs_to_chained(*v, q[2], q[3], l), (u1, u2), rel=1e-9, abs_=1e-11,
                     what="(9) inverse")


def test_input_map_9_turns_model_4_into_chained_form():
    """d/dt of (8) along (4), with v from (9), is (u1, u2, x2 u1, x3 u1)."""
    rng = np.random.default_rng(2)
    for _ in range(N_RANDOM):
        q = random_car_state(rng)
        l = rng.uniform(0.1, 2.0)
        u1, u2 = rng.uniform(-2, 2, 2)
        v = ch.chained_inputs_to_car(u1, u2, q[2], q[3], l)
        xdot = lie(lambda p: ref_chained(p, l), q, ref_model(q, v, l))
        x = ref_chained(q, l)
        assert_close(xdot, (u1, u2, x[1] * u1, x[2] * u1), rel=FD_REL, abs_=1e-7, what="chained form")


# ================================================================================ (14)-(15)
class Curvature:
    """A polynomial curvature c(s) = c0 + c1 s + c2 s^2 with its derivatives."""

    def __init__(self, rng):
        self.c = rng.uniform(-0.3, 0.3, 3)

    def __call__(self, s):
        c0, c1, c2 = self.c
        return c0 + c1 * s + c2 * s * s, c1 + 2 * c2 * s, 2 * c2


def ref_path_x2(s, d, tp, ph, cs, dcs, l):
    e = 1 - d * cs
    return (-dcs * d * math.tan(tp) - cs * e * (1 + math.sin(tp) ** 2) / math.cos(tp) ** 2
            + e * e * math.tan(ph) / (l * math.cos(tp) ** 3))


def ref_path_chained(qp, curv, l):
    s, d, tp, ph = qp
    c, dc, _ = curv(s)
    return np.array([s, ref_path_x2(s, d, tp, ph, c, dc, l), (1 - d * c) * math.tan(tp), d])


def ref_path_model(qp, v, curv, l):
    """(14)."""
    s, d, tp, ph = qp
    c = curv(s)[0]
    e = 1 - d * c
    return np.array([math.cos(tp) / e * v[0], math.sin(tp) * v[0],
                     (math.tan(ph) / l - c * math.cos(tp) / e) * v[0], v[1]])


def ref_alphas(qp, curv, l):
    """alpha1, alpha2 of the notes, with the partials of x2 by central differences."""
    s, d, tp, ph = qp
    c = curv(s)[0]
    e = 1 - d * c

    def x2(q):
        return ref_path_chained(q, curv, l)[1]

    def partial(i):
        dq = np.zeros(4)
        dq[i] = 1.0
        return float(ddt(lambda a: x2(np.asarray(qp, dtype=float) + a * dq), 0.0))

    a1 = partial(0) + partial(1) * e * math.tan(tp) + partial(2) * (math.tan(ph) * e / (l * math.cos(tp)) - c)
    a2 = l * math.cos(tp) ** 3 * math.cos(ph) ** 2 / e ** 2
    return a1, a2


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
        l = rng.uniform(0.2, 2.0)
        c, dc, ddc = curv(qp[0])
        got = pth.path_chained(*qp, c, dc, ddc, l)
        assert got.guard == ""
        assert_close((got.x1, got.x2, got.x3, got.x4), ref_path_chained(qp, curv, l), what="(15)")
        a1, a2, guard = pth.path_alphas(qp[1], qp[2], qp[3], c, dc, ddc, l)
        m1, m2 = ref_alphas(qp, curv, l)
        assert guard == ""
        assert_close(a1, m1, rel=FD_REL, abs_=1e-7, what="alpha1")
        assert_close(a2, m2, what="alpha2")
        u1, u2 = rng.uniform(-2, 2, 2)
        v1, v2, _ = pth.path_chained_inputs(u1, u2, qp[1], qp[2], qp[3], c, dc, ddc, l)
        assert_close(v1, (1 - qp[1] * c) / math.cos(qp[2]) * u1, what="(15) v1")
        assert_close(v2, m2 * (u2 - m1 * u1), rel=FD_REL, abs_=1e-7, what="(15) v2")
        # (14) itself
        assert_close(pth.path_kinematics(qp[1], qp[2], qp[3], c, v1, v2, l), ref_path_model(qp, (v1, v2), curv, l),
                     what="(14)")


def test_path_input_map_turns_14_into_chained_form():
    rng = np.random.default_rng(4)
    for _ in range(N_RANDOM):
        curv = Curvature(rng)
        qp = random_path_state(rng, curv)
        l = rng.uniform(0.2, 2.0)
        c, dc, ddc = curv(qp[0])
        u1, u2 = rng.uniform(-2, 2, 2)
        v1, v2, _ = pth.path_chained_inputs(u1, u2, qp[1], qp[2], qp[3], c, dc, ddc, l)
        xdot = lie(lambda p: ref_path_chained(p, curv, l), qp, ref_path_model(qp, (v1, v2), curv, l))
        x = ref_path_chained(qp, curv, l)
        assert_close(xdot, (u1, u2, x[1] * u1, x[2] * u1), rel=FD_REL, abs_=1e-6, what="path chained form")


# ================================================================================ (21)-(24)
@pytest.mark.parametrize("direction", [1, -1])
def test_car_reference_21_24_matches_notes_and_model(direction):
    rng = np.random.default_rng(5 + direction)
    for _ in range(20):
        traj = Flat(rng, direction)
        l = rng.uniform(0.1, 2.0)
        for t in rng.uniform(0, 10, 3):
            d = traj.derivs(t)
            mine = ref_car_reference(d, l, direction)
            got = refs.car_reference(traj.sample(t), l)
            assert got.guard == ""
            assert_close(got[:6], mine, what="(21)-(24)")
            # consistency with the model (4): q_d' = f(q_d, v_d) by differences in t
            def qd(tt):
                qq = np.array(ref_car_reference(traj.derivs(tt), l, direction)[:4])
                qq[2] = mine[2] + wrap(qq[2] - mine[2])
                return qq

            dq = ddt(qd, t)
            assert_close(dq, ref_model(mine[:4], mine[4:], l), rel=FD_REL, abs_=1e-7, what="reference vs (4)")
            if direction < 0:   # heading points against the velocity
                assert math.cos(mine[2]) * d[2] + math.sin(mine[2]) * d[3] < 0


def test_chained_reference_matches_notes_and_8_9():
    rng = np.random.default_rng(7)
    for _ in range(20):
        traj = Flat(rng)
        l = rng.uniform(0.1, 2.0)
        for t in rng.uniform(0, 10, 3):
            d = traj.derivs(t)
            xd, ud1, ud2 = ref_chained_reference(d)
            got = refs.chained_reference(traj.sample(t), l)
            assert got.guard == ""
            assert_close(got[:6], (*xd, ud1, ud2), what="chained reference")
            # the same thing through (8)-(9) applied to (21)-(24)
            x, y, th, ph, v1, v2 = ref_car_reference(d, l)
            assert_close(ref_chained((x, y, th, ph), l), xd, rel=1e-9, abs_=1e-10, what="x_d = (8)(q_d)")
            assert_close(ch.car_inputs_to_chained(v1, v2, th, ph, l), (ud1, ud2), rel=1e-9, abs_=1e-10,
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
        l = rng.uniform(0.1, 2.0)
        for t in (*rng.uniform(0.01 * T, 0.99 * T, 3), 0.0, T):
            u = min(max(t / T, 0.0), 1.0)
            sig = L * (10 * u ** 3 - 15 * u ** 4 + 6 * u ** 5)
            sd = L / T * (30 * u ** 2 - 60 * u ** 3 + 30 * u ** 4)
            sdd = L / T ** 2 * (60 * u - 180 * u ** 2 + 120 * u ** 3)
            sddd = L / T ** 3 * (60 - 360 * u + 360 * u ** 2)
            p = curve.derivs(sig)
            got = refs.car_reference(timed.sample(t), l)
            th, ph, w1, w2 = ref_car_reference(p, l)[2:]
            assert_close(got[:6], (p[0], p[1], th, ph, w1 * sd, w2 * sd), rel=1e-9, abs_=1e-12, what="sigma form")
            if 0 < t < T:   # time derivatives by the chain rule, then the time form
                d = (p[0], p[1], p[2] * sd, p[3] * sd, p[4] * sd ** 2 + p[2] * sdd, p[5] * sd ** 2 + p[3] * sdd,
                     p[6] * sd ** 3 + 3 * p[4] * sd * sdd + p[2] * sddd, p[7] * sd ** 3 + 3 * p[5] * sd * sdd + p[3] * sddd)
                assert_close(got[:6], ref_car_reference(d, l), rel=1e-9, abs_=1e-12, what="sigma form = time form")


# ================================================================================ (28)-(30)
def ref_approx_lin(state, sample_derivs, l, lam1, lam2, wn, zeta, variant="eigenvalue", alpha=5.0):
    xd, ud1, ud2 = ref_chained_reference(sample_derivs)
    x = ref_chained(state, l)
    e = xd - x
    k1, k2, k3, k4 = lam1, lam2 + 2 * zeta * wn, wn ** 2 + 2 * zeta * wn * lam2, wn ** 2 * lam2
    u1 = ud1 + k1 * e[0]
    if variant == "eigenvalue":
        u2 = ud2 + k2 * e[1] + k3 / ud1 * e[2] + k4 / ud1 ** 2 * e[3]
    else:
        u2 = ud2 + 3 * alpha * abs(ud1) * e[1] + 3 * alpha ** 2 * ud1 * e[2] + alpha ** 3 * abs(ud1) * e[3]
    return ref_chained_to_car(u1, u2, state[2], state[3], l), (u1, u2)


@pytest.mark.parametrize("variant", ["eigenvalue", "input_scaled"])
def test_approximate_linearization_command_matches_notes(variant):
    rng = np.random.default_rng(11 if variant == "eigenvalue" else 12)
    for _ in range(30):
        l = rng.uniform(0.2, 2.0)
        gains = dict(lambda1=rng.uniform(1, 8), lambda2=rng.uniform(1, 8), omega_n=rng.uniform(1, 8),
                     zeta=rng.uniform(0.2, 1.0), variant=variant, alpha=rng.uniform(0.5, 5))
        s = make_strategy("approximate_linearization", l, gains)
        traj = Flat(rng)
        q = random_car_state(rng)
        t = rng.uniform(0, 10)
        out = s.command(t, tuple(q), traj)
        assert out.guard == ""
        (v1, v2), (u1, u2) = ref_approx_lin(q, traj.derivs(t), l, gains["lambda1"], gains["lambda2"],
                                             gains["omega_n"], gains["zeta"], variant, gains["alpha"])
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), what=f"(28)-(30) {variant}")
        assert_close((out.diagnostics["u1"], out.diagnostics["u2"]), (u1, u2), what="chained u")


@pytest.mark.parametrize("variant", ["eigenvalue", "input_scaled"])
def test_approximate_linearization_sign_gives_hurwitz_error_dynamics(variant):
    """Jacobian of the closed-loop chained error dynamics along a straight line, through the
    strategy and (4): its characteristic polynomial is (s + k1)(s^3 + k2 s^2 + k3 s + k4), i.e. the
    applied input is u = u_d + k x~ (the chapter's "u = u_d + u~" would give the mirrored poles)."""
    rng = np.random.default_rng(13)
    l = 0.7
    lam1, lam2, wn, zeta, alpha = 2.0, 3.0, 4.0, 0.6, 1.5
    heading, speed = 0.4, 1.3
    s = make_strategy("approximate_linearization", l, dict(lambda1=lam1, lambda2=lam2, omega_n=wn, zeta=zeta,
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
        q = (x[0], x[3], th, math.atan(l * x[1] * math.cos(th) ** 3))
        out = s.command(t, q, Line())
        v = (out.drive_velocity, out.steering_rate)
        xdot = lie(lambda p: ref_chained(p, l), np.array(q), ref_model(q, v, l))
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


# ================================================================================ (35)-(37)
def ref_A(th, ph, l, D):
    return np.array([[math.cos(th) - math.tan(ph) * (math.sin(th) + D * math.sin(th + ph) / l), -D * math.sin(th + ph)],
                     [math.sin(th) + math.tan(ph) * (math.cos(th) + D * math.cos(th + ph) / l), D * math.cos(th + ph)]])


def ref_P(q, l, D):
    x, y, th, ph = q
    return np.array([x + l * math.cos(th) + D * math.cos(th + ph), y + l * math.sin(th) + D * math.sin(th + ph)])


def test_static_fl_matrix_and_det():
    rng = np.random.default_rng(21)
    for _ in range(N_RANDOM):
        q = random_car_state(rng, theta_max=3.1, phi_max=1.3)
        l, D = rng.uniform(0.1, 2), rng.choice([-1, 1]) * rng.uniform(0.05, 2)
        A = ref_A(q[2], q[3], l, D)
        assert_close(decoupling_matrix(q[2], q[3], l, D), A.ravel(), what="A")
        assert_close(output_point(*q, l, D), ref_P(q, l, D), what="(35)")
        assert_close(np.linalg.det(A), D / math.cos(q[3]), rel=1e-9, what="det A")
        # A is the Jacobian of P' w.r.t. v along (4)
        for col, v in enumerate(np.eye(2)):
            assert_close(lie(lambda p: ref_P(p, l, D), q, ref_model(q, v, l)), A[:, col], rel=FD_REL, abs_=1e-7,
                         what="P' = A v")
        # internal dynamics (36) of the notes = (4) with v = A^-1 r
        r = rng.uniform(-2, 2, 2)
        v = np.linalg.solve(A, r)
        s_, c_, sp = math.sin(q[2] + q[3]), math.cos(q[2] + q[3]), math.sin(q[3])
        th_dot = sp * (c_ * r[0] + s_ * r[1]) / l
        ph_dot = -(s_ / D + sp * c_ / l) * r[0] + (c_ / D - sp * s_ / l) * r[1]
        assert_close(ref_model(q, v, l)[2:], (th_dot, ph_dot), rel=1e-9, abs_=1e-10, what="(36)")


def test_static_fl_command_matches_notes():
    rng = np.random.default_rng(22)
    for _ in range(30):
        l, D = rng.uniform(0.1, 2), rng.uniform(0.05, 2)
        kp = rng.uniform(0.5, 5, 2)
        s = make_strategy("static_feedback_linearization", l, dict(delta=D, k_p1=kp[0], k_p2=kp[1]))
        traj = Flat(rng)
        q = random_car_state(rng, theta_max=3.1, phi_max=1.3)
        t = rng.uniform(0, 10)
        out = s.command(t, tuple(q), traj)
        xd, yd, thd, phd, vd1, vd2 = ref_car_reference(traj.derivs(t), l)
        zd = ref_P((xd, yd, thd, phd), l, D)
        zd_dot = ref_A(thd, phd, l, D) @ np.array([vd1, vd2])
        # z_d' of the code (A(q_d) v_d) is the time derivative of P along the reference
        assert_close(zd_dot, ddt(lambda tt: ref_P(ref_car_reference(traj.derivs(tt), l)[:4], l, D), t),
                     rel=FD_REL, abs_=1e-7, what="z_d'")
        r = zd_dot + kp * (zd - ref_P(q, l, D))
        v = np.linalg.solve(ref_A(q[2], q[3], l, D), r)
        assert_close((out.drive_velocity, out.steering_rate), v, what="(37) v = A^-1 r")


# ================================================================================ (42)-(44), (51)-(52), Prop. 1
def ref_dfl_chained(x, xi, r1, r2):
    """(42): (u1, u2, xi2')."""
    return xi[0], (r2 - x[2] * r1 - 3 * x[1] * xi[0] * xi[1]) / xi[0] ** 2, r1


def ref_dfl_chained_outputs(x, xi):
    return (x[0], xi[0], xi[1]), (x[3], x[2] * xi[0], x[1] * xi[0] ** 2 + x[2] * xi[1])


def ref_dfl_car(q, xi, r1, r2, l):
    """(51)-(52): (v1, v2, xi2')."""
    th, ph = q[2], q[3]
    c2, tp = math.cos(ph) ** 2, math.tan(ph)
    v2 = (-3 * xi[1] * c2 * tp / xi[0] - l * r1 * c2 * math.sin(th) / xi[0] ** 2
          + l * r2 * c2 * math.cos(th) / xi[0] ** 2)
    return xi[0], v2, xi[0] ** 3 * tp ** 2 / l ** 2 + r1 * math.cos(th) + r2 * math.sin(th)


def ref_dfl_car_outputs(q, xi, l):
    x, y, th, ph = q
    tp = math.tan(ph)
    return ((x, xi[0] * math.cos(th), -xi[0] ** 2 * tp * math.sin(th) / l + xi[1] * math.cos(th)),
            (y, xi[0] * math.sin(th), xi[0] ** 2 * tp * math.cos(th) / l + xi[1] * math.sin(th)))


def ref_r(zd, z, ka, kv, kp):
    """(43)."""
    return zd[3] + ka * (zd[2] - z[2]) + kv * (zd[1] - z[1]) + kp * (zd[0] - z[0])


def test_dfl_laws_of_notes_linearise():
    """With (42) on the chained form and (51)-(52) on (4), z''' = r (derivatives of the notes' z''
    along the closed loop by central differences)."""
    rng = np.random.default_rng(31)
    for _ in range(N_RANDOM):
        l = rng.uniform(0.1, 2)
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
        v1, v2, a = ref_dfl_car(q, xi, r1, r2, l)
        ext = np.concatenate([q, xi])
        ext_dot = np.concatenate([ref_model(q, (v1, v2), l), [xi[1], a]])

        def zdd_car(e):
            z1, z2 = ref_dfl_car_outputs(e[:4], e[4:], l)
            return np.array([z1[2], z2[2]])

        def zd_car(e):
            z1, z2 = ref_dfl_car_outputs(e[:4], e[4:], l)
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
        l = rng.uniform(0.1, 1.5)
        ka, kv, kp = rng.uniform(1, 20), rng.uniform(1, 80), rng.uniform(1, 130)
        xi0 = (rng.uniform(0.5, 1.5), rng.uniform(-1, 1))
        s = make_strategy("dynamic_feedback_linearization", l,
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
                z1, z2 = ref_dfl_car_outputs(q, xi, l)
                r1 = ref_r((d[0], d[2], d[4], d[6]), z1, ka, kv, kp)
                r2 = ref_r((d[1], d[3], d[5], d[7]), z2, ka, kv, kp)
                v1, v2, rate = ref_dfl_car(q, xi, r1, r2, l)
            else:
                x = ref_chained(q, l)
                z1, z2 = ref_dfl_chained_outputs(x, xi)
                r1 = ref_r((d[0], d[2], d[4], d[6]), z1, ka, kv, kp)
                r2 = ref_r((d[1], d[3], d[5], d[7]), z2, ka, kv, kp)
                u1, u2, rate = ref_dfl_chained(x, xi, r1, r2)
                v1, v2 = ref_chained_to_car(u1, u2, q[2], q[3], l)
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


# ================================================================================ (58)-(59), (73) path task
def circle_path(R, ds=0.01, turns=1.0):
    s = np.arange(0.0, 2 * math.pi * R * turns + ds / 2, ds)
    return pth.SampledPath(s, R * np.sin(s / R), R * (1 - np.cos(s / R)), s / R, np.full_like(s, 1 / R),
                           np.zeros_like(s), np.zeros_like(s))


def ref_path_law_inputs(pc, u1, u2_fn, l):
    """Chained (15) of the path coordinates, u2 of the law, car inputs by the notes' (15) map."""
    qp = (pc.s, pc.d, pc.theta_p, pc.phi)
    x = np.array([pc.s, ref_path_x2(*qp, pc.c, pc.dc, l), (1 - pc.d * pc.c) * math.tan(pc.theta_p), pc.d])
    chi2, chi3, chi4 = x[3], x[2], x[1]
    u2 = u2_fn(u1, chi2, chi3, chi4)
    # c(s) near pc.s from (c, c', c'') at the projection: enough for the partials in alpha1
    a1, a2 = ref_alphas(qp, lambda s: (pc.c + pc.dc * (s - pc.s) + 0.5 * pc.ddc * (s - pc.s) ** 2,
                                       pc.dc + pc.ddc * (s - pc.s), pc.ddc), l)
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
        l = rng.uniform(0.2, 1.5)
        k = rng.uniform(0.5, 4, 3)
        u1 = rng.choice([-1, 1]) * rng.uniform(0.3, 2)
        s = make_strategy("input_scaling_path_following", l, dict(path_speed=u1, k1=k[0], k2=k[1], k3=k[2]))
        q, ang, rho = random_state_near_circle(rng, R)
        pc = pth.to_path_coordinates(q, path)
        # the projection itself against the exact circle
        assert abs(pc.s - R * ang) < 1e-6 and abs(pc.d - (R - rho)) < 1e-6 and abs(pc.c - 1 / R) < 1e-6
        out = s.command(0.0, q, path)
        assert out.guard == ""
        v1, v2, u2 = ref_path_law_inputs(
            pc, u1, lambda u, c2, c3, c4: -k[0] * abs(u) * c2 - k[1] * u * c3 - k[2] * abs(u) * c4, l)
        assert_close(out.diagnostics["u2"], u2, what="(59) u2")
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), rel=FD_REL, abs_=1e-7, what="(59) v")


def test_smooth_time_varying_path_task_73_matches_notes():
    rng = np.random.default_rng(62)
    R = 3.0
    path = circle_path(R)
    for _ in range(20):
        l = rng.uniform(0.2, 1.5)
        k1, k2, kw = rng.uniform(0.2, 3, 3)
        amp, freq, mean = rng.uniform(0, 1), rng.uniform(0.2, 2), rng.uniform(-1, 1)
        s = make_strategy("smooth_time_varying", l, dict(task="path", k1=k1, k2=k2, k_w2=kw, path_speed=mean,
                                                         path_speed_amplitude=amp, path_speed_frequency=freq))
        q, _, _ = random_state_near_circle(rng, R)
        t = rng.uniform(0, 10)
        u1 = mean + amp * math.sin(freq * t)
        pc = pth.to_path_coordinates(q, path)
        out = s.command(t, q, path)
        v1, v2, u2 = ref_path_law_inputs(
            pc, u1, lambda u, c2, c3, c4: -k1 * kw * abs(u) * c2 - (k1 + k2) * u * c3 - kw * abs(u) * c4, l)
        assert_close(out.diagnostics["u2"], u2, what="(73) u2 path")
        assert_close((out.drive_velocity, out.steering_rate), (v1, v2), rel=FD_REL, abs_=1e-7, what="(73) v path")


# ================================================================================ (60)-(73) point task
def to_goal_frame(q, goal):
    c, s = math.cos(goal.theta), math.sin(goal.theta)
    dx, dy = q[0] - goal.x, q[1] - goal.y
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap(q[2] - goal.theta), q[3]])


def ref_heat(kind, t, z, g):
    if kind == "eta1":
        return float(np.dot(z, z)) * math.sin(t)
    if kind == "eta2":
        return sum(g["a"][j] * math.sin(g["beta"][j] * t) * z[j] for j in range(3))
    if kind == "eta3":
        return sum(g["a"][j] * (math.exp(g["b"][j] * z[j]) - 1) / (math.exp(g["b"][j] * z[j]) + 1)
                   * math.sin(g["beta"][j] * t) for j in range(3))
    return g["k_eta"] * math.sin(t) if float(np.dot(z, z)) >= g["epsilon"] else 0.0


def ref_smooth_point(q_goal, t, g, l):
    """(67), (60), (73), (9) in the goal frame; returns (v1, v2, u1, u2, z)."""
    x = ref_chained(q_goal, l)
    chi2, chi3, chi4 = x[3], x[2], x[1]
    z = np.array([chi2, chi3, g["k1"] * chi2 + chi4])
    u1 = -g["k_u1"] * x[0] + ref_heat(g["heat"], t, z, g)
    u2 = -g["k1"] * g["k_w2"] * abs(u1) * chi2 - (g["k1"] + g["k2"]) * u1 * chi3 - g["k_w2"] * abs(u1) * chi4
    v1, v2 = ref_chained_to_car(u1, u2, q_goal[2], q_goal[3], l)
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
        l = rng.uniform(0.2, 1.5)
        g = random_smooth_gains(rng, heat)
        s = make_strategy("smooth_time_varying", l, dict(task="point", **g))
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
        v1, v2, u1, u2, z = ref_smooth_point(qg, t, g, l)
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
        l = rng.uniform(0.2, 1.5)
        g = random_smooth_gains(rng, str(rng.choice(["eta1", "eta2", "eta3", "eta4"])))
        s = make_strategy("smooth_time_varying", l, dict(task="point", **g))
        q = random_car_state(rng)
        t = rng.uniform(0, 20)
        out = s.command(t, tuple(q), Goal())
        v = (out.drive_velocity, out.steering_rate)

        def V(p):
            x = ref_chained(p, l)
            z2, z3, z4 = x[3], x[2], g["k1"] * x[3] + x[1]
            return 0.5 * (z2 ** 2 + z3 ** 2 / g["k1"] + z4 ** 2 / (g["k1"] * g["k2"]))

        x = ref_chained(q, l)
        z4 = g["k1"] * x[3] + x[1]
        expected = -g["k_w2"] * abs(out.diagnostics["u1"]) * z4 ** 2 / (g["k1"] * g["k2"])
        vdot = float(lie(V, q, ref_model(q, v, l)))
        assert_close(vdot, expected, rel=FD_REL, abs_=1e-6, what="(64)")
        assert vdot <= 1e-6


# ================================================================================ (82)-(88)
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
        l = rng.uniform(0.2, 1.5)
        lam = tuple(rng.uniform(0.3, 2.5, 3))
        K, w, kappa = rng.uniform(0.5, 3), rng.uniform(0.5, 2), rng.uniform(0.5, 4)
        s = make_strategy("nonsmooth_time_varying", l, dict(K=K, omega=w, kappa=kappa, lambdas=lam))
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
            x = ref_chained(qg, l)
            if i in (0, 2, 4):
                k = ref_sampled_gain(x, beta, kappa, K)     # (88) at t_h: held within the period
            out = s.command(t, tuple(q), goal)
            assert_close(out.diagnostics["k"], k, what=f"(88) k call {i}")
            fv = f_derivs(t, w)
            u1 = k * fv[0]
            u2 = ref_u2_4(k, fv, x, lam)
            assert_close((out.diagnostics["u1"], out.diagnostics["u2"]), (u1, u2), rel=1e-9, abs_=1e-10,
                         what=f"(85)/(86) u call {i}")
            assert_close((out.drive_velocity, out.steering_rate), ref_chained_to_car(u1, u2, qg[2], qg[3], l),
                         rel=1e-9, abs_=1e-10, what=f"(9) v call {i}")


if __name__ == "__main__":   # print the largest relative difference of every check
    import sys
    code = pytest.main([__file__, "-q", "-p", "no:cacheprovider"])
    mod = next(m for name, m in sys.modules.items()
               if name.endswith("test_crosscheck_equations") and m is not sys.modules["__main__"])
    print("\n".join(f"{k:45s} {v:.2e}" for k, v in sorted(mod.MAX_REL_DIFF.items())))
    sys.exit(code)
