"""LQR steering on the path-frame error: the DARE solution, the law at known states, its steady state
on a circle, offsets decaying forwards and backwards, and the shipped circle scenario."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control.reference.kinds import ReferenceKind
from car_control.strategies import make_strategy
from car_control.strategies._steering import SERVO_GAIN
from car_control.strategies.lqr import error_model, lqr_gain, solve_dare
from car_tools.headless import simulate
from car_tools.scenario import load_scenario
from closed_loop_helpers import circle_path, closed_loop, line_path

NAME = "lqr"
RADIUS = 3.0  # m






def riccati_residual(a, b, q, r, p):
    return q + a.T @ p @ a - a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a) - p


def test_declares_rear_axle_path_and_q_identity_r_one():
    s = make_strategy(NAME, 1.0)
    assert s.reference_kind == ReferenceKind.PATH and s.steered_point == "rear_axle"
    assert s.gains.q_weights == (1.0, 1.0, 1.0, 1.0) and s.gains.r_weight == 1.0


@pytest.mark.parametrize("gains, name", [({"r_weight": 0.0}, "r_weight"), ({"q_weights": [1.0, 1.0, 1.0]}, "q_weights"),
                                         ({"period": 0.0}, "period"), ({"min_speed": -1.0}, "min_speed")])
def test_bad_gains_are_refused_by_name(gains, name):
    with pytest.raises(ValueError, match=f"{NAME}.{name}"):
        make_strategy(NAME, 1.0, gains)


@pytest.mark.parametrize("speed", [1.0, 0.3, -1.0, 2.5])
@pytest.mark.parametrize("period", [0.001, 0.02, 0.1])
def test_the_dare_solution_satisfies_the_riccati_equation_and_stabilises(speed, period):
    a, b = error_model(speed, 0.8, period)
    q, r = np.eye(4), np.array([[1.0]])
    p = solve_dare(a, b, q, r)
    assert np.max(np.abs(riccati_residual(a, b, q, r, p))) <= 1e-9 * max(1.0, np.max(np.abs(p)))
    assert np.all(np.linalg.eigvalsh(p) > 0)  # symmetric positive definite
    k = lqr_gain(a, b, q, r)
    assert np.max(np.abs(np.linalg.eigvals(a - b @ k))) < 1.0


def test_the_doubling_agrees_with_the_plain_riccati_iteration():
    """At a coarse period the fixed-point iteration P <- Q + A'PA - ... converges fast: same P."""
    a, b = error_model(1.0, 1.0, 0.2)
    q, r = np.eye(4), np.array([[1.0]])
    p = q.copy()
    for _ in range(5000):
        p = q + a.T @ p @ a - a.T @ p @ b @ np.linalg.solve(r + b.T @ p @ b, b.T @ p @ a)
    np.testing.assert_allclose(solve_dare(a, b, q, r), p, rtol=1e-9, atol=1e-9)


def test_the_gain_is_cached_per_speed():
    s = make_strategy(NAME, 1.0)
    assert s.gain_at(1.0) is s.gain_at(1.0)
    assert not np.allclose(s.gain_at(1.0), s.gain_at(2.0))


@pytest.mark.parametrize("e, theta_e, phi", [(0.3, 0.0, 0.0), (-0.2, 0.4, 0.1)])
def test_the_law_on_a_straight_line(e, theta_e, phi):
    """kappa = 0: delta = -K (e, v sin theta_e, theta_e, v tan(phi) / l)."""
    ell, v = 0.8, 1.0
    s = make_strategy(NAME, ell, {"speed": v})
    out = s.command(0.0, (2.0, e, theta_e, phi), line_path())
    x = np.array([e, v * math.sin(theta_e), theta_e, v * math.tan(phi) / ell])
    delta = -float(s.gain_at(v)[0] @ x)
    assert out.diagnostics["delta"] == pytest.approx(delta, abs=1e-8)
    assert out.steering_rate == pytest.approx(SERVO_GAIN * (delta - phi), abs=1e-7)


@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_steady_state_on_the_circle(speed):
    """On the circle, tangent to it, with phi = atan(l / R): the feedback is zero, delta the feedforward."""
    ell = 1.0
    phi_ss = math.atan(ell / RADIUS)
    out = make_strategy(NAME, ell, {"speed": speed}).command(0.0, (RADIUS, RADIUS, math.pi / 2, phi_ss), circle_path())
    assert abs(out.diagnostics["feedback"]) < 1e-7
    assert out.diagnostics["delta"] == pytest.approx(phi_ss, abs=1e-7)
    assert abs(out.steering_rate) < 1e-5


@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_an_offset_on_a_straight_line_decays_forwards_and_backwards(speed):
    path = line_path()
    start = (15.0, 0.6, 0.2, 0.0)
    log = closed_loop(make_strategy(NAME, 1.0, {"speed": speed, "period": 0.002}), 1.0, start, path, 14.0, 0.002)
    x_end, y_end, theta_end, _ = log.final_state
    assert math.copysign(1.0, x_end - start[0]) == math.copysign(1.0, speed)
    assert abs(y_end) < 2e-3 and abs(theta_end) < 2e-3


def test_low_speed_and_the_centre_of_curvature_are_guarded_and_finite():
    out = make_strategy(NAME, 1.0, {"speed": 0.0}).safe_command(0.0, (2.0, 0.4, 0.1, 0.0), line_path())
    assert "low_speed" in out.guard and math.isfinite(out.steering_rate) and out.drive_velocity == 0.0
    out = make_strategy(NAME, 1.0).safe_command(0.0, (0.0, RADIUS, 0.3, 0.0), circle_path())
    assert "curvature_centre" in out.guard and math.isfinite(out.steering_rate)


def test_the_ideal_circle_scenario_ends_on_the_circle():
    """Issue 11 item 4: the rear axle within 2 cm RMS of the circle over the last 10 s."""
    sc = load_scenario("path_circle_lqr")
    assert sc.strategy.name == NAME and sc.vehicle.wheelbase == 1.0
    assert sc.strategy.gains["period"] == sc.control_period  # the DARE is discretised with the run's period
    arrays, guards, _, _ = simulate(sc)
    tail = arrays["t"] >= sc.duration - 10.0
    radial = np.hypot(arrays["x"][tail], arrays["y"][tail] - RADIUS) - RADIUS
    rms = float(np.sqrt(np.mean(radial ** 2)))
    print(f"path_circle_lqr: rear-axle RMS distance to the circle over the last 10 s = {rms:.3e} m")
    assert rms < 0.02
    assert not guards


def test_a_steering_angle_beyond_the_law_range_does_not_kick():
    """phi near pi/2 (a lagging actuator): the rate term uses phi clipped to max_steering_angle."""
    ell = 1.0
    s = make_strategy(NAME, ell)
    out = s.command(0.0, (2.0, 0.0, 0.0, 1.55), line_path())
    assert out.diagnostics["theta_e_rate"] == pytest.approx(math.tan(s.gains.max_steering_angle) / ell, rel=1e-9)
    assert abs(out.diagnostics["feedback"]) < 0.01
