"""Rear-wheel feedback (Paden et al. 2016) on paths: the law at known states, its steady state on a
circle, offsets decaying forwards and backwards, and the shipped circle scenario."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_control.reference.kinds import ReferenceKind
from car_control.strategies import make_strategy
from car_control.strategies._steering import SERVO_GAIN
from car_control.strategies.rear_wheel_feedback import sinc
from car_tools.headless import simulate
from car_tools.scenario import load_scenario
from closed_loop_helpers import circle_path, closed_loop, line_path

NAME = "rear_wheel_feedback"
RADIUS = 3.0  # m






def test_declares_rear_axle_path_and_paden_defaults():
    s = make_strategy(NAME, 1.0)
    assert s.reference_kind == ReferenceKind.PATH and s.steered_point == "rear_axle"
    assert (s.gains.k_theta, s.gains.k_e) == (1.0, 0.5)


@pytest.mark.parametrize("gains, name", [({"k_e": 0.0}, "k_e"), ({"k_theta": -1.0}, "k_theta"),
                                         ({"max_steering_angle": 2.0}, "max_steering_angle")])
def test_bad_gains_are_refused_by_name(gains, name):
    with pytest.raises(ValueError, match=f"{NAME}.{name}"):
        make_strategy(NAME, 1.0, gains)


def test_sinc_is_one_at_zero_and_continuous():
    assert sinc(0.0) == 1.0
    for x in (1e-5, 1e-4, 2e-4, 0.5, -2.0):
        assert sinc(x) == pytest.approx(math.sin(x) / x, rel=1e-15)


@pytest.mark.parametrize("speed", [1.0, -0.5])
@pytest.mark.parametrize("e, theta_e, phi", [(0.3, 0.0, 0.0), (-0.2, 0.4, 0.1), (0.0, -0.3, -0.05)])
def test_the_law_on_a_straight_line(speed, e, theta_e, phi):
    """kappa = 0: omega / v = -k_theta sign(v) theta_e - k_e sinc(theta_e) e, phi_des = atan(l omega / v)."""
    ell, k_theta, k_e = 0.8, 1.0, 0.5
    out = make_strategy(NAME, ell, {"speed": speed}).command(0.0, (2.0, e, theta_e, phi), line_path())
    curvature = -k_theta * math.copysign(1.0, speed) * theta_e - k_e * sinc(theta_e) * e
    omega = speed * curvature
    phi_des = math.atan(ell * omega / speed)
    assert out.drive_velocity == speed
    assert out.diagnostics["e"] == pytest.approx(e, abs=1e-9)
    assert out.diagnostics["omega"] == pytest.approx(omega, abs=1e-9)
    assert out.steering_rate == pytest.approx(SERVO_GAIN * (phi_des - phi), abs=1e-8)
    if e != 0.0 and theta_e == 0.0:  # a lateral error alone steers (no zero-steer case)
        assert abs(out.steering_rate) > 1.0


@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_steady_state_on_the_circle(speed):
    """On the circle, tangent to it, with phi = atan(l / R): the law asks for exactly that angle."""
    ell = 1.0
    phi_ss = math.atan(ell / RADIUS)
    out = make_strategy(NAME, ell, {"speed": speed}).command(0.0, (RADIUS, RADIUS, math.pi / 2, phi_ss), circle_path())
    assert out.diagnostics["phi_des"] == pytest.approx(phi_ss, abs=1e-7)
    assert abs(out.steering_rate) < 1e-5
    assert out.diagnostics["omega"] == pytest.approx(speed / RADIUS, abs=1e-7)


@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_an_offset_on_a_straight_line_decays_forwards_and_backwards(speed):
    path = line_path()
    start = (15.0, 0.6, 0.2, 0.0)
    log = closed_loop(make_strategy(NAME, 1.0, {"speed": speed}), 1.0, start, path, 14.0, 0.002)
    x_end, y_end, theta_end, _ = log.final_state
    assert math.copysign(1.0, x_end - start[0]) == math.copysign(1.0, speed)  # it went the way v says
    assert abs(y_end) < 2e-3 and abs(theta_end) < 2e-3
    es = [abs(out.diagnostics["e"]) for _, _, out in log]
    assert es[-1] < es[0] / 100


def test_the_centre_of_curvature_is_guarded_and_finite():
    out = make_strategy(NAME, 1.0).safe_command(0.0, (0.0, RADIUS, 0.3, 0.0), circle_path())
    assert "curvature_centre" in out.guard
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)


def test_zero_speed_does_not_divide():
    out = make_strategy(NAME, 1.0, {"speed": 0.0}).command(0.0, (2.0, 0.4, 0.1, 0.0), line_path())
    assert out.drive_velocity == 0.0 and math.isfinite(out.steering_rate)


@pytest.mark.parametrize("scenario", ["path_circle_rear_wheel_feedback"])
def test_the_ideal_circle_scenario_ends_on_the_circle(scenario):
    """Issue 11 item 4: the rear axle within 2 cm RMS of the circle over the last 10 s."""
    sc = load_scenario(scenario)
    assert sc.strategy.name == NAME and sc.vehicle.wheelbase == 1.0
    arrays, guards, _, _ = simulate(sc)
    tail = arrays["t"] >= sc.duration - 10.0
    radial = np.hypot(arrays["x"][tail], arrays["y"][tail] - RADIUS) - RADIUS
    rms = float(np.sqrt(np.mean(radial ** 2)))
    print(f"{scenario}: rear-axle RMS distance to the circle over the last 10 s = {rms:.3e} m")
    assert rms < 0.02
    assert not guards
