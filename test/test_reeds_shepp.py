"""Reeds-Shepp parking paths from OMPL (car_control/reference/reeds_shepp.py) and the path source
``reeds_shepp`` that carries them to the planner and the headless runner alike."""
from __future__ import annotations

import math

import numpy as np
import pytest

from car_common.frames import wrap_angle
from car_control.curves import make_curve
from car_control.nodes.planner_node import build, parameter_table
from car_control.nodes.reference_wire import msg_to_path
from car_control.reference.builder import path_from_points
from car_control.reference.kinds import ReferenceKind, build_reference, build_reference_from_spec
from car_control.reference.path import PathSequence, find_cusps
from car_control.reference.reeds_shepp import (
    STEERING_MARGIN,
    distance,
    plan,
    turning_radius_from_steering,
)

pytest.importorskip("ompl")

RADIUS = turning_radius_from_steering(1.0, 0.6)
CASES = [((0.0, 1.0, 0.0), (0.0, 0.0, 0.0)),          # the parking task: 1 m sideways
         ((0.0, 0.0, 0.0), (-2.0, 0.0, 0.0)),         # straight back
         ((1.0, -0.5, 0.5), (-1.5, 2.0, -2.5)),
         ((0.0, 0.0, 0.0), (0.3, 0.4, math.pi / 2))]


def test_turning_radius_is_wheelbase_over_tan_of_the_steering():
    assert turning_radius_from_steering(1.0, 0.6) == pytest.approx(1.0 / math.tan(0.6), rel=1e-15)
    assert turning_radius_from_steering(2.0, math.pi / 4) == pytest.approx(2.0)
    assert turning_radius_from_steering(1.0, 0.6, STEERING_MARGIN) == pytest.approx(1.0 / math.tan(0.5))
    for bad in [(0.0, 0.6), (1.0, 0.0), (1.0, math.pi / 2), (1.0, math.nan), (1.0, 0.6, 0.6)]:
        with pytest.raises(ValueError):
            turning_radius_from_steering(*bad)


@pytest.mark.parametrize("start, goal", CASES)
def test_plan_starts_at_start_ends_at_goal_and_has_omplss_length(start, goal):
    p = plan(start, goal, RADIUS)
    assert (p.x[0], p.y[0]) == pytest.approx(start[:2], abs=1e-6)
    assert wrap_angle(p.theta[0] - start[2]) == pytest.approx(0.0, abs=1e-6)
    assert (p.x[-1], p.y[-1]) == pytest.approx(goal[:2], abs=1e-6)
    assert wrap_angle(p.theta[-1] - goal[2]) == pytest.approx(0.0, abs=1e-6)
    assert p.length == pytest.approx(distance(start, goal, RADIUS), rel=1e-12)
    assert p.s[0] == 0.0 and p.s[-1] == pytest.approx(p.length, rel=1e-12)
    # The samples lie on the path: the chords add up to its length (to the chord error of the arcs).
    chords = np.hypot(np.diff(p.x), np.diff(p.y))
    assert chords.sum() == pytest.approx(p.length, rel=1e-4)
    # Every 1 cm, the cusp points added (one replaces a sample closer than a quarter spacing).
    assert chords.max() <= 1.25 * (p.length / math.ceil(p.length / 0.01)) + 1e-9


@pytest.mark.parametrize("start, goal", CASES)
def test_curvature_never_exceeds_one_over_the_radius(start, goal):
    p = plan(start, goal, RADIUS)
    ds = np.diff(p.s)
    dtheta = np.abs([wrap_angle(b - a) for a, b in zip(p.theta, p.theta[1:])])
    assert np.all(dtheta <= ds / RADIUS * (1 + 1e-6) + 1e-12)
    if goal[1] != start[1] or goal[2] != start[2]:
        assert np.max(dtheta / ds) == pytest.approx(1.0 / RADIUS, rel=1e-6)  # it does turn at the limit


