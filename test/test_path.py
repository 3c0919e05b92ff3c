"""Path coordinates (14), their chained form (15), and sampled paths (car_control.reference.path,
car_control.reference.path_coordinates)."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_common.types import DriveCommand
from car_control.reference.path import PathSequence, SampledPath, find_cusps
from car_control.reference.path_coordinates import (
    PathTracker,
    path_alphas,
    path_chained,
    path_chained_inputs,
    path_kinematics,
    to_path_coordinates,
    x2_partials,
)
from car_sim.vehicle import Vehicle, VehicleConfig

L = 1.0


def circle(radius=5.0, spacing=0.05):
    n = int(round(2 * math.pi * radius / spacing))
    a = np.linspace(0.0, 2 * math.pi, n + 1)
    return SampledPath.from_points(radius * np.cos(a), radius * np.sin(a))


def sinusoid(dx=0.02, x_max=10.0):
    xs = np.arange(0.0, x_max + 1e-9, dx)
    return SampledPath.from_points(xs, np.sin(xs))


def sin_curvature(x):
    return -np.sin(x) / (1.0 + np.cos(x) ** 2) ** 1.5


def sin_dcurvature(x, h=1e-5):
    return (sin_curvature(x + h) - sin_curvature(x - h)) / (2 * h) / np.sqrt(1.0 + np.cos(x) ** 2)


# ------------------------------------------------------------------ geometry of sampled paths
def test_circle_is_closed_and_accurate():
    path = circle()
    assert path.closed
    assert path.length == pytest.approx(2 * math.pi * 5.0, abs=1e-5)
    c_err = max(abs(np.array(path.c) - 0.2))
    dc_err = max(abs(np.array(path.dc)))
    pos_err = max(abs(math.hypot(*path.evaluate(s)[:2]) - 5.0) for s in np.linspace(0, path.length, 1001))
    print(f"circle R=5, 0.05 m: |c err| {c_err:.2e}, |c'| {dc_err:.2e}, |pos err| {pos_err:.2e}")
    assert c_err < 1e-6 and dc_err < 1e-5 and pos_err < 1e-6


def test_sinusoid_curvature_accuracy():
    path = sinusoid()
    x = np.array(path.x)
    c_err = abs(np.array(path.c) - sin_curvature(x))
    dc_err = abs(np.array(path.dc) - sin_dcurvature(x))
    inner = (x > 0.3) & (x < 9.7)
    print(f"sinusoid dx=0.02: |c err| {c_err.max():.2e} ({c_err[inner].max():.2e} inside), "
          f"|c' err| {dc_err.max():.2e} ({dc_err[inner].max():.2e} inside)")
    assert c_err.max() < 1e-3 and dc_err.max() < 1e-2
    assert c_err[inner].max() < 1e-4 and dc_err[inner].max() < 2e-3
    # arc length of y = sin x over [0, 10] (numerical quadrature)
    xx = np.linspace(0, 10, 200001)
    integrand = np.sqrt(1 + np.cos(xx) ** 2)
    exact = float(np.sum(0.5 * (integrand[1:] + integrand[:-1]) * np.diff(xx)))
    assert path.length == pytest.approx(exact, abs=1e-4)


def test_noisy_samples_are_smoothed_with_a_wider_window():
    rng = np.random.default_rng(0)
    a = np.linspace(0, 2 * math.pi, 629)
    noisy = (5 * np.cos(a) + rng.normal(0, 1e-3, a.size), 5 * np.sin(a) + rng.normal(0, 1e-3, a.size))
    path = SampledPath.from_points(*noisy, half_window=30)
    c_err, dc_err = max(abs(np.array(path.c) - 0.2)), max(abs(np.array(path.dc)))
    print(f"circle R=5, 0.05 m, 1 mm noise, half_window 30: |c err| {c_err:.2e}, |c'| {dc_err:.2e}")
    assert c_err < 0.01 and dc_err < 0.02


@pytest.mark.parametrize("r, a", [(6.0, 0.3), (4.2, 2.0), (5.0, -2.5), (0.5, 1.0)])
def test_projection_on_circle(r, a):
    path = circle()
    s, d, theta_t, c, dc = path.project(r * math.cos(a), r * math.sin(a))
    assert s == pytest.approx(5.0 * (a % (2 * math.pi)), abs=1e-6)
    assert d == pytest.approx(5.0 - r, abs=1e-6)  # counter-clockwise: left normal points inwards
    assert math.remainder(theta_t - (a + math.pi / 2), 2 * math.pi) == pytest.approx(0.0, abs=1e-6)
    assert c == pytest.approx(0.2, abs=1e-6)



def test_projection_names_the_path_tangent_not_the_relative_heading():
    """project gives the path's tangent angle theta_t (by name); theta_p = theta - theta_t is the
    car's heading relative to it, which to_path_coordinates computes."""
    path = circle()
    p = path.project(6.0 * math.cos(0.3), 6.0 * math.sin(0.3))
    assert p._fields == ("s", "d", "theta_t", "c", "dc")
    assert p.theta_t == path.locate(6.0 * math.cos(0.3), 6.0 * math.sin(0.3))[2]
    car_heading = 0.3 + math.pi / 2 + 0.25                 # 0.25 rad to the left of the tangent
    pc = to_path_coordinates((6.0 * math.cos(0.3), 6.0 * math.sin(0.3), car_heading, 0.0), path)
    assert pc.theta_p == pytest.approx(0.25, abs=1e-6)
    assert pc.theta_p == pytest.approx(math.remainder(car_heading - p.theta_t, 2 * math.pi), abs=1e-12)

