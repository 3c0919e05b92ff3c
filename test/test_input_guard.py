"""The input guard without ROS (issue 9, finding 2): the pure parts every node and the headless
runner share — :meth:`Strategy.safe_command`, :class:`Vehicle`, :class:`SimulatorCore`."""
from __future__ import annotations

import math

import pytest

from car_common.bounds import DEFAULT_BOUNDS, Bounds
from car_common.types import DriveCommand
from car_control.reference.kinds import build_reference
from car_control.strategies import make_strategy
from car_control.strategies.base import Strategy, StrategyOutput
from car_sim.stepper import LOCKSTEP, REALTIME, SimulatorCore
from car_sim.vehicle import Vehicle, VehicleConfig

DEFAULT_GAINS = {"form": "car", "k_a": 15.0, "k_v": 75.0, "k_p": 125.0, "xi_init": "reference", "xi1_threshold": 0.05}


def eight(wheelbase: float = 0.1):
    return build_reference("trajectory", "eight", {"size": 1.0, "angular_frequency": 0.5}, 0.0, "forward",
                           wheelbase=wheelbase, sample_period=0.001, duration=12.5)


# --------------------------------------------------------------------------- strategies
def test_a_huge_state_is_refused_and_cannot_poison_the_compensator():
    """Finding 2: one odom at x = 1e300 made dynamic_feedback_linearization answer v2 = 1.2e302 and
    poisoned its compensator (the next sane state got v1 = -6e295)."""
    reference = eight()
    law = make_strategy("dynamic_feedback_linearization", 0.1, DEFAULT_GAINS)
    for k in range(50):   # some history in the compensator
        law.safe_command(k * 0.001, (-0.2, -0.2, 0.0, 0.0), reference)
    out = law.safe_command(0.05, (1e300, -0.2, 0.0, 0.0), reference)
    assert (out.drive_velocity, out.steering_rate) == (0.0, 0.0) and out.refused == "workspace_bound"
    sane = law.safe_command(0.051, (-0.2, -0.2, 0.0, 0.0), reference)
    fresh = make_strategy("dynamic_feedback_linearization", 0.1, DEFAULT_GAINS).safe_command(
        0.051, (-0.2, -0.2, 0.0, 0.0), reference)
    assert (sane.drive_velocity, sane.steering_rate) == (fresh.drive_velocity, fresh.steering_rate)
    assert abs(sane.drive_velocity) <= DEFAULT_BOUNDS.max_speed


@pytest.mark.parametrize("state,reason", [
    ((math.nan, 0.0, 0.0, 0.0), "non_finite"),
    ((0.0, 0.0, math.inf, 0.0), "non_finite"),
    ((0.0, -1001.0, 0.0, 0.0), "workspace_bound"),
    ((0.0, 0.0, 0.0, 1.571), "steering_angle_bound"),
])
def test_every_kind_of_bad_state_is_refused_with_its_reason(state, reason):
    law = make_strategy("approximate_linearization", 1.0)
    reference = build_reference("trajectory", "line", {"speed": 1.0}, 0.0, "forward", wheelbase=1.0,
                                sample_period=0.01, duration=3.0)
    out = law.safe_command(0.0, state, reference)
    assert (out.drive_velocity, out.steering_rate, out.refused) == (0.0, 0.0, reason)


class Wild(Strategy):
    """Answers whatever it was told to (a law asking for more than a car can do)."""

    name = "wild"

    def __init__(self, v1: float, v2: float):
        self.v1, self.v2 = v1, v2
        super().__init__(1.0)

    def command(self, t, state, reference):
        return StrategyOutput(self.v1, self.v2, {"asked_v2": self.v2}, guard="steering_singularity")


def test_a_command_beyond_the_bounds_is_saturated_and_reported():
    out = Wild(-1e300, 924.0).safe_command(0.0, (0.0, 0.0, 0.0, 0.0), None)
    assert (out.drive_velocity, out.steering_rate) == (-50.0, 100.0)
    assert out.saturated == "speed_bound steering_rate_bound"
    assert out.guard.split() == ["steering_singularity", "saturated_speed_bound", "saturated_steering_rate_bound"]
    assert out.diagnostics == {"asked_v2": 924.0}
    inside = Wild(36.3, -34.2).safe_command(0.0, (0.0, 0.0, 0.0, 0.0), None)
    assert (inside.drive_velocity, inside.steering_rate, inside.saturated) == (36.3, -34.2, "")
    tight = Wild(3.0, 0.5).safe_command(0.0, (0.0, 0.0, 0.0, 0.0), None, Bounds(max_speed=2.0))
    assert (tight.drive_velocity, tight.steering_rate, tight.saturated) == (2.0, 0.5, "speed_bound")


