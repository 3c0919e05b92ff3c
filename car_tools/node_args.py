"""The ``--ros-args`` of each node of a ROS run of a scenario (``car run``, :mod:`car_tools.ros_run`).

A car towing trailers (``vehicle.trailers``) adds ``trailers`` (and the simulator's
``initial_trailer_headings``) to the simulator, controller and visualizer; without trailers the
arguments are exactly those of a run of the car alone.
"""
from __future__ import annotations

from typing import Any

from car_tools.headless import RUN_REFERENCE_TIMEOUT_S
from car_tools.scenario import Scenario, controller_wheelbase


def _p(name: str, value: Any) -> list[str]:
    """``-p name:=value`` with the value written as ROS parameter YAML."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, float):
        text = repr(value)
    elif isinstance(value, (list, tuple)):
        text = "[" + ", ".join(repr(float(v)) for v in value) + "]"
    elif isinstance(value, str):
        text = value
    else:
        text = str(value)
    return ["-p", f"{name}:={text}"]


def simulator_args(s: Scenario, subscribers: int, mode: str) -> list[str]:
    v = s.vehicle
    a, n = v.actuators, v.noise
    args = _p("wheelbase", v.wheelbase) + _p("model", v.model) + _p("initial_state", list(s.initial_state[:4]))
    if v.trailers:   # towing only: a run of the car alone passes exactly what it always did
        args += _p("trailers", list(v.trailers)) + _p("initial_trailer_headings", list(s.initial_state[4:]))
    args += _p("mode", mode) + _p("control_period", s.control_period) + _p("substeps", v.substeps)
    args += _p("duration", s.duration) + _p("wheel_radius", v.wheel_radius)
    args += _p("wait_for_subscribers", subscribers)
    # The vehicle config is fully resolved here: pass every option explicitly (0 / -1 = off).
    inf = float("inf")
    args += _p("steering_angle_limit", 0.0 if a.steering_angle_limit == inf else a.steering_angle_limit)
    args += _p("steering_rate_limit", 0.0 if a.steering_rate_limit == inf else a.steering_rate_limit)
    args += _p("speed_limit", 0.0 if a.speed_limit == inf else a.speed_limit)
    args += _p("steering_time_constant", float(a.steering_time_constant)) + _p("command_delay", float(a.command_delay))
    args += _p("position_noise_std", float(n.position_std)) + _p("heading_noise_std", float(n.heading_std))
    args += _p("steering_noise_std", float(n.steering_std)) + _p("noise_seed", int(n.seed))
    for name in ("steering_backlash", "steering_dead_zone", "drive_dead_zone", "understeer_gradient"):
        args += _p(name, float(getattr(a, name)))
    for name in ("x_bias", "y_bias", "heading_bias", "steering_bias", "position_resolution", "heading_resolution",
                 "steering_resolution"):
        args += _p(name, float(getattr(n, name)))
    return args


def visualizer_args(s: Scenario) -> list[str]:
    """The visualizer's parameters for ``s``: the car drawn with the vehicle's own wheelbase."""
    args = _p("wheelbase", s.vehicle.wheelbase)
    return args + _p("trailers", list(s.vehicle.trailers)) if s.vehicle.trailers else args


def planner_args(s: Scenario) -> list[str]:
    """The planner's parameters for ``s``: the same reference the headless runner builds."""
    from car_control.nodes.planner_node import planner_arguments

    r = s.reference
    return planner_arguments(reference_kind=r.kind, curve=r.curve, curve_params=dict(r.params),
                             start_time=float(r.start_time), duration=s.duration, sample_period=s.control_period,
                             direction=r.direction, goal=list(r.goal), wheelbase=controller_wheelbase(s))


def controller_args(s: Scenario, mode: str, reference_timeout: float = RUN_REFERENCE_TIMEOUT_S) -> list[str]:
    """The controller's parameters for ``s``. ``reference_timeout`` (wall s) is how long the first
    state may wait for the latched reference: generous, so a loaded machine cannot change the run
    (the headless runner's policy uses the same value)."""
    from car_control.nodes.controller_params import controller_arguments

    args = controller_arguments(s.strategy.name, dict(s.strategy.gains), wheelbase=controller_wheelbase(s), mode=mode,
                                control_period=s.control_period, reference_timeout=reference_timeout)
    return args + _p("trailers", list(s.vehicle.trailers)) if s.vehicle.trailers else args
