"""Pure pursuit (Coulter 1992) on the rear axle: closed forms, steady states, the circle task."""
from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from car_control.reference.kinds import ReferenceKind
from car_control.strategies import make_strategy
from car_control.strategies.pure_pursuit import carrot_curvature, regulated_speed
from car_tools.headless import simulate
from car_tools.scenario import load_scenario
from closed_loop_helpers import circle_path, closed_loop, line_path

NAME = "pure_pursuit"
PERIOD = 0.005  # s






def test_declares_path_rear_axle_and_usual_defaults():
    s = make_strategy(NAME, 1.0)
    assert s.reference_kind == ReferenceKind.PATH and s.steered_point == "rear_axle"
    g = s.gains
    assert (g.path_speed, g.lookahead_gain, g.lookahead_min) == (1.0, 0.1, 2.0)
    assert (g.regulate_speed, g.regulated_min_radius, g.regulated_min_speed) == (0, 0.9, 0.25)


@pytest.mark.parametrize("gains, name", [({"lookahead_min": 0.0}, "pure_pursuit.lookahead_min"),
                                         ({"lookahead_gain": -0.1}, "pure_pursuit.lookahead_gain"),
                                         ({"regulate_speed": 2}, "pure_pursuit.regulate_speed"),
                                         ({"servo_gain": 0.0}, "pure_pursuit.servo_gain"),
                                         ({"lookahed": 1.0}, "pure_pursuit.lookahed")])
def test_bad_gains_refused_by_name(gains, name):
    with pytest.raises(ValueError, match=name.replace(".", r"\.")):
        make_strategy(NAME, 1.0, gains)


@pytest.mark.parametrize("radius", [0.5, 3.0, 10.0])
@pytest.mark.parametrize("arc", [0.3, 2.1, 4.0])
def test_a_carrot_on_the_circle_gives_its_curvature_whatever_the_lookahead(radius, arc):
    # The car at the origin heading +x on the circle around (0, R): a carrot an arc length ahead on it.
    a = arc / radius
    x_b, y_b = radius * math.sin(a), radius * (1.0 - math.cos(a))
    assert carrot_curvature(x_b, y_b) == pytest.approx(1.0 / radius, rel=1e-12)
    assert carrot_curvature(-x_b, y_b) == pytest.approx(1.0 / radius, rel=1e-12)  # behind: same arc


def test_carrot_at_the_car_steers_straight():
    assert carrot_curvature(0.0, 0.0) == 0.0


def test_regulated_speed_closed_form():
    assert regulated_speed(1.0, 1 / 3.0, 0.9, 0.25) == 1.0               # radius 3 m > 0.9 m
    assert regulated_speed(1.0, 2.0, 0.9, 0.25) == pytest.approx(0.5 / 0.9)
    assert regulated_speed(-1.0, 2.0, 0.9, 0.25) == pytest.approx(-0.5 / 0.9)
    assert regulated_speed(1.0, 10.0, 0.9, 0.25) == 0.25                  # floor
    assert regulated_speed(0.1, 10.0, 0.9, 0.25) == 0.1                   # never faster than asked


@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_steady_state_on_a_circle_is_atan_l_over_r(speed):
    radius, wheelbase = 3.0, 1.0
    path = circle_path(radius, cy=0.0)
    heading = 0.0  # at (0, -R) the tangent of the counter-clockwise circle is +x, backwards too
    start = (0.0, -radius, heading, math.atan(wheelbase / radius))
    log = closed_loop(make_strategy(NAME, wheelbase, {"path_speed": speed}), wheelbase, start, path, 10.0, PERIOD)
    tail = [out for t, _, out in log if t > 5.0]
    assert all(math.copysign(1, o.drive_velocity) == speed for o in tail)
    for o in tail:
        assert o.diagnostics["delta"] == pytest.approx(math.atan(wheelbase / radius), abs=2e-4)
        assert abs(o.diagnostics["d"]) < 1e-4


@pytest.mark.parametrize("speed", [1.0, -1.0])
def test_lateral_error_on_a_straight_line_decays(speed):
    path = line_path(-20.0)
    log = closed_loop(make_strategy(NAME, 1.0, {"path_speed": speed}), 1.0, (0.0, 0.8, 0.0, 0.0), path, 25.0, PERIOD)
    d = np.array([abs(out.diagnostics["d"]) for _, _, out in log])
    t = np.array([t for t, _, _ in log])
    assert d[0] == pytest.approx(0.8, abs=1e-9)
    assert d[t > 15.0].max() < 5e-3 * d[0]
    assert d[t > 20.0].max() <= d[(t > 10.0) & (t < 15.0)].max()
    assert all(math.copysign(1, out.drive_velocity) == speed for _, _, out in log)