def test_projection_on_line_and_beyond_its_ends():
    psi = 0.7
    s_samples = np.linspace(0, 10, 101)
    path = SampledPath.from_points(s_samples * math.cos(psi), s_samples * math.sin(psi))
    for s_true, d_true in [(3.3, 0.4), (7.0, -1.2), (12.0, 0.5), (-2.0, -0.3)]:
        x = s_true * math.cos(psi) - d_true * math.sin(psi)
        y = s_true * math.sin(psi) + d_true * math.cos(psi)
        s, d, theta_t, c, dc = path.project(x, y)
        assert (s, d) == pytest.approx((s_true, d_true), abs=1e-9)
        assert theta_t == pytest.approx(psi, abs=1e-9) and abs(c) < 1e-9


def test_projection_on_sinusoid_matches_brute_force():
    path = sinusoid()
    xx = np.linspace(0, 10, 400001)
    yy = np.sin(xx)
    rng = np.random.default_rng(3)
    for _ in range(20):
        px, py = rng.uniform(1, 9), rng.uniform(-0.4, 0.4)
        s, d, *_ = path.project(px, py)
        best = np.min(np.hypot(xx - px, yy - py))
        assert abs(d) == pytest.approx(best, abs=1e-6)


def test_local_search_stays_on_its_branch():
    """A hairpin: two parallel lines 0.6 m apart; the hint keeps the projection on the lower one."""
    a = np.linspace(-math.pi / 2, math.pi / 2, 60)
    xs = np.concatenate([np.linspace(0, 5, 101)[:-1], 5 + 0.3 * np.cos(a), np.linspace(5, 0, 101)[1:]])
    ys = np.concatenate([np.zeros(100), 0.3 + 0.3 * np.sin(a), np.full(100, 0.6)])
    path = SampledPath.from_points(xs, ys)
    s, d, *_ = path.project(2.0, 0.35)  # global: nearer the upper line (heading -x, left is -y)
    assert d == pytest.approx(0.25, abs=1e-3) and s > 5.0
    s, d, *_ = path.project(2.0, 0.35, hint_s=2.0)
    assert s == pytest.approx(2.0, abs=1e-3) and d == pytest.approx(0.35, abs=1e-3)


