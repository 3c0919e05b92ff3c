"""The chapter's laws on the shipped circle and parking tasks (issue 11, item 4): the ideal
path_circle runs end on the circle (rear axle within 2 cm RMS over the last 10 s), the realistic
twins are the same task with the realistic profile, and the park tasks are the 1 m sideways move
with the steering limited to 0.6 rad."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_tools.headless import run_headless
from car_tools.scenario import load_scenario

CHAPTER_PATH_FOLLOWERS = ("input_scaling_path_following", "smooth_time_varying")
PARKERS = ("smooth_time_varying", "nonsmooth_time_varying")


def _circle_distance(arrays):
    """|hypot(x, y - 3) - 3| of the rear axle, m: the distance to the circle of radius 3 around (0, 3)."""
    return np.abs(np.hypot(arrays["x"], arrays["y"] - 3.0) - 3.0)


@pytest.mark.parametrize("strategy", CHAPTER_PATH_FOLLOWERS)
def test_circle_scenarios_share_the_task(strategy):
    ideal = load_scenario(f"path_circle_{strategy}")
    real = load_scenario(f"path_circle_{strategy}_realistic")
    for sc in (ideal, real):
        assert sc.strategy.name == strategy
        assert sc.vehicle.wheelbase == 1.0 and sc.duration == 30.0 and sc.control_period == 0.001
        assert sc.initial_state == pytest.approx((0.0, -0.5, 0.0, 0.0))
        assert sc.reference.kind == "path"
        assert sc.description
    assert ideal.raw["vehicle"]["profile"] == "ideal" and real.raw["vehicle"]["profile"] == "realistic"
    assert math.isinf(ideal.vehicle.actuators.steering_angle_limit)
    assert real.vehicle.actuators.steering_angle_limit < math.inf and real.vehicle.noise.position_std > 0
    assert ideal.strategy.gains == real.strategy.gains


@pytest.mark.parametrize("strategy", CHAPTER_PATH_FOLLOWERS)
def test_ideal_circle_run_ends_on_the_circle(strategy, tmp_path):
    from car_tools.compare import compare_run

    res = run_headless(load_scenario(f"path_circle_{strategy}"), tmp_path / "run", figures=False)
    t = res.arrays["t"]
    d = _circle_distance(res.arrays)
    last = t >= t[-1] - 10.0
    assert d[0] == pytest.approx(0.5)
    assert math.sqrt(np.mean(d[last] ** 2)) < 0.02
    m = compare_run(res.out_dir).metrics
    assert m["steered_point"] == "rear_axle"
    assert m["rms_after"] == pytest.approx(math.sqrt(np.mean(d[last] ** 2)), rel=1e-2, abs=1e-6)
    # it does drive round: the heading gains about 2 pi per 6 pi s after the transient
    assert res.arrays["theta"][-1] - res.arrays["theta"][0] > 1.5 * math.pi


@pytest.mark.parametrize("strategy", PARKERS)
def test_park_task_is_a_sideways_metre_with_the_steering_limited(strategy, tmp_path):
    sc = load_scenario(f"park_{strategy}")
    assert sc.strategy.name == strategy and sc.duration == 60.0 and sc.vehicle.wheelbase == 1.0
    assert sc.initial_state == pytest.approx((0.0, 1.0, 0.0, 0.0))
    assert sc.reference.kind == "goal"
    assert sc.vehicle.actuators.steering_angle_limit == 0.6
    res = run_headless(sc, tmp_path / "run", figures=False)
    phi = res.arrays["phi"]
    assert np.all(np.isfinite(phi)) and np.max(np.abs(phi)) <= 0.6 + 1e-9
    # the stabiliser moves the car towards the goal: its closest approach is nearer than the start
    dist = np.hypot(res.arrays["x"], res.arrays["y"])
    assert np.min(dist) < 0.5