def test_headless_runner_saturates_exactly_as_the_controller_and_reports_it(monkeypatch):
    import car_tools.headless as headless
    from car_tools.scenario import load_scenario

    monkeypatch.setattr(headless, "make_strategy", lambda name, wheelbase, gains: Wild(80.0, -924.0))
    arrays, guards, _, _ = headless.simulate(load_scenario("default", ["duration=0.01"]))
    assert set(arrays["v1"]) == {50.0} and set(arrays["v2"]) == {-100.0}
    assert guards["saturated_speed_bound"]["count"] == guards["saturated_steering_rate_bound"]["count"] == 11


# --------------------------------------------------------------------------- the vehicle
def test_at_the_workspace_edge_the_car_stops_and_a_guard_is_reported():
    car = Vehicle(VehicleConfig(), (999.995, 0.0, 0.0, 0.0), Bounds(workspace=1000.0))
    for _ in range(3):
        car.step(DriveCommand(1.0, 0.0), 0.001)
    assert car.state[0] <= 1000.0 and car.state[0] > 999.997
    car.step(DriveCommand(10.0, 0.0), 0.001)   # would cross the edge
    assert car.state[0] <= 1000.0 and car.guards["workspace_bound"] == 1
    assert car.measure().drive_velocity == 0.0   # stopped there
    car.step(DriveCommand(-1.0, 0.0), 0.001)     # and may drive back in
    assert car.measure().drive_velocity == -1.0


def test_the_state_never_leaves_the_steering_bounds():
    bounds = Bounds(max_steering_angle=1.0, max_steering_rate=10.0)
    car = Vehicle(VehicleConfig(), (0.0, 0.0, 0.0, 0.95), bounds)
    car.step(DriveCommand(1.0, 9.0), 0.01)
    assert car.state[3] == 1.0 and car.guards["steering_angle_bound"] == 1
    # A steering-angle set-point is approached at the steering-rate bound at most.
    car = Vehicle(VehicleConfig(), (0.0, 0.0, 0.0, 0.0), bounds)
    car.step(DriveCommand(1.0, 0.0, 0.5), 0.01)
    assert car.state[3] == pytest.approx(0.1, abs=1e-12) and car.measure().steering_rate == 10.0


def test_an_initial_state_outside_the_bounds_is_refused_naming_the_range():
    with pytest.raises(ValueError, match=r"initial_state .*\|x\|, \|y\| <= 1000 m"):
        Vehicle(VehicleConfig(), (1e300, 0.0, 0.0, 0.0))


# --------------------------------------------------------------------------- the simulator core
@pytest.mark.parametrize("mode", [LOCKSTEP, REALTIME])
def test_commands_beyond_the_bounds_are_dropped_by_reason_and_never_integrated(mode):
    """Finding 2: drive_cmd velocity [1e300, 0] moved the car to x = 2e300 m."""
    core = SimulatorCore(Vehicle(VehicleConfig(), (0.0, 0.0, 0.0, 0.0)), 1_000_000, mode)
    bad = [DriveCommand(1e300, 0.0), DriveCommand(-50.001, 0.0), DriveCommand(1.0, 1e300),
           DriveCommand(1.0, -100.5), DriveCommand(1.0, 0.0, 1.5708), DriveCommand(1.0, 0.0, math.nan)]
    for command in bad:
        assert not core.submit(command, 0)
    assert dict(core.dropped) == {"speed_bound": 2, "steering_rate_bound": 2, "steering_angle_bound": 1,
                                  "non_finite": 1}
    assert core.accepted == 0 and core.command == DriveCommand(0.0, 0.0)
    if mode == REALTIME:
        core.advance()
        assert core.vehicle.state == (0.0, 0.0, 0.0, 0.0)
    assert core.submit(DriveCommand(50.0, -100.0), 0)   # at the bounds: accepted
