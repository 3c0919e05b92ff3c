"""input_scaling_path_parking: (58)-(59) with u1 scheduled by the arc length left, and the
park_reeds_shepp scenario (plan, then track)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_common.frames import wrap_angle
from car_control.reference.kinds import ReferenceKind
from car_control.reference.path import SampledPath
from car_control.strategies import make_strategy
from closed_loop_helpers import closed_loop

NAME = "input_scaling_path_parking"


def test_declares_path_reference_and_checks_its_gains():
    s = make_strategy(NAME, 1.0)
    assert s.reference_kind == ReferenceKind.PATH and s.steered_point == "rear_axle"
    for bad in [{"slow_distance": 0.0}, {"min_speed_fraction": 0.0}, {"min_speed_fraction": 1.5}]:
        with pytest.raises(ValueError):
            make_strategy(NAME, 1.0, bad)


def test_stops_at_the_end_of_a_line_with_the_exponential_schedule():
    """On a straight path started on it, ds/dt = path_speed min(1, (L - s)/slow_distance): the
    car drives at path_speed until slow_distance before the end, then s -> L as
    L - s = slow_distance exp(-(path_speed/slow_distance)(t - t1)), t1 = (L - slow_distance)/path_speed."""
    length, speed, slow = 3.0, 0.5, 0.5
    xs = np.linspace(0.0, length, 301)
    path = SampledPath.from_points(xs, np.zeros_like(xs))
    strategy = make_strategy(NAME, 1.0, {"path_speed": speed, "slow_distance": slow})
    log = closed_loop(strategy, 1.0, (0.0, 0.0, 0.0, 0.0), path, 12.0, 0.001)
    t1 = (length - slow) / speed
    for t, state, out in log[::500]:
        expected = length - slow * math.exp(-(speed / slow) * (t - t1)) if t > t1 else speed * t
        assert state[0] == pytest.approx(expected, abs=2e-3)
    assert log.final_state[0] == pytest.approx(length - slow * math.exp(-(speed / slow) * (12.0 - t1)), abs=2e-3)
    assert log[-1][2].drive_velocity == pytest.approx(0.0, abs=1e-3)


def test_park_reeds_shepp_ends_within_5_cm_and_0_05_rad_of_the_goal():
    from car_tools.headless import run_headless
    from car_tools.scenario import load_scenario

    scenario = load_scenario("park_reeds_shepp")
    result = run_headless(scenario, None, figures=False)
    a = result.arrays
    x, y, theta = a["x"], a["y"], a["theta"]
    position = np.hypot(x, y)
    heading = np.abs([wrap_angle(v) for v in theta])
    assert position[-1] < 0.05 and heading[-1] < 0.05
    inside = (position <= 0.05) & (heading <= 0.05)
    entered = a["t"][np.nonzero(~inside)[0][-1] + 1]
    print(f"park_reeds_shepp: final |p| {position[-1]:.2e} m, |theta| {heading[-1]:.2e} rad, "
          f"within tolerance from t = {entered:.2f} s")
    assert entered < scenario.duration - 10.0   # it stays parked, not just passing through
    # It drove the plan's both directions: forward, back, forward.
    v1 = a["v1"]
    assert v1.min() < -0.1 and v1.max() > 0.1