def test_cusps_are_where_the_direction_of_travel_flips():
    p = plan((0.0, 1.0, 0.0), (0.0, 0.0, 0.0), RADIUS)
    flips = [i for i in range(1, len(p.directions)) if p.directions[i] != p.directions[i - 1]]
    assert list(p.cusps) == flips
    assert len(p.cusps) == 2 and list(p.directions[:3]) == [1, 1, 1]  # forward, back, forward
    # Travel along the heading: +1 where the chord goes along theta, -1 against it.
    for i, d in enumerate(p.directions):
        along = (p.x[i + 1] - p.x[i]) * math.cos(p.theta[i]) + (p.y[i + 1] - p.y[i]) * math.sin(p.theta[i])
        assert math.copysign(1, along) == d
    # The cusp samples are the points where the motion turns back: the path's own cusp finder
    # (chords at more than 90 degrees) finds the very same samples.
    assert find_cusps(p.x, p.y) == list(p.cusps)
    path = path_from_points(p.x, p.y)
    assert isinstance(path, PathSequence) and len(path.segments) == 3
    ends = [(seg.x[-1], seg.y[-1]) for seg in path.segments[:-1]]
    np.testing.assert_allclose(ends, [(p.x[i], p.y[i]) for i in p.cusps], atol=1e-3)  # fitted, smoothed ends


def test_a_straight_reverse_has_no_cusp_and_goes_backward():
    p = plan((0.0, 0.0, 0.0), (-2.0, 0.0, 0.0), RADIUS)
    assert p.cusps == () and set(p.directions) == {-1}
    assert p.length == pytest.approx(2.0, rel=1e-12)


def test_bad_input_is_refused():
    for args in [((0, 0), (1, 0, 0), 1.0), ((0, 0, 0), (1, math.nan, 0), 1.0), ((0, 0, 0), (1, 0, 0), 0.0),
                 ((0, 0, 0), (0, 0, 0), 1.0), ((0, 0, 0), (1, 0, 0), math.inf)]:
        with pytest.raises(ValueError):
            plan(*args)
    with pytest.raises(ValueError, match="direction"):
        make_curve("reeds_shepp", {"goal_x": 1.0}, "backward")
    with pytest.raises(ValueError, match="not a trajectory"):
        build_reference(ReferenceKind.TRAJECTORY, "reeds_shepp", {"goal_x": 1.0}, wheelbase=1.0,
                        sample_period=0.01, duration=1.0).sample(0.5)


PARAMS = {"start_x": 0.0, "start_y": 1.0, "start_theta": 0.0, "goal_x": 0.0, "goal_y": 0.0, "goal_theta": 0.0,
          "turning_radius": RADIUS}


def test_the_planner_and_the_headless_runner_build_the_same_path():
    import json

    from car_tools.scenario import load_scenario

    scenario = load_scenario("park_reeds_shepp")
    headless = build_reference_from_spec(scenario.reference, scenario.vehicle.wheelbase, scenario.control_period,
                                         scenario.duration)
    values = {spec.name: spec.default for spec in parameter_table()}
    values.update(reference_kind="path", curve="reeds_shepp", curve_params=json.dumps(dict(scenario.reference.params)),
                  duration=scenario.duration, wheelbase=scenario.vehicle.wheelbase)
    _, messages = build(values)
    (topic, msg), = messages
    assert topic == "reference_path"
    received, reason = msg_to_path(msg)
    assert reason == ""
    assert isinstance(headless, PathSequence) and isinstance(received, PathSequence)
    assert len(received.segments) == len(headless.segments) == 3
    for a, b in zip(received.segments, headless.segments):
        assert a.x == b.x and a.y == b.y and a.s == b.s and a.c == b.c
    # And the path is the plan of the scenario's start (its initial state) and goal.
    p = plan(scenario.initial_state[:3], (0.0, 0.0, 0.0), scenario.reference.params["turning_radius"])
    assert (msg.poses[0].pose.position.x, msg.poses[0].pose.position.y) == (p.x[0], p.y[0])
    assert len(msg.poses) == len(p.x)


def test_the_scenario_plans_from_its_initial_state_with_the_steering_limit_less_the_margin():
    from car_tools.scenario import load_scenario

    scenario = load_scenario("park_reeds_shepp")
    params = scenario.reference.params
    x0 = scenario.initial_state
    assert (params["start_x"], params["start_y"], params["start_theta"]) == tuple(x0[:3])
    limit = scenario.vehicle.actuators.steering_angle_limit
    assert limit == 0.6
    assert params["turning_radius"] == pytest.approx(
        turning_radius_from_steering(scenario.vehicle.wheelbase, limit, STEERING_MARGIN), rel=1e-12)