def test_cusp_refused_by_sampled_path_and_split_by_sequence():
    xs = np.concatenate([np.linspace(0, 3, 31), np.linspace(3, 0, 31)[1:]])
    ys = np.concatenate([np.zeros(31), 0.1 * np.linspace(0, 3, 31)[1:] ** 2])
    assert find_cusps(xs, ys) == [30]
    with pytest.raises(ValueError, match="cusp"):
        SampledPath.from_points(xs, ys)
    seq = PathSequence.from_points(xs, ys)
    assert len(seq.segments) == 2
    first, second = seq.segments
    assert abs(math.remainder(second.theta[0] - math.pi, 2 * math.pi)) < 0.05
    # A car at the cusp heading +x is at theta_p ~ pi on the second segment: chained form regular,
    # u1 > 0 (progress along the samples) means driving backwards.
    pc = to_path_coordinates((3.0, 0.0, 0.0, 0.0), second)
    v1, _, guard = path_chained_inputs(1.0, 0.0, pc.d, pc.theta_p, pc.phi, pc.c, pc.dc, pc.ddc, L)
    assert v1 < 0 and guard == ""
    assert seq.advance(0, first.length + 1e-3, 1.0) == 1
    assert seq.advance(0, first.length - 0.1, 1.0) == 0


def test_bad_samples_refused():
    with pytest.raises(ValueError):
        SampledPath.from_points([0.0], [0.0])
    with pytest.raises(ValueError):
        SampledPath.from_points([0.0, 1.0, float("nan")], [0.0, 0.0, 0.0])


# ------------------------------------------------------------------ chained form (15)
def curvature(s):
    """An analytic curvature profile c(s) with c', c'' for the (15) checks."""
    return 0.3 + 0.2 * math.sin(s), 0.2 * math.cos(s), -0.2 * math.sin(s)


def x2_of(s, d, th, ph):
    c, dc, ddc = curvature(s)
    return path_chained(s, d, th, ph, c, dc, ddc, L).x2


@pytest.mark.parametrize("q", [(0.3, 0.4, 0.2, 0.1), (1.7, -0.8, -0.6, 0.4), (4.0, 0.2, 1.0, -0.5)])
def test_x2_partials_match_finite_differences(q):
    s, d, th, ph = q
    c, dc, ddc = curvature(s)
    analytic = x2_partials(d, th, ph, c, dc, ddc, L)
    h = 1e-6
    numeric = []
    for i in range(4):
        qp, qm = list(q), list(q)
        qp[i] += h
        qm[i] -= h
        numeric.append((x2_of(*qp) - x2_of(*qm)) / (2 * h))
    assert analytic == pytest.approx(numeric, rel=1e-6, abs=1e-6)


def test_alpha1_matches_finite_difference_of_x2_along_the_motion():
    """x2' = alpha1 u1 + u2 - ... : with v2 = 0, x2' = alpha1 u1 (u1 = s')."""
    q = (0.9, 0.3, 0.25, 0.2)
    c, dc, ddc = curvature(q[0])
    alpha1, alpha2, _ = path_alphas(q[1], q[2], q[3], c, dc, ddc, L)
    v1 = 1.0
    rates = path_kinematics(q[1], q[2], q[3], c, v1, 0.0, L)
    h = 1e-6
    qp = [a + h * r for a, r in zip(q, rates)]
    qm = [a - h * r for a, r in zip(q, rates)]
    x2_dot = (x2_of(*qp) - x2_of(*qm)) / (2 * h)
    assert x2_dot == pytest.approx(alpha1 * rates[0], rel=1e-6)
    # and phi-rate sensitivity is 1/alpha2
    assert x2_partials(q[1], q[2], q[3], c, dc, ddc, L)[3] == pytest.approx(1 / alpha2, rel=1e-12)