def test_regulated_speed_on_a_tight_circle():
    radius = 0.5
    path = circle_path(radius, cy=0.0)
    start = (0.0, -radius, 0.0, math.atan(1.0 / radius) * 0.5)
    gains = {"regulate_speed": 1, "lookahead_min": 0.3, "lookahead_gain": 0.0, "max_steering_angle": 1.4}
    log = closed_loop(make_strategy(NAME, 0.3, gains), 0.3, start, path, 8.0, PERIOD)
    tail = [out for t, _, out in log if t > 6.0]
    for o in tail:
        assert o.drive_velocity == pytest.approx(radius / 0.9, rel=0.02)
    plain = make_strategy(NAME, 0.3, {k: v for k, v in gains.items() if k != "regulate_speed"})
    assert plain.safe_command(0.0, start, path).drive_velocity == 1.0


@pytest.mark.parametrize("scenario", ["path_circle_pure_pursuit", "path_circle_pure_pursuit_realistic"])
def test_circle_task_rear_axle_within_2_cm_rms_over_the_last_10_s(scenario):
    sc = load_scenario(scenario)
    assert sc.strategy.name == NAME and sc.vehicle.wheelbase == 1.0 and sc.duration == 30.0
    arrays, guards, _, _ = simulate(sc)
    err = np.abs(np.hypot(arrays["x"], arrays["y"] - 3.0) - 3.0)
    tail = arrays["t"] >= arrays["t"][-1] - 10.0
    rms = math.sqrt(float(np.mean(err[tail] ** 2)))
    assert np.all(np.isfinite(arrays["v2"]))
    if scenario.endswith("_realistic"):
        assert rms < 0.1  # the issue sets no threshold (RMS reported); a sanity bound: it stays on the circle
    else:
        assert err[0] == pytest.approx(0.5, abs=1e-9)  # start 0.5 m outside
        assert rms < 0.02 and not guards
        assert arrays["phi"][-1] == pytest.approx(math.atan(1.0 / 3.0), abs=1e-3)


@settings(max_examples=150, deadline=None)
@given(x=st.floats(-10, 10), y=st.floats(-10, 10), theta=st.floats(-4, 4), phi=st.floats(-1.5, 1.5),
       speed=st.floats(-3, 3), regulate=st.integers(0, 1))
def test_commands_always_finite(x, y, theta, phi, speed, regulate):
    s = make_strategy(NAME, 1.0, {"path_speed": speed, "regulate_speed": regulate})
    out = s.command(0.0, (x, y, theta, phi), _PATH)
    assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
    assert all(isinstance(v, str) or math.isfinite(v) for v in out.diagnostics.values())


_PATH = circle_path(3.0, 0.0, 3.0)


def _offset_of_the_lookahead_denominator_form(radius: float, lookahead: float) -> float:
    """r - R (m) solving 2 sin(alpha(r)) / L_f = 1/r: a car on a concentric circle of radius r, carrot
    on the path an arc L_f ahead of its projection (bisection on r in (R, R + 0.5))."""
    a = lookahead / radius

    def residual(r):
        x_b, y_b = radius * math.sin(a), r - radius * math.cos(a)
        return 2.0 * y_b / math.hypot(x_b, y_b) / lookahead - 1.0 / r

    lo, hi = radius, radius + 0.5
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if residual(mid) > 0 else (mid, hi)  # residual(R) < 0 < residual(R + 0.5)
    return 0.5 * (lo + hi) - radius


def test_the_lookahead_in_the_denominator_would_settle_outside_the_circle(monkeypatch):
    # Why the law uses the carrot's true distance: with Coulter's 2 sin(alpha) / L_f instead, the
    # circle task settles on the concentric circle the steady-state equation predicts (1.3 cm out).
    import car_control.strategies.pure_pursuit as module
    lookahead = 0.1 * 1.0 + 2.0
    monkeypatch.setattr(module, "carrot_curvature",
                        lambda x_b, y_b: 2.0 * y_b / (math.hypot(x_b, y_b) * lookahead) if (x_b or y_b) else 0.0)
    arrays, *_ = simulate(load_scenario("path_circle_pure_pursuit"))
    offset = float(np.hypot(arrays["x"][-1], arrays["y"][-1] - 3.0) - 3.0)
    expected = _offset_of_the_lookahead_denominator_form(3.0, lookahead)
    assert expected > 0.01
    assert offset == pytest.approx(expected, rel=0.02)


def test_follows_a_path_with_a_cusp_reversing_after_it():
    from car_control.reference.path import PathSequence
    xs = np.concatenate([np.linspace(0, 8, 81), np.linspace(8, 0, 81)[1:]])
    ys = np.concatenate([np.zeros(81), 0.05 * np.linspace(0, 8, 81)[1:] ** 2])
    path = PathSequence.from_points(xs, ys)
    log = closed_loop(make_strategy(NAME, 1.0, {"lookahead_min": 1.0}), 1.0, (0.0, 0.2, 0.0, 0.0), path, 15.5, PERIOD)
    before = [out for t, _, out in log if t < 7.5]
    after = [out for t, _, out in log if t > 9.0]
    assert all(o.drive_velocity > 0 and o.diagnostics["segment"] == 0 for o in before)
    assert all(o.drive_velocity < 0 and o.diagnostics["segment"] == 1 for o in after)
    assert max(abs(o.diagnostics["d"]) for o in after if o.diagnostics["s"] > 2.0) < 0.05
