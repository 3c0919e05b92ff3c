"""The shared input guard: physical bounds of commands, states and poses (car_common.bounds)."""
import math

import pytest

from car_common.bounds import (
    DEFAULT_BOUNDS,
    NON_FINITE,
    SPEED_BOUND,
    STEERING_ANGLE_BOUND,
    STEERING_RATE_BOUND,
    WORKSPACE_BOUND,
    Bounds,
    command_problem,
    pose_problem,
    saturate_command,
    state_problem,
)


def test_defaults_accept_the_chapter_peaks():
    b = DEFAULT_BOUNDS
    assert command_problem(b, 36.3, 34.2) == ""
    assert state_problem(b, 10.0, -10.0, 7.0, 1.471) == ""


@pytest.mark.parametrize("v1, v2, angle, reason", [
    (1e300, 0.0, None, SPEED_BOUND), (-51.0, 0.0, None, SPEED_BOUND), (0.0, 924.0, None, STEERING_RATE_BOUND),
    (math.nan, 0.0, None, NON_FINITE), (0.0, math.inf, None, NON_FINITE), (1.0, 0.0, 1.6, STEERING_ANGLE_BOUND),
    (1.0, 0.0, math.nan, NON_FINITE)])
def test_commands_beyond_the_bounds_are_refused(v1, v2, angle, reason):
    assert command_problem(DEFAULT_BOUNDS, v1, v2, angle) == reason


def test_states_and_poses():
    b = DEFAULT_BOUNDS
    assert state_problem(b, 1e300, 0.0, 0.0, 0.0) == WORKSPACE_BOUND
    assert state_problem(b, 0.0, 0.0, 0.0, math.pi / 2) == STEERING_ANGLE_BOUND
    assert state_problem(b, 0.0, 0.0, math.nan, 0.0) == NON_FINITE
    assert pose_problem(b, 0.0, -1001.0, 0.0) == WORKSPACE_BOUND
    assert pose_problem(b, 3.0, 4.0, 100.0) == ""
    assert state_problem(b, "x", 0.0, 0.0, 0.0) == NON_FINITE  # type: ignore[arg-type]


def test_saturation_names_what_acted():
    b = Bounds(max_speed=2.0, max_steering_rate=1.0)
    assert saturate_command(b, -5.0, 0.5) == (-2.0, 0.5, SPEED_BOUND)
    assert saturate_command(b, 1.0, 3.0) == (1.0, 1.0, STEERING_RATE_BOUND)
    assert saturate_command(b, 1.0, 0.5) == (1.0, 0.5, "")


@pytest.mark.parametrize("field, value", [("max_speed", 0.0), ("max_steering_angle", math.pi / 2),
                                          ("workspace", math.inf), ("max_steering_rate", -1.0)])
def test_bad_bounds_are_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        Bounds(**{field: value}).validate()