def test_chained_dynamics_reproduced_by_integrating_14():
    """Integrate (14) with (v1, v2) from path_chained_inputs(u1(t), u2(t)); check (10) along it."""
    def u(t):
        return 1.0 + 0.5 * math.sin(t), 0.3 * math.cos(2 * t)

    def rhs(t, q):
        s, d, th, ph = q
        c, dc, ddc = curvature(s)
        u1, u2 = u(t)
        v1, v2, guard = path_chained_inputs(u1, u2, d, th, ph, c, dc, ddc, L)
        assert guard == ""
        return path_kinematics(d, th, ph, c, v1, v2, L)

    def chained(q):
        c, dc, ddc = curvature(q[0])
        ch = path_chained(q[0], q[1], q[2], q[3], c, dc, ddc, L)
        return np.array([ch.x1, ch.x2, ch.x3, ch.x4])

    h = 1e-3
    q = np.array([0.0, 0.3, 0.2, 0.05])
    traj, times = [q.copy()], [0.0]
    for k in range(2000):
        t = k * h
        k1 = np.array(rhs(t, q))
        k2 = np.array(rhs(t + h / 2, q + h / 2 * k1))
        k3 = np.array(rhs(t + h / 2, q + h / 2 * k2))
        k4 = np.array(rhs(t + h, q + h * k3))
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        traj.append(q.copy())
        times.append(t + h)
    xs = np.array([chained(p) for p in traj])
    worst = 0.0
    for i in range(1, len(xs) - 1, 50):
        dx = (xs[i + 1] - xs[i - 1]) / (2 * h)
        u1, u2 = u(times[i])
        expected = np.array([u1, u2, xs[i, 1] * u1, xs[i, 2] * u1])
        worst = max(worst, float(np.max(np.abs(dx - expected))))
    assert worst < 1e-5


def test_guards_at_the_singularities():
    # car at the centre of curvature (1 - d c = 0) and perpendicular to the path (cos theta_p = 0)
    ch = path_chained(0.0, 2.0, 0.3, 0.1, 0.5, 0.0, 0.0, L)
    assert "curvature_centre" in ch.guard and all(math.isfinite(v) for v in (ch.x2, ch.x3))
    v1, v2, guard = path_chained_inputs(1.0, 1.0, 0.0, math.pi / 2, 0.1, 0.2, 0.1, 0.0, L)
    assert "perpendicular" in guard and math.isfinite(v1) and math.isfinite(v2)


@settings(max_examples=200, deadline=None)
@given(d=st.floats(-5, 5), th=st.floats(-4, 4), ph=st.floats(-1.5, 1.5), c=st.floats(-2, 2),
       dc=st.floats(-2, 2), ddc=st.floats(-2, 2), u1=st.floats(-3, 3), u2=st.floats(-3, 3))
def test_chained_transform_always_finite(d, th, ph, c, dc, ddc, u1, u2):
    ch = path_chained(0.0, d, th, ph, c, dc, ddc, L)
    v1, v2, _ = path_chained_inputs(u1, u2, d, th, ph, c, dc, ddc, L)
    assert all(math.isfinite(v) for v in (ch.x2, ch.x3, v1, v2))


# ------------------------------------------------------------------ (14) along a simulated car
def test_path_kinematics_14_hold_along_a_simulated_car():
    path = circle()
    car = Vehicle(VehicleConfig(wheelbase=L), (5.4, 0.0, math.pi / 2 + 0.2, 0.1))
    tracker = PathTracker()
    dt, v1, v2 = 0.01, 1.0, 0.05
    prev = tracker.coordinates(car.state, path, 1.0)
    for _ in range(100):
        car.step(DriveCommand(v1, v2), dt)
        cur = tracker.coordinates(car.state, path, 1.0)
        mid = (prev.d + cur.d) / 2, (prev.theta_p + cur.theta_p) / 2, (prev.phi + cur.phi) / 2
        rates = path_kinematics(mid[0], mid[1], mid[2], 0.2, v1, v2, L)
        assert (cur.s - prev.s) / dt == pytest.approx(rates[0], abs=1e-3)
        assert (cur.d - prev.d) / dt == pytest.approx(rates[1], abs=1e-3)
        assert (cur.theta_p - prev.theta_p) / dt == pytest.approx(rates[2], abs=1e-3)
        prev = cur
