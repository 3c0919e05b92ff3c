"""trailer_input_scaling_path_following: (59) generalised to the (2, N + 4) chain in path coordinates.

Closed loops use car_sim.trailers.trailer_rk4 (control period 0.01 s, 4 RK4 substeps) and
Strategy.safe_command, with the path built as the runs build it (kinds.build_reference).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from car_common.bounds import DEFAULT_BOUNDS, state_problem
from car_control.chained_general import repeated_pole_gains
from car_control.reference.kinds import build_reference
from car_control.reference.path import PathSequence
from car_control.strategies import make_strategy
from car_control.strategies._hitch import RECOVERY_SPEED, RECOVERY_STEERING_GAIN
from car_control.strategies.trailer_input_scaling_path_following import recognise_path
from car_control.trailer_chained import CirclePathFrame, chained_point
from trailer_loop_helpers import first_time_within, trailer_closed_loop

NAME = "trailer_input_scaling_path_following"
SCENARIO = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "trailer1_path_circle.yaml"
CIRCLE = {"radius": 3.0, "angular_velocity": 1.0 / 3.0}


def path(curve: str, params: dict, dt: float = 0.01, duration: float = 30.0):
    return build_reference("path", curve, params, 0.0, "forward", (0.0, 0.0, 0.0), wheelbase=1.0,
                           sample_period=dt, duration=duration)


def circle_offset(run, lengths, cx=0.0, cy=3.0, radius=3.0) -> np.ndarray:
    """Signed lateral offset of the last axle from the counter-clockwise circle (left = inside positive), m."""
    p = run.last_axle_poses(lengths)
    return radius - np.hypot(p[:, 0] - cx, p[:, 1] - cy)


def report(label: str, run, d, lengths) -> str:
    return (f"{label}: |d| < 1 mm from t = {first_time_within(run.t, np.abs(d), 1e-3):.1f} s, final |d| "
            f"{abs(d[-1]):.1e} m, peak |v1| {np.abs(run.v1).max():.2f} m/s, |v2| {np.abs(run.v2).max():.2f} rad/s, "
            f"max |beta| {run.max_hitch(lengths):.3f} rad, guards {run.guard_counts()}")


def test_trailer1_path_circle_converges_onto_the_circle():
    with open(SCENARIO) as fh:
        sc = yaml.safe_load(fh)
    veh = sc["vehicle"]
    lengths = tuple(veh["trailers"])
    ref = build_reference("path", sc["reference"]["curve"], sc["reference"]["params"], 0.0, "forward",
                          (0.0, 0.0, 0.0), wheelbase=veh["wheelbase"], sample_period=sc["control_period"],
                          duration=sc["duration"])
    law = make_strategy(NAME, veh["wheelbase"], sc["strategy"]["gains"], lengths)
    run = trailer_closed_loop(law, veh["wheelbase"], lengths, sc["initial_state"], ref, sc["duration"],
                              sc["control_period"], veh.get("substeps", 4))
    d = circle_offset(run, lengths)
    print("\n" + report("trailer1_path_circle (pure loop)", run, d, lengths))
    assert abs(d[0]) == pytest.approx(0.5)
    assert abs(d[-1]) < 1e-3 and np.max(np.abs(d[-500:])) < 1e-3
    assert run.max_hitch(lengths) < law.gains.hitch_limit < math.pi / 2 and run.guard_counts() == {}
    final = run.final
    # on the circle of the last axle (radius R), the car's rear axle is at sqrt(R^2 + d^2): tan beta = d_1 / R
    assert final[2] - final[4] == pytest.approx(math.atan(lengths[0] / 3.0), abs=1e-6)
    # the projection moves at u1 = path_speed along the circle
    angles = np.unwrap(np.arctan2(run.last_axle_poses(lengths)[-200:, 1] - 3.0, run.last_axle_poses(lengths)[-200:, 0]))
    assert 3.0 * (angles[-1] - angles[0]) / (run.t[-1] - run.t[-200]) == pytest.approx(law.gains.path_speed, rel=1e-4)


@pytest.mark.parametrize("speed", [0.5, -0.5])
def test_the_arc_length_dynamics_has_its_poles_at_minus_pole(speed):
    """d(sigma), sigma = |u1| t the distance the projection travelled, follows the linear chain
    y^(n-1) = -sum k_i y^(i-1) (all poles at -pole), forwards and backwards: the chained state of the
    closed loop stays on the solution of that linear system from its initial value, up to the
    zero-order hold (the deviation shrinks with the control period: 2.4 % of the initial size at
    0.01 s, 0.47 % at 0.002 s), and a chain with its poles 20 % off is further away."""
    lengths = (0.8,)
    pole = 1.5
    law = make_strategy(NAME, 1.0, {"path_speed": speed, "pole": pole}, lengths)
    ref = path("circle", CIRCLE)
    q0 = (1.0, -0.2, 0.1, 0.05, 0.0)
    run = trailer_closed_loop(law, 1.0, lengths, q0, ref, 6.0, 0.002)
    n = 5

    def companion(p: float) -> np.ndarray:
        a = np.zeros((n - 1, n - 1))
        a[:-1, 1:] = np.eye(n - 2)
        a[-1, :] = -np.array(repeated_pole_gains(n - 1, p))
        return a

    sgn = 1.0 if speed > 0 else -1.0

    def derivatives(state):   # (d, d', d'', d''') in sigma: sgn^j chi_{j+2} = sgn^j x_{n-j}
        frame = law.frame(state, ref)
        assert isinstance(frame, CirclePathFrame)
        z = chained_point(state, 1.0, lengths, frame).z
        return np.array([sgn ** j * z[n - 1 - j] for j in range(n - 1)])

    y0 = derivatives(run.states[0])
    worst = wrong = 0.0
    for i in range(0, len(run.t), 100):
        actual, sigma = derivatives(run.states[i]), abs(speed) * run.t[i]
        worst = max(worst, float(np.max(np.abs(actual - scipy.linalg.expm(companion(pole) * sigma) @ y0))))
        wrong = max(wrong, float(np.max(np.abs(actual - scipy.linalg.expm(companion(1.2 * pole) * sigma) @ y0))))
    scale = float(np.max(np.abs(y0)))
    print(f"\nu1 = {speed:+} m/s: largest deviation of (d, d', d'', d''') from the linear chain with poles at "
          f"-{pole}/m: {worst:.1e} (initial size {scale:.2f}; poles 20 % off: {wrong:.1e}); final |d| "
          f"{abs(derivatives(run.states[-1])[0]):.1e} m")
    assert worst < 1e-2 * scale and wrong > 3 * worst
    assert np.all(run.v1 * sgn > 0)        # backwards along the path is the car reversing


def test_it_follows_a_straight_line():
    lengths = (1.0,)
    ref = path("line", {"speed": 1.0}, duration=40.0)
    law = make_strategy(NAME, 1.0, {"path_speed": 1.0}, lengths)
    run = trailer_closed_loop(law, 1.0, lengths, (1.0, 0.5, 0.2, 0.0, 0.0), ref, 20.0, 0.01)
    d = run.last_axle_poses(lengths)[:, 1]
    print("\n" + report("line y = 0 from 0.5 m off, heading 0.2 rad", run, d, lengths))
    assert abs(d[-1]) < 1e-4 and run.guard_counts() == {}


def test_backwards_on_the_circle_converges_too_in_the_ideal_model():
    """Reversing (u1 < 0, the trailer first) is measured, not refused: the same start converges."""
    lengths = (1.0,)
    law = make_strategy(NAME, 1.0, {"path_speed": -1.0}, lengths)
    run = trailer_closed_loop(law, 1.0, lengths, (1.0, -0.5, 0.0, 0.0, 0.0), path("circle", CIRCLE), 30.0, 0.01)
    d = circle_offset(run, lengths)
    print("\n" + report("backwards on the circle, from 0.5 m outside", run, d, lengths))
    assert abs(d[-1]) < 1e-3 and np.all(run.v1 < 0) and run.max_hitch(lengths) < 1.2


def test_only_circles_and_lines_are_followed():
    circle = recognise_path(path("circle", {"radius": 2.0, "angular_velocity": -0.5}), 1e-3)
    assert circle.kind == "circle" and circle.direction == -1 and circle.c == pytest.approx(2.0, abs=1e-6)
    assert (circle.a, circle.b) == pytest.approx((0.0, 2.0), abs=1e-6)   # the curve starts at (0, 0), clockwise
    line = recognise_path(path("line", {"speed": 1.0}), 1e-3)
    assert line.kind == "line" and line.c == pytest.approx(0.0)
    law = make_strategy(NAME, 1.0, {}, (1.0,))
    with pytest.raises(ValueError, match=r"circle and straight-line paths only.*from a line and .* from a circle"):
        law.safe_command(0.0, (1.0, -0.5, 0.0, 0.0, 0.0), path("sinusoid", {}))
    xs = np.concatenate([np.linspace(0.0, 4.0, 41), np.linspace(3.9, 0.0, 40)])
    cusp = PathSequence.from_points(xs, np.where(np.arange(len(xs)) > 40, 0.01, 0.0))
    with pytest.raises(ValueError, match="PathSequence"):
        law.safe_command(0.0, (1.0, -0.5, 0.0, 0.0, 0.0), cusp)


def test_guards_and_gains():
    law = make_strategy(NAME, 1.0, {}, (1.0,))
    assert law.k == tuple(repeated_pole_gains(4, 1.0)) == (1.0, 4.0, 6.0, 4.0)
    assert make_strategy(NAME, 1.0, {"pole": 2.0}, (1.0, 1.0)).k == (32.0, 80.0, 80.0, 40.0, 10.0)
    ref = path("circle", CIRCLE)
    out = law.safe_command(0.0, (1.0, -0.5, 1.56, 0.3, 0.0), ref)      # beta = 1.56 rad: the recovery
    assert (out.drive_velocity, out.steering_rate, out.guard) == \
        (RECOVERY_SPEED, -RECOVERY_STEERING_GAIN * 0.3, "chained_domain hitch_limit")
    assert out.diagnostics["chained_problem"] == "hitch_1"
    out = law.safe_command(0.0, (1.0, -0.5, 2.0, 0.0, 2.0), ref)       # across the tangent
    assert out.guard == "chained_domain" and out.diagnostics["chained_problem"] == "last_heading"
    with pytest.raises(ValueError, match=r"trailer_input_scaling_path_following\.path_speed must be"):
        make_strategy(NAME, 1.0, {"path_speed": 0.0}, (1.0,))
    with pytest.raises(ValueError, match=r"trailer_input_scaling_path_following\.pole must be"):
        make_strategy(NAME, 1.0, {"pole": -1.0}, (1.0,))
    assert law.steered_point == "last_trailer_axle" and law.uses_trailers


_sane = st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(-7.0, 7.0), st.floats(-1.4, 1.4),
                  st.floats(-1.4, 1.4))
_wild = st.tuples(st.floats(allow_nan=True, allow_infinity=True), st.floats(-5.0, 5.0), st.floats(-7.0, 7.0),
                  st.sampled_from([0.0, 1.5708, 3.0, math.nan]), st.floats(-3.0, 3.0))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(speed=st.sampled_from([1.0, -0.7]), which=st.sampled_from(["circle", "line"]),
       run=st.lists(st.tuples(st.floats(1e-3, 0.5), st.one_of(_sane, _sane, _wild)), min_size=1, max_size=15))
def test_every_command_on_a_circle_or_a_line_is_finite_within_the_bounds(speed, which, run):
    """The shared fuzz (test_fuzz_strategies) for the paths this law accepts: (car state, hitch angle)."""
    ref = _FUZZ_PATHS[which]
    law = make_strategy(NAME, 0.5, {"path_speed": speed}, (0.3,))
    t = 0.0
    for dt, (x, y, theta, phi, beta) in run:
        t += dt
        state = (x, y, theta, phi, theta - beta)
        out = law.safe_command(t, state, ref)
        assert math.isfinite(out.drive_velocity) and math.isfinite(out.steering_rate)
        assert abs(out.drive_velocity) <= DEFAULT_BOUNDS.max_speed
        assert abs(out.steering_rate) <= DEFAULT_BOUNDS.max_steering_rate
        assert out.refused == state_problem(DEFAULT_BOUNDS, *state[:4])


_FUZZ_PATHS = {"circle": path("circle", {"radius": 2.0}), "line": path("line", {"speed": 1.0})}


def test_two_trailers_follow_the_circle_too():
    lengths = (1.0, 1.0)
    law = make_strategy(NAME, 1.0, {"path_speed": 1.0}, lengths)
    assert law.k == (1.0, 5.0, 10.0, 10.0, 5.0)     # five poles at -1/m
    run = trailer_closed_loop(law, 1.0, lengths, (2.0, -0.5, 0.0, 0.0, 0.0, 0.0), path("circle", CIRCLE), 25.0, 0.01)
    d = circle_offset(run, lengths)
    print("\n" + report("two trailers on the circle, from 0.5 m outside", run, d, lengths))
    assert abs(d[0]) == pytest.approx(0.5) and abs(d[-1]) < 1e-3
    assert run.max_hitch(lengths) < 1.2 and run.guard_counts() == {}
