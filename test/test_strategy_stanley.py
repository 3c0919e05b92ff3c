"""Stanley (Hoffmann et al. 2007) on the front axle: closed forms, steady states, the circle task."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.reference.kinds import ReferenceKind
from car_control.strategies import make_strategy
from car_control.strategies.stanley import stanley_steering
from car_tools.headless import simulate
from car_tools.scenario import load_scenario
from closed_loop_helpers import circle_path, closed_loop, line_path

NAME = "stanley"
PERIOD = 0.005  # s






def front(state, wheelbase):
    x, y, theta, _ = state
    return x + wheelbase * math.cos(theta), y + wheelbase * math.sin(theta)


def test_declares_path_front_axle_and_usual_defaults():
    s = make_strategy(NAME, 1.0)
    assert s.reference_kind == ReferenceKind.PATH and s.steered_point == "front_axle"
    assert (s.gains.k, s.gains.k_soft, s.gains.path_speed) == (0.5, 1.0, 1.0)


@pytest.mark.parametrize("gains, name", [({"path_speed": -1.0}, "stanley.path_speed"),  # forward only
                                         ({"path_speed": 0.0}, "stanley.path_speed"),
                                         ({"k": 0.0}, "stanley.k"), ({"k_soft": 0.0}, "stanley.k_soft"),
                                         ({"ksoft": 1.0}, "stanley.ksoft")])
def test_bad_gains_refused_by_name(gains, name):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        make_strategy(NAME, 1.0, gains)


def test_steering_law_closed_form():
    assert stanley_steering(0.2, 0.0, 1.0, 0.5, 1.0) == 0.2
    assert stanley_steering(0.0, 1.0, 1.0, 0.5, 1.0) == pytest.approx(math.atan(0.25))
    assert stanley_steering(0.1, -2.0, 3.0, 0.5, 1.0) == pytest.approx(0.1 - math.atan(0.25))
    assert abs(stanley_steering(0.0, 1e9, 0.0, 0.5, 1.0)) < math.pi / 2  # bounded at any error


def test_the_law_sees_the_front_axle_error():
    s = make_strategy(NAME, 2.0)
    out = s.safe_command(0.0, (0.0, 0.3, 0.0, 0.0), line_path(-20.0))
    assert out.diagnostics["d"] == pytest.approx(0.3, abs=1e-9)
    assert out.diagnostics["delta"] == pytest.approx(-math.atan(0.5 * 0.3 / 2.0), abs=1e-9)
    tilted = s.safe_command(0.0, (0.0, 0.0, 0.1, 0.0), line_path(-20.0))  # front axle at 2 sin(0.1) left
    assert tilted.diagnostics["d"] == pytest.approx(2.0 * math.sin(0.1), abs=1e-9)


def test_steady_state_on_a_circle_front_axle_on_it_rear_axle_inside():
    radius, wheelbase = 3.0, 1.0
    path = circle_path(radius, cy=0.0)
    phi = math.asin(wheelbase / radius)
    rear_radius = math.sqrt(radius ** 2 - wheelbase ** 2)
    start = (0.0, -radius, 0.0, 0.0)  # the rear axle on the circle: the front axle 0.16 m outside
    log = closed_loop(make_strategy(NAME, wheelbase), wheelbase, start, path, 30.0, PERIOD)
    tail = [(st_, out) for t, st_, out in log if t > 25.0]
    for state, out in tail:
        assert abs(out.diagnostics["d"]) < 1e-3
        assert math.hypot(*front(state, wheelbase)) == pytest.approx(radius, abs=1e-3)
        assert math.hypot(state[0], state[1]) == pytest.approx(rear_radius, abs=1e-3)
        assert state[3] == pytest.approx(phi, abs=1e-3)
        assert out.drive_velocity == 1.0


def test_cross_track_error_on_a_line_follows_hoffmanns_error_dynamics():
    # Straight path, small error: e' = -v_f sin(atan(k e / (k_soft + v))) with the front axle's speed
    # v_f = v / cos(delta) (Hoffmann et al. 2007, with the rear-drive model (4)); the servo lag is small.
    wheelbase, k, k_soft, v = 1.0, 0.5, 1.0, 1.0
    e0 = 0.2
    log = closed_loop(make_strategy(NAME, wheelbase), wheelbase, (-wheelbase, e0, 0.0, 0.0), line_path(-20.0), 12.0,
                      PERIOD)

    def rhs(e):
        a = math.atan(k * e / (k_soft + v))
        return -v / math.cos(a) * math.sin(a)

    times = [2.0, 4.0, 8.0, 12.0 - PERIOD]
    model, e, h = [], e0, 1e-3  # RK4 on the scalar error ODE
    for n in range(int(round(times[-1] / h)) + 1):
        if any(abs(n * h - t) < h / 2 for t in times):
            model.append(e)
        k1 = rhs(e)
        k2 = rhs(e + h / 2 * k1)
        k3 = rhs(e + h / 2 * k2)
        k4 = rhs(e + h * k3)
        e += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    assert len(model) == len(times)
    by_t = {round(t, 6): out.diagnostics["d"] for t, _, out in log}
    for t, expected in zip(times, model):
        assert by_t[round(t, 6)] == pytest.approx(expected, rel=0.05, abs=1e-4)
    assert abs(by_t[round(times[-1], 6)]) < 0.1 * e0


@pytest.mark.parametrize("scenario", ["path_circle_stanley", "path_circle_stanley_realistic"])
def test_circle_task_front_axle_within_2_cm_rms_over_the_last_10_s(scenario):
    sc = load_scenario(scenario)
    assert sc.strategy.name == NAME and sc.vehicle.wheelbase == 1.0 and sc.duration == 30.0
    arrays, guards, _, _ = simulate(sc)
    wb = sc.vehicle.wheelbase
    fx, fy = arrays["x"] + wb * np.cos(arrays["theta"]), arrays["y"] + wb * np.sin(arrays["theta"])
    err = np.abs(np.hypot(fx, fy - 3.0) - 3.0)
    tail = arrays["t"] >= arrays["t"][-1] - 10.0
    rms = math.sqrt(float(np.mean(err[tail] ** 2)))
    assert np.all(arrays["v1"] > 0)  # forward only
    if scenario.endswith("_realistic"):
        assert rms < 0.1  # the issue sets no threshold (RMS reported); a sanity bound: it stays on the circle
    else:
        assert err[0] == pytest.approx(math.hypot(1.0, 3.5) - 3.0, abs=1e-9)  # front axle at (1, -0.5)
        assert rms < 0.02 and not guards
        assert arrays["phi"][-1] == pytest.approx(math.asin(1.0 / 3.0), abs=2e-3)


@settings(max_examples=150, deadline=None)
@given(x=st.floats(-10, 10), y=st.floats(-10, 10), theta=st.floats(-4, 4), phi=st.floats(-1.5, 1.5),
       speed=st.floats(0.01, 3))
def test_commands_always_finite(x, y, theta, phi, speed):
    s = make_strategy(NAME, 1.0, {"path_speed": speed})
    out = s.command(0.0, (x, y, theta, phi), _PATH)
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
    assert all(isinstance(v, str) or math.isfinite(v) for v in out.diagnostics.values())


_PATH = circle_path(3.0, 0.0, 3.0)
