"""The one closed loop of the strategy tests: the pure Vehicle driven by a strategy, no runner.

Each step holds the strategy's command for ``dt`` s (zero-order hold, as the runs do) and
integrates the model (4) with :class:`car_sim.vehicle.Vehicle`.
"""
from __future__ import annotations

from car_common.types import DriveCommand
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
