"""The one closed loop of the strategy tests: the pure Vehicle driven by a strategy, no runner.

Each step holds the strategy's command for ``dt`` s (zero-order hold, as the runs do) and
integrates the model (4) with :class:`car_sim.vehicle.Vehicle`.
"""
from __future__ import annotations

import math

import numpy as np

from car_common.types import DriveCommand
from car_control.reference.path import SampledPath
from car_sim.vehicle import Vehicle, VehicleConfig


class Rows(list):
    """Rows ``(t, state, output)``, one per step, and ``final_state``: the state after the last step."""

    final_state: tuple[float, float, float, float]


def closed_loop(strategy, wheelbase, initial, reference, duration, dt=0.001) -> Rows:
    """Rows ``(t, state, output)`` of ``strategy`` driving a car of ``wheelbase`` (m) from ``initial``
    towards ``reference`` for ``duration`` s in steps of ``dt`` s (``t = k dt``)."""
    veh = Vehicle(VehicleConfig(wheelbase=wheelbase), initial)
    rows = Rows()
    for k in range(int(round(duration / dt))):
        out = strategy.safe_command(k * dt, veh.state, reference)
        rows.append((k * dt, veh.state, out))
        veh.step(DriveCommand(out.drive_velocity, out.steering_rate), dt)
    rows.final_state = veh.state
    return rows


def circle_path(radius: float = 3.0, cx: float = 0.0, cy: float | None = None, spacing: float = 0.05) -> SampledPath:
    """A counter-clockwise circle of ``radius`` (m) around ``(cx, cy)`` (default ``(0, radius)``:
    through the origin, heading 0 there), sampled every ``spacing`` m or so from its lowest point."""
    cy = radius if cy is None else cy
    a = np.linspace(0.0, 2 * math.pi, int(2 * math.pi * radius / spacing) + 1)
    return SampledPath.from_points(cx + radius * np.sin(a), cy - radius * np.cos(a))


def line_path(x_start: float = -5.0, x_end: float = 40.0, spacing: float = 0.1) -> SampledPath:
    """The x axis from ``x_start`` to ``x_end`` (m), a point every ``spacing`` m."""
    xs = np.linspace(x_start, x_end, int(round((x_end - x_start) / spacing)) + 1)
    return SampledPath.from_points(xs, np.zeros_like(xs))
